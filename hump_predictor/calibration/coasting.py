"""Resistance calibration from recorded coasting runs, with blind validation.

The protocol of the paper's Section 4.4, on the yard's route tree:

1. The runs are split into a calibration and a validation subset, by day or
   by run, with a seed; the split is recorded.
2. On the calibration subset only, each cut's equivalent resistance f_eq is
   identified from its measured speeds, on the cut's own route: the route to
   its destination track (after any re-route), with the surveyed switch and
   curve resistance of each of its sections, its retarders at their braking
   positions' fixed exit speeds (``decision.retarder_exit_speeds_mps``), and report
   points at the detectors' chainages (the coupling reading at its own chainage).
   Geometry (the surveyed yard), mass (weighed) and release speed (radar) stay as
   observed, and the wind is the recorded one; f_eq is the only unknown.  The per-cut values give a
   gamma prior per season and loading state (the mechanical resistance
   classes).
3. The priors are applied, unchanged, to the blind validation subset through
   the same predictor the node runs (wind, occupancy reports and releases
   replayed as the node saw them), and the release-time predictions are
   scored against the measured speeds: per loading state and season, per
   route group (the tracks behind one group retarder) and per wind class, with the
   coverage per detector, the PIT and the CRPS of every reading
   (:mod:`hump_predictor.calibration.scorecard`).

Calibration scores rollability against days whose retarders ran at the configured fixed
exit speeds: identification, blind scoring and champion/challenger all run with
``decision.advice_policy`` = ``fixed`` (:data:`CALIBRATION_ADVICE_POLICY`), whatever the
parameter file says.  A day whose retarders followed the node's advice is not a coasting
run at known exit speeds.

Speed data alone cannot separate a gradient error from a resistance error:
a fitted f_eq absorbs a consistent profile bias.  Where a route's extra
resistance is wrong, the speeds on its own sections (after its last switch)
imply another f_eq than those before; :func:`route_surveys` identifies that
difference per route, in per mille, and :func:`survey_warnings` reports the
routes where it exceeds chance.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Protocol, TypeVar

import numpy as np

from hump_predictor.calibration.hierarchy import class_spread
from hump_predictor.calibration.identification import Cut, fit_cuts
from hump_predictor.calibration.scored import Scored
from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.season import SeasonCalibration
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.physics.profile import Chainage, Profile
from hump_predictor.physics.yard import PointKind, Route, RoutePoint
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.metrics import reading_scores
from hump_predictor.service.predictor import CutEnsemble, MatchOutcome, Predictor, route_group
from hump_predictor.service.wind import WindEstimate
from hump_predictor.uncertainty.distributions import Gamma

Event = WindSample | Release | Measurement | Occupancy  # a recorded input, in the core's types
K = TypeVar("K", bound="Keyed")
WIND_CLASS_MPS = 2.0  # |u_w| below this is "calm"
MIN_RUNS_PER_CLASS = 3
#: Calibration scores rollability against days whose retarders ran at the configured fixed
#: exit speeds (``decision.retarder_exit_speeds_mps``): identification, blind scoring and
#: champion/challenger run the predictor with this ``decision.advice_policy``, whatever the
#: parameters say (``replay --offline`` keeps the parameters' policy).
CALIBRATION_ADVICE_POLICY = "fixed"
MATERIAL_OFFSET_PERMILLE = 0.1  # a route's resistance offset worth a warning
#: A release of a known cut with a higher sequence and another track this soon after the
#: cut's release re-routes it [s]; later it is another cut that happens to reuse the id.
REROUTE_WINDOW_S = 600.0
SEASON_OF_MONTH = {
    12: "winter",
    1: "winter",
    2: "winter",
    3: "spring",
    4: "spring",
    5: "spring",
    6: "summer",
    7: "summer",
    8: "summer",
    9: "autumn",
    10: "autumn",
    11: "autumn",
}


@dataclass(frozen=True)
class CoastingRun:
    """One recorded cut with what the yard measured of it.

    Attributes
    ----------
    release : Release
        The cut's first release event, with the destination track of its last re-route.
    wind_mps : float
        Track wind at the release [m/s], positive = tailwind, estimated from the
        recorded anemometer as the node estimates it.
    key : str
        ``<day>/<cut_id>``: unique over days even where cut ids repeat.
    measurements : tuple of Measurement
    day : str
        Calendar day of the release (UTC, ``YYYY-MM-DD``), for the split by day.
    season : str
    wind_sigma_mps : float
        Standard deviation of that estimate [m/s] (the node's), the wind's share of the
        identification error; NaN when not known.
    """

    release: Release
    wind_mps: float
    measurements: tuple[Measurement, ...]
    day: str
    season: str
    wind_sigma_mps: float = math.nan

    @property
    def key(self) -> str:
        return f"{self.day}/{self.release.cut_id}"

    @property
    def track(self) -> str:
        """The destination track, after any re-route."""
        return self.release.destination_track


class Keyed(Protocol):
    """A run as the split and the yard check see it: its key, day and destination track."""

    @property
    def key(self) -> str: ...

    @property
    def day(self) -> str: ...

    @property
    def track(self) -> str: ...


@dataclass(frozen=True)
class NoiseTerms:
    """The parts of a run's identification error (:func:`identification_noise`).

    Attributes
    ----------
    per_reading_sigma : float
        The identified f_eq's variance per unit variance of each reading's own error
        [permille^2 per (m/s)^2]: ``1 / J.J``.
    wind_permille, radar_permille : float
        The identified f_eq's errors from the track wind's and the release radar's, one each
        for the roll [permille].
    """

    per_reading_sigma: float
    wind_permille: float
    radar_permille: float

    def std_permille(self, reading_sigma_mps: float) -> float:
        """The standard error [permille] with readings of error ``reading_sigma_mps`` [m/s]."""
        return math.sqrt(
            reading_sigma_mps**2 * self.per_reading_sigma
            + self.wind_permille**2
            + self.radar_permille**2
        )


@dataclass(frozen=True)
class RunSummary:
    """What ``calibrate`` keeps of a run between its bag's tasks: a few numbers, not its
    readings (a year of one hump is 730,000 runs).

    Attributes
    ----------
    index : int
        The run's position among its bag's runs (:func:`runs_from_events`): a later task
        on the same bag finds it again there.
    key, day, season, track : str
        As :class:`CoastingRun`'s.
    loading : Loading
    f_permille, rms_mps : float
        Its identified f_eq [permille] and RMS residual [m/s] (:func:`identify_runs`); NaN
        when not identified or of unknown loading.
    readings : int
        Its usable readings on its route.
    noise : NoiseTerms or None
        Its identification error's parts (:func:`with_details`), None until known or where
        there is none.
    offset_permille : float
        Its survey offset (:func:`route_surveys`) [permille]; NaN until known or where it
        has none.
    """

    index: int
    key: str
    day: str
    season: str
    track: str
    loading: Loading
    f_permille: float = math.nan
    rms_mps: float = math.nan
    readings: int = 0
    noise: NoiseTerms | None = None
    offset_permille: float = math.nan


def season_of(stamp_s: float) -> str:
    """Meteorological season (northern hemisphere) of a time [s since epoch]."""
    import datetime

    month = datetime.datetime.fromtimestamp(stamp_s, tz=datetime.UTC).month
    return SEASON_OF_MONTH[month]


def reroutes(earlier: Release, later: Release) -> bool:
    """Whether ``later`` re-routes the cut of ``earlier``: the same cut id, a higher sequence,
    another track, within :data:`REROUTE_WINDOW_S` of its release."""
    return (
        later.cut_id == earlier.cut_id
        and later.sequence > earlier.sequence
        and later.destination_track != earlier.destination_track
        and later.stamp_s - earlier.stamp_s <= REROUTE_WINDOW_S
    )


def runs_from_events(
    events: Iterable[Event], config: PredictorConfig, season: str | None = None
) -> list[CoastingRun]:
    """Group recorded wind, releases and measurements into coasting runs.

    Events are taken in time order; the wind at each release is the node's
    estimate from the samples before it.  A release that re-routes a cut
    (:func:`reroutes`) changes its run's destination track and keeps the rest of its
    first release.  ``season`` forces one season for all runs; by default it is the
    meteorological season of the release date.
    """
    import datetime

    predictor = Predictor(config, 0.0)
    found: list[tuple[Release, WindEstimate, list[Measurement]]] = []
    latest: dict[str, int] = {}  # a measurement belongs to the latest release of its cut id
    for event in sorted(events, key=lambda e: e.stamp_s):
        if isinstance(event, WindSample):
            predictor.on_wind(event, event.stamp_s)
        elif isinstance(event, Release):
            index = latest.get(event.cut_id)
            if index is not None and reroutes(found[index][0], event):
                first, wind, measured = found[index]
                found[index] = (
                    replace(first, destination_track=event.destination_track),
                    wind,
                    measured,
                )
                continue
            latest[event.cut_id] = len(found)
            found.append((event, predictor.wind.estimate(event.stamp_s), []))
        elif isinstance(event, Measurement) and event.cut_id in latest:
            found[latest[event.cut_id]][2].append(event)
    runs = []
    for release, wind, measured in found:
        day = datetime.datetime.fromtimestamp(release.stamp_s, tz=datetime.UTC).date()
        runs.append(
            CoastingRun(
                release,
                wind.mean_mps,
                tuple(measured),
                day.isoformat(),
                season or season_of(release.stamp_s),
                wind.sigma_mps,
            )
        )
    return runs


def unrouted(runs: Sequence[K], config: PredictorConfig) -> list[K]:
    """The runs whose destination track is not a track of the yard: they cannot be
    identified (their route is unknown) and are left out of the calibration."""
    return [r for r in runs if r.track not in config.yard.tracks]


@dataclass(frozen=True)
class Split:
    """Which runs calibrate and which stay blind.

    Attributes
    ----------
    by : str
        ``day`` or ``run``.
    seed : int
    calibration_fraction : float
    calibration_ids, validation_ids : tuple of str
        The run keys (``<day>/<cut_id>``) of each subset, recorded with the calibration.
    """

    by: str
    seed: int
    calibration_fraction: float
    calibration_ids: tuple[str, ...]
    validation_ids: tuple[str, ...]


def split_runs(runs: Sequence[Keyed], by: str, fraction: float, seed: int) -> Split:
    """Split runs into calibration and validation subsets, by day or by run, seeded."""
    if by not in ("day", "run"):
        raise InputError("--split", by, "-", "'day' or 'run'")
    if not 0.0 < fraction < 1.0:
        raise InputError("--calibration-fraction", fraction, "-", "a share in (0, 1)")
    rng = np.random.default_rng(seed)
    keys = sorted({r.day for r in runs}) if by == "day" else [r.key for r in runs]
    if len(keys) < 2:
        raise InputError("--split", by, "-", f"at least two {by}s to split, got {len(keys)}")
    order = rng.permutation(len(keys))
    count = min(max(1, round(fraction * len(keys))), len(keys) - 1)
    chosen = {keys[i] for i in order[:count]}
    calib = tuple(r.key for r in runs if (r.day if by == "day" else r.key) in chosen)
    valid = tuple(r.key for r in runs if (r.day if by == "day" else r.key) not in chosen)
    return Split(by, seed, fraction, calib, valid)


def identify(run: CoastingRun, config: PredictorConfig) -> tuple[float, float]:
    """The f_eq [permille] that best explains one run's measured speeds on its route, and
    its RMS residual [m/s]; NaN when the run has no usable measurement, no known route, or
    its best f_eq lies at the edge of the search grid
    (:data:`~hump_predictor.calibration.identification.F_GRID_PERMILLE`).

    All other inputs are fixed at their observed values; the least-squares minimum over
    the candidates of ``F_GRID_PERMILLE`` is refined by a parabola through its neighbours
    (:func:`~hump_predictor.calibration.identification.fit_cuts`).
    """
    return identify_runs([run], config)[0]


def identify_runs(
    runs: Sequence[CoastingRun], config: PredictorConfig
) -> list[tuple[float, float]]:
    """:func:`identify` of every run, the runs of each route solved together as one ensemble
    (:func:`~hump_predictor.calibration.identification.fit_cuts`)."""
    routes = [_route(run, config) for run in runs]
    cuts = {
        i: _cut(route, run, _usable(route, run.measurements))
        for i, (run, route) in enumerate(zip(runs, routes, strict=True))
        if route is not None
    }
    f_hat, rms = fit_cuts(list(cuts.values()), config)
    found = {i: (float(f), float(r)) for i, f, r in zip(cuts, f_hat, rms, strict=True)}
    return [found.get(i, (math.nan, math.nan)) for i in range(len(runs))]


def _cut(
    route: Route,
    run: CoastingRun,
    measures: Sequence[Measurement],
    start: tuple[float, float] | None = None,
) -> Cut:
    """The identification problem of ``measures`` of ``run`` on ``route``, rolled from the
    release or from ``start`` = (chainage [m], speed [m/s])."""
    start_m, start_speed = start if start is not None else (0.0, math.nan)
    return Cut(
        route,
        run.release,
        run.wind_mps,
        tuple(m.chainage_m for m in measures),
        tuple(m.speed_mps for m in measures),
        start_m,
        start_speed,
    )


def _route(run: CoastingRun, config: PredictorConfig) -> Route | None:
    """The route of a run's destination track; None for a track the yard does not have."""
    return config.yard.route(run.track) if run.track in config.yard.tracks else None


def _usable(route: Route, measurements: Iterable[Measurement]) -> list[Measurement]:
    """The readings on ``route`` of a moving cut."""
    return [m for m in measurements if 0.0 < m.chainage_m <= route.length_m and m.speed_mps > 0]


def _fit(
    route: Route,
    run: CoastingRun,
    measures: Sequence[Measurement],
    config: PredictorConfig,
    start: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """The least-squares f_eq [permille] of ``measures`` and the RMS residual [m/s]; NaN
    without a measurement.  ``start`` = (chainage [m], speed [m/s]) rolls from there."""
    (f_hat,), (rms,) = fit_cuts([_cut(route, run, measures, start)], config)
    return float(f_hat), float(rms)


def _roll(
    profile: Profile,
    run: CoastingRun,
    f_permille: np.ndarray,
    config: PredictorConfig,
    caps: Mapping[int, float],
    start: tuple[float, float] | None = None,
    shifts_mps: tuple[np.ndarray, np.ndarray] = (np.zeros(1), np.zeros(1)),
) -> np.ndarray:
    """Speeds [m/s] at ``profile``'s chainages of one run, one row per f_eq value, from the
    release (or from ``start`` = (chainage [m], speed [m/s])); ``caps``: the retarders' exit
    speeds [m/s] by report index; ``shifts_mps``: (release speed, wind) added per row [m/s]."""
    r = run.release
    vehicle = config.vehicle
    area = vehicle.frontal_area_m2 if math.isnan(r.frontal_area_m2) else r.frontal_area_m2
    cd = vehicle.drag_coefficient if math.isnan(r.drag_coefficient) else r.drag_coefficient
    chainage_m, speed_mps = start if start is not None else (0.0, r.speed_mps)
    samples = SampleSet(
        release_speed_mps=speed_mps + shifts_mps[0],
        mass_kg=r.mass_kg,
        kappa=vehicle.kappa,
        frontal_area_m2=area,
        drag_coefficient=cd,
        resistance_permille=f_permille,
        gradient_offset_permille=0.0,
        wind_mps=run.wind_mps + shifts_mps[1],
        air_density_kgpm3=config.physics.air_density_kgpm3,
    )
    out = integrate_distance(
        profile,
        samples,
        gravity_mps2=config.physics.gravity_mps2,
        step_m=config.ensemble.step_m,
        start_chainage_m=chainage_m,
        speed_caps_mps=caps,
    )
    return out.speed_mps


def _with_points(profile: Profile, chainages_m: Sequence[float]) -> tuple[Profile, list[int]]:
    """``profile`` with report points at ``chainages_m`` [m] and their column indices."""
    points = {c.chainage_m: c for c in profile.chainages}
    for i, c in enumerate(chainages_m):
        points.setdefault(float(c), Chainage(f"__point_{i}__", float(c)))
    ordered = tuple(points[k] for k in sorted(points))
    aug = Profile(profile.sections, ordered)
    positions = [c.chainage_m for c in ordered]
    return aug, [positions.index(float(c)) for c in chainages_m]


def _caps_for(profile: Profile, route: Route, config: PredictorConfig) -> dict[int, float]:
    """The route's retarders among ``profile``'s report points, at their braking position's
    exit speed [m/s], by report index."""
    exits = config.decision.retarder_exit_speeds_mps
    positions = {p.name: p.position for p in route.retarders if p.position is not None}
    names = profile.chainage_names
    return {names.index(name): exits[position] for name, position in positions.items()}


def identification_noise(
    run: CoastingRun, f_hat_permille: float, config: PredictorConfig, reading_sigma_mps: float
) -> float:
    """The standard error [permille] of a run's identified f_eq, linearised at the fit.

    The least-squares f_eq moves by ``J.dy / J.J`` when the readings move by ``dy``, with
    ``J`` the readings' sensitivity to f_eq [m/s per permille].  Three errors move them:
    each reading's own (independent, ``reading_sigma_mps`` [m/s]), the track wind's
    (one for the roll, the run's ``wind_sigma_mps``) and the radar's release speed (one for
    the roll, ``ensemble.release_speed_sigma_mps``); the sensitivities to both come from the
    same roll, four samples in one ensemble (:func:`noise_terms`).  NaN when the run has no
    route or no reading that depends on f_eq.
    """
    terms = noise_terms(run, f_hat_permille, config)
    return math.nan if terms is None else terms.std_permille(reading_sigma_mps)


def noise_terms(
    run: CoastingRun, f_hat_permille: float, config: PredictorConfig
) -> NoiseTerms | None:
    """The parts of :func:`identification_noise` that do not depend on the readings' error;
    None when the run has no route or no reading that depends on f_eq."""
    route = _route(run, config)
    measures = _usable(route, run.measurements) if route is not None else []
    if route is None or not measures or not math.isfinite(f_hat_permille):
        return None
    profile, columns = _with_points(route.profile(), [m.chainage_m for m in measures])
    caps = _caps_for(profile, route, config)
    step_f, step_v, step_w = 0.05, 0.05, 0.2  # [permille], [m/s], [m/s]: linear ranges
    f = np.array([f_hat_permille, f_hat_permille + step_f, f_hat_permille, f_hat_permille])
    shifts = (np.array([0.0, 0.0, step_v, 0.0]), np.array([0.0, 0.0, 0.0, step_w]))
    speeds = _roll(profile, run, f, config, caps, shifts_mps=shifts)[:, columns]
    speeds = np.nan_to_num(speeds, nan=0.0)  # a sample that stops reads 0 m/s
    j_f, j_v, j_w = (speeds[1:] - speeds[0]) / np.array([[step_f], [step_v], [step_w]])
    info = float(j_f @ j_f)
    if info <= 0:
        return None
    wind_sigma = 0.0 if math.isnan(run.wind_sigma_mps) else run.wind_sigma_mps
    radar_sigma = config.ensemble.release_speed_sigma_mps
    return NoiseTerms(
        1.0 / info,
        float(j_f @ j_w) / info * wind_sigma,
        float(j_f @ j_v) / info * radar_sigma,
    )


def summarise(
    runs: Sequence[CoastingRun],
    config: PredictorConfig,
    identified: Sequence[tuple[float, float]] | None = None,
) -> list[RunSummary]:
    """Each run's :class:`RunSummary`, in order, with its identification: ``identified``
    gives each run's (f_eq [permille], RMS [m/s]) where it is known already, else
    :func:`identify_runs` of the runs of a known loading (NaN for the others)."""
    if identified is None:
        known = [i for i, r in enumerate(runs) if r.release.loading is not Loading.UNKNOWN]
        found = dict(zip(known, identify_runs([runs[i] for i in known], config), strict=True))
        identified = [found.get(i, (math.nan, math.nan)) for i in range(len(runs))]
    out = []
    for i, (run, (f_hat, rms)) in enumerate(zip(runs, identified, strict=True)):
        route = _route(run, config)
        loading = Loading(run.release.loading)
        unknown = loading is Loading.UNKNOWN
        out.append(
            RunSummary(
                i,
                run.key,
                run.day,
                run.season,
                run.track,
                loading,
                math.nan if unknown else f_hat,
                math.nan if unknown else rms,
                len(_usable(route, run.measurements)) if route is not None else 0,
            )
        )
    return out


def with_details(
    runs: Sequence[CoastingRun],
    summaries: Sequence[RunSummary],
    config: PredictorConfig,
    noise: bool = True,
    offsets: bool = True,
) -> list[RunSummary]:
    """``summaries`` (of ``runs``, in order) with what the class fit and the survey check
    need of each run of a known loading: its identification error's parts
    (:func:`noise_terms`, ``noise``) and its survey offset (``offsets``)."""
    out = []
    for run, summary in zip(runs, summaries, strict=True):
        if summary.loading is Loading.UNKNOWN:
            out.append(summary)
            continue
        terms = noise_terms(run, summary.f_permille, config) if noise else None
        offset = math.nan
        if offsets and (route := _route(run, config)) is not None:
            split = _split_point(route)
            if split is not None:
                offset = _offset(route, split.chainage_m, run, config)
        out.append(replace(summary, noise=terms, offset_permille=offset))
    return out


@dataclass(frozen=True)
class ClassFit:
    """The fitted prior of one (season, loading) class [permille].

    ``std_permille`` is the class's true spread, the per-cut identification noise removed
    (:func:`hump_predictor.calibration.hierarchy.class_spread`); ``raw_std_permille`` the
    plain spread of the estimates.  A new cut of the class is predicted with
    ``predictive_std_permille``: the spread and the class mean's standard error together.
    """

    season: str
    loading: str
    runs: int
    mean_permille: float
    std_permille: float
    mean_se_permille: float = 0.0
    std_se_permille: float = math.nan
    raw_std_permille: float = math.nan
    noise_rms_permille: float = math.nan

    @property
    def predictive_std_permille(self) -> float:
        return math.hypot(self.std_permille, self.mean_se_permille)


def fit_classes(
    runs: Sequence[CoastingRun],
    config: PredictorConfig,
    identified: Sequence[tuple[float, float]] | None = None,
) -> tuple[list[ClassFit], dict[str, float]]:
    """Identify every run and fit each season and loading's class (:func:`class_fits`).

    ``identified``: each run's (f_eq [permille], RMS [m/s]) of :func:`identify_runs` where
    it is already known, in the order of ``runs``.
    """
    summaries = with_details(runs, summarise(runs, config, identified), config, offsets=False)
    return class_fits(summaries, config)


def class_fits(
    summaries: Sequence[RunSummary], config: PredictorConfig
) -> tuple[list[ClassFit], dict[str, float]]:
    """Each season and loading's class from its runs' summaries (with their noise terms,
    :func:`with_details`): mean and true spread with their standard errors, the
    identification noise of each run removed.

    Runs of unknown loading are not used: a prior per loading state needs the state.  The
    readings' error is the class's pooled residual RMS, at least ``update.detector_sigma_mps``
    (it holds the model's misfit along the roll as well as the detector's noise).
    Returns the fits and the per-run f_eq estimates [permille], by run key.
    """
    estimates: dict[str, float] = {}
    groups: dict[tuple[str, str], list[RunSummary]] = {}
    for run in summaries:
        if run.loading is not Loading.UNKNOWN and math.isfinite(run.f_permille):
            estimates[run.key] = run.f_permille
            groups.setdefault((run.season, run.loading.label), []).append(run)
    fits = []
    for (season, loading), members in sorted(groups.items()):
        if len(members) < MIN_RUNS_PER_CLASS:
            continue
        sse = sum(m.rms_mps**2 * m.readings for m in members)
        dof = sum(m.readings - 1 for m in members)
        pooled = math.sqrt(sse / dof) if dof > 0 else 0.0
        sigma = max(config.update.detector_sigma_mps, pooled)
        noise = np.array(
            [math.nan if m.noise is None else m.noise.std_permille(sigma) for m in members]
        )
        values = np.array([m.f_permille for m in members])
        known = np.isfinite(noise)
        fit = class_spread(values[known], noise[known])
        fits.append(
            ClassFit(
                season,
                loading,
                fit.runs,
                fit.mean_permille,
                fit.spread_permille,
                fit.mean_se_permille,
                fit.spread_se_permille,
                fit.raw_std_permille,
                fit.noise_rms_permille,
            )
        )
    return fits, estimates


def calibrations_from(
    fits: Sequence[ClassFit], config: PredictorConfig, calibration_id: str
) -> dict[str, SeasonCalibration]:
    """Season calibrations from class fits; a class without a fit keeps the current prior.

    Each prior's standard deviation is the class's predictive one (true spread and the
    mean's standard error), so that a class of few runs is predicted wider.
    """
    out = {}
    for season in sorted({f.season for f in fits}):
        current = config.calibration.seasons.get(season, config.calibration.active)
        by_loading = {
            f.loading: Gamma(f.mean_permille, max(f.predictive_std_permille, 0.05))
            for f in fits
            if f.season == season
        }
        out[season] = SeasonCalibration(
            season=season,
            calibration_id=f"{calibration_id}-{season}",
            empty=by_loading.get("empty", current.empty),
            loaded=by_loading.get("loaded", current.loaded),
        )
    return out


def wind_class(wind_mps: float) -> str:
    """``headwind``, ``calm`` or ``tailwind`` by the track wind [m/s]."""
    if wind_mps <= -WIND_CLASS_MPS:
        return "headwind"
    return "tailwind" if wind_mps >= WIND_CLASS_MPS else "calm"


def validate(
    runs: Sequence[CoastingRun],
    config: PredictorConfig,
    calibrations: dict[str, SeasonCalibration],
    events: Sequence[Event],
) -> Scored:
    """Predict each validation run at release time with ``calibrations`` and score it.

    The recorded events are replayed through one :class:`Predictor` per season, as the
    node saw them: the wind, every occupancy report, and every release (re-routes
    included) of the days that hold a validation run of the season, so that the track fill
    the predictor keeps is the node's.  Only the validation runs' measurements are scored.
    """
    scored = Scored()
    wanted = {r.key: r for r in runs}
    groups = {t: route_group(config.yard.route(t)) for t in config.yard.tracks}
    for season in sorted({r.season for r in runs}):
        values = dict(config.values)
        if season in calibrations:
            values.update(calibrations[season].as_parameters())
        if season in config.calibration.seasons:
            values["calibration.active_season"] = season
        values["update.enabled"] = False
        values["decision.advice_policy"] = CALIBRATION_ADVICE_POLICY
        scoring = PredictorConfig.from_parameters(values, config.yard)
        predictor = Predictor(scoring, 0.0, windows=False)  # the speeds are scored, not advice
        days = {r.day for r in runs if r.season == season}
        first: dict[str, Release] = {}  # each cut id's latest first release
        current: dict[str, CoastingRun] = {}  # the validation runs, by cut id
        for event in sorted(events, key=lambda e: e.stamp_s):
            if isinstance(event, WindSample):
                predictor.on_wind(event, event.stamp_s)
            elif isinstance(event, Occupancy):
                predictor.on_occupancy(event, event.stamp_s)
            elif isinstance(event, Release):
                earlier = first.get(event.cut_id)
                if earlier is not None and reroutes(earlier, event):
                    if _day_of(earlier.stamp_s) in days:  # a cut the predictor knows
                        predictor.on_release(event, event.stamp_s)
                    continue
                first[event.cut_id] = event
                current.pop(event.cut_id, None)
                if _day_of(event.stamp_s) not in days:
                    continue
                predictor.on_release(event, event.stamp_s)
                run = wanted.get(f"{_day_of(event.stamp_s)}/{event.cut_id}")
                if run is not None and run.season == season:
                    current[event.cut_id] = run
            elif isinstance(event, Measurement) and event.cut_id in current:
                run = current[event.cut_id]
                kept = predictor._ensembles.get(event.cut_id)  # before the reading changes it
                outcome = predictor.on_measurement(event, event.stamp_s)
                if outcome.rejected:
                    continue
                pit_value, crps_value = _scores(outcome, kept, event, scoring)
                scored.add(
                    {
                        "run": run.key,
                        "season": season,
                        "loading": Loading(run.release.loading).label,
                        "track": run.track,
                        "route_group": groups.get(run.track, ""),
                        "wind_mps": run.wind_mps,
                        "wind_class": wind_class(run.wind_mps),
                        "mass_kg": run.release.mass_kg,
                        "release_speed_mps": run.release.speed_mps,
                        "detector_id": event.detector_id,
                        "chainage_m": event.chainage_m,
                        "measured_mps": event.speed_mps,
                        "predicted_p05_mps": outcome.predicted_mps[0],
                        "predicted_p50_mps": outcome.predicted_mps[1],
                        "predicted_p95_mps": outcome.predicted_mps[2],
                        "error_mps": outcome.error_mps,
                        "inside": outcome.inside,
                        "pit": pit_value,
                        "crps_mps": crps_value,
                    }
                )
    return scored


def reading_seed(config: PredictorConfig, m: Measurement) -> int:
    """The seed of one reading's PIT and CRPS (its detector errors and ties): the same
    reading of the same cut always scores the same, wherever it is scored."""
    return zlib.crc32(f"{config.ensemble.seed}/{m.cut_id}/{m.detector_id}".encode())


def _scores(
    outcome: MatchOutcome, kept: CutEnsemble | None, m: Measurement, config: PredictorConfig
) -> tuple[float, float]:
    """The PIT [-] and CRPS [m/s] of a scored reading against its cut's release-time
    ensemble: the predictor's, when it gives them, else from the ensemble it kept
    (:func:`~hump_predictor.service.metrics.reading_scores`); NaN without one."""
    given = (getattr(outcome, "pit", math.nan), getattr(outcome, "crps_mps", math.nan))
    if all(math.isfinite(v) for v in given) or kept is None:
        return float(given[0]), float(given[1])
    run = kept.run
    return reading_scores(
        run.speed_mps,
        run.arrived,
        run.chainage_m,
        m.chainage_m,
        m.speed_mps,
        config.update.detector_sigma_mps,
        reading_seed(config, m),
    )


def _day_of(stamp_s: float) -> str:
    """The calendar day (UTC, ``YYYY-MM-DD``) of a time [s since epoch]."""
    import datetime

    return datetime.datetime.fromtimestamp(stamp_s, tz=datetime.UTC).date().isoformat()


@dataclass(frozen=True)
class RouteSurvey:
    """What one route's detector data say about its surveyed extra resistance.

    Attributes
    ----------
    track : str
    split : str
        The point where the route's own part begins: its last switch (the last retarder on a
        route without a switch).
    split_m : float
        Its chainage [m].
    runs : int
        Runs with readings on both sides of it.
    offset_permille : float
        Mean over the runs of the f_eq implied by the readings beyond ``split`` (rolled on
        from there with the f_eq the readings before it imply) minus that f_eq [‰]: the
        extra resistance of the route's own part that the survey misses (negative: that it
        overstates).  A gradient error of the opposite sign looks the same.
    offset_se_permille : float
        Its standard error [‰]; NaN with a single run.
    """

    track: str
    split: str
    split_m: float
    runs: int
    offset_permille: float
    offset_se_permille: float

    @property
    def significant(self) -> bool:
        """Whether the offset exceeds chance (3 standard errors) and matters
        (:data:`MATERIAL_OFFSET_PERMILLE`)."""
        return (
            abs(self.offset_permille) > 3 * self.offset_se_permille
            and abs(self.offset_permille) > MATERIAL_OFFSET_PERMILLE
        )


def route_surveys(runs: Sequence[CoastingRun], config: PredictorConfig) -> list[RouteSurvey]:
    """Per route (in yard order), how far its detector data disagree with its surveyed extra
    resistance (:class:`RouteSurvey`), over the runs of a known loading; routes with fewer
    than :data:`MIN_RUNS_PER_CLASS` usable runs are left out."""
    unidentified = [(math.nan, math.nan)] * len(runs)
    summaries = summarise(runs, config, unidentified)
    return surveys_of(with_details(runs, summaries, config, noise=False), config)


def surveys_of(summaries: Sequence[RunSummary], config: PredictorConfig) -> list[RouteSurvey]:
    """:func:`route_surveys` from the runs' summaries with their offsets
    (:func:`with_details`)."""
    out = []
    for track in config.yard.tracks:
        split = _split_point(config.yard.route(track))
        if split is None:
            continue
        offsets = [
            s.offset_permille
            for s in summaries
            if s.track == track
            and s.loading is not Loading.UNKNOWN
            and math.isfinite(s.offset_permille)
        ]
        if len(offsets) >= MIN_RUNS_PER_CLASS:
            out.append(
                RouteSurvey(
                    track,
                    split.name,
                    split.chainage_m,
                    len(offsets),
                    float(np.mean(offsets)),
                    float(np.std(offsets, ddof=1) / np.sqrt(len(offsets))),
                )
            )
    return out


def _split_point(route: Route) -> RoutePoint | None:
    """Where a route's own part begins: its last switch, or its last retarder without one."""
    for kind in (PointKind.SWITCH, PointKind.RETARDER):
        points = [p for p in route.points if p.kind is kind]
        if points:
            return points[-1]
    return None


def _offset(route: Route, split_m: float, run: CoastingRun, config: PredictorConfig) -> float:
    """f_eq implied beyond ``split_m`` [m] minus f_eq implied before it [‰]; NaN when a side
    has no reading or is not identified."""
    usable = _usable(route, run.measurements)
    before = [m for m in usable if m.chainage_m < split_m]
    beyond = [m for m in usable if m.chainage_m > split_m]
    if not before or not beyond:
        return math.nan
    f_before, _ = _fit(route, run, before, config)
    if not math.isfinite(f_before):
        return math.nan
    profile, (column,) = _with_points(route.profile(), [split_m])
    caps = _caps_for(profile, route, config)
    speed = float(_roll(profile, run, np.array([f_before]), config, caps)[0, column])
    if not speed > 0:  # it stops before the split on the f_eq of the readings before it
        return math.nan
    f_beyond, _ = _fit(route, run, beyond, config, start=(split_m, speed))
    return f_beyond - f_before


def survey_warnings(surveys: Sequence[RouteSurvey]) -> list[str]:
    """Warnings for the routes whose detector data disagree with their survey more than
    chance allows."""
    return [
        f"track {s.track}: beyond {s.split} ({s.split_m:g} m) the speeds imply "
        f"{s.offset_permille:+.2f} permille of resistance the survey does not have "
        f"(3 sigma = {3 * s.offset_se_permille:.2f}, {s.runs} runs). The fitted f_eq of the "
        "cuts to this track absorbs it on their last detectors; most likely the surveyed switch "
        "and curve resistance (or the gradient, which speed data cannot tell apart) of this "
        "route's own sections is off. Check that part of the yard file."
        for s in surveys
        if s.significant
    ]


@dataclass(frozen=True)
class Comparison:
    """Champion (the calibration in force) against challenger on the same blind runs: RMSE,
    bias and MAE of (measured - P50) [m/s], P5-P95 coverage [-] and mean CRPS [m/s]."""

    champion_rmse_mps: float
    challenger_rmse_mps: float
    champion_coverage: float
    challenger_coverage: float
    swap: bool
    reason: str
    champion_crps_mps: float = math.nan
    challenger_crps_mps: float = math.nan
    champion_bias_mps: float = math.nan
    challenger_bias_mps: float = math.nan
    champion_mae_mps: float = math.nan
    challenger_mae_mps: float = math.nan


def compare(champion: Scored, challenger: Scored, target_coverage: float = 0.90) -> Comparison:
    """Recommend the challenger only if it predicts better: a lower mean CRPS (the proper
    score of the whole distribution; the RMSE of P50 where a side has no CRPS), and a P5-P95
    coverage no further from ``target_coverage`` [-] than the champion's (+0.02)."""

    def totals(scored: Scored) -> tuple[float, float, float, float, float]:
        errors, inside = scored.column("error_mps"), scored.column("inside")
        crps = scored.column("crps_mps")
        crps = crps[np.isfinite(crps)]
        if errors.size == 0:
            return math.nan, math.nan, math.nan, math.nan, math.nan
        return (
            float(np.sqrt(np.mean(errors**2))),
            float(inside.mean()),
            float(crps.mean()) if crps.size else math.nan,
            float(errors.mean()),
            float(np.abs(errors).mean()),
        )

    rmse_a, cov_a, crps_a, bias_a, mae_a = totals(champion)
    rmse_b, cov_b, crps_b, bias_b, mae_b = totals(challenger)
    by_crps = math.isfinite(crps_a) and math.isfinite(crps_b)
    score, score_a, score_b = ("CRPS", crps_a, crps_b) if by_crps else ("RMSE", rmse_a, rmse_b)
    better = score_b < score_a
    calibrated = abs(cov_b - target_coverage) <= abs(cov_a - target_coverage) + 0.02
    swap = bool(better and calibrated)
    if swap:
        reason = f"challenger {score} {score_b:.4f} < {score_a:.4f} m/s, coverage {cov_b:.0%}"
    elif not better:
        reason = f"challenger {score} {score_b:.4f} m/s is not below the champion's {score_a:.4f}"
    else:
        reason = (
            f"challenger coverage {cov_b:.0%} is further from {target_coverage:.0%} "
            f"than the champion's {cov_a:.0%}"
        )
    return Comparison(
        rmse_a, rmse_b, cov_a, cov_b, swap, reason, crps_a, crps_b, bias_a, bias_b, mae_a, mae_b
    )
