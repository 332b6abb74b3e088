"""Resistance calibration from recorded coasting runs, with blind validation.

The protocol of the paper's Section 4.4, on the yard's route tree:

1. The runs are split into a calibration and a validation subset, by day or
   by run, with a seed; the split is recorded.
2. On the calibration subset only, each cut's equivalent resistance f_eq is
   identified from its measured speeds, on the cut's own route: the route to
   its destination track (after any re-route), with the surveyed switch and
   curve resistance of each of its sections, its retarders at their braking
   positions' exit speeds, and report points at the detectors' chainages
   (the coupling reading at its own chainage).  Geometry (the surveyed yard),
   mass (weighed) and release speed (radar) stay as observed, and the wind is
   the recorded one; f_eq is the only unknown.  The per-cut values give a
   gamma prior per season and loading state (the mechanical resistance
   classes).
3. The priors are applied, unchanged, to the blind validation subset through
   the same predictor the node runs (wind, occupancy reports and releases
   replayed as the node saw them), and the release-time predictions are
   scored against the measured speeds: per loading state and season, per
   route group (the tracks behind one group retarder) and per wind class.

Speed data alone cannot separate a gradient error from a resistance error:
a fitted f_eq absorbs a consistent profile bias.  Where a route's extra
resistance is wrong, the speeds on its own sections (after its last switch)
imply another f_eq than those before; :func:`route_surveys` identifies that
difference per route, in per mille, and :func:`survey_warnings` reports the
routes where it exceeds chance.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.season import SeasonCalibration
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.physics.profile import Chainage, Profile
from hump_predictor.physics.yard import PointKind, Route, RoutePoint
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.metrics import RunningMetrics
from hump_predictor.service.predictor import Predictor, route_group
from hump_predictor.uncertainty.distributions import Gamma

Event = WindSample | Release | Measurement | Occupancy  # a recorded input, in the core's types
F_GRID_PERMILLE = np.linspace(0.1, 10.0, 397)  # candidate f_eq values of the search
WIND_CLASS_MPS = 2.0  # |u_w| below this is "calm"
MIN_RUNS_PER_CLASS = 3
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
    """

    release: Release
    wind_mps: float
    measurements: tuple[Measurement, ...]
    day: str
    season: str

    @property
    def key(self) -> str:
        return f"{self.day}/{self.release.cut_id}"

    @property
    def track(self) -> str:
        """The destination track, after any re-route."""
        return self.release.destination_track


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
    found: list[tuple[Release, float, list[Measurement]]] = []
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
            found.append((event, predictor.wind.estimate(event.stamp_s).mean_mps, []))
        elif isinstance(event, Measurement) and event.cut_id in latest:
            found[latest[event.cut_id]][2].append(event)
    runs = []
    for release, wind, measured in found:
        day = datetime.datetime.fromtimestamp(release.stamp_s, tz=datetime.UTC).date()
        runs.append(
            CoastingRun(
                release,
                wind,
                tuple(measured),
                day.isoformat(),
                season or season_of(release.stamp_s),
            )
        )
    return runs


def unrouted(runs: Sequence[CoastingRun], config: PredictorConfig) -> list[CoastingRun]:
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


def split_runs(runs: Sequence[CoastingRun], by: str, fraction: float, seed: int) -> Split:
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
    its best f_eq lies at the edge of ``F_GRID_PERMILLE``.

    All other inputs are fixed at their observed values; the search runs every
    candidate of ``F_GRID_PERMILLE`` as one vectorised ensemble, then refines the
    least-squares minimum by a parabola through its neighbours.
    """
    route = _route(run, config)
    if route is None:
        return math.nan, math.nan
    return _fit(route, run, _usable(route, run.measurements), config)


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
    if not measures:
        return math.nan, math.nan
    profile, columns = _with_points(route.profile(), [m.chainage_m for m in measures])
    caps = _caps_for(profile, route, config)
    speeds = _roll(profile, run, F_GRID_PERMILLE, config, caps, start)[:, columns]
    target = np.array([m.speed_mps for m in measures])
    sse = np.where(np.isfinite(speeds), (speeds - target) ** 2, 1e6).sum(axis=1)
    best = int(np.argmin(sse))
    if best in (0, F_GRID_PERMILLE.size - 1):  # at the edge of the search: not identified
        return math.nan, math.nan
    y0, y1, y2 = sse[best - 1 : best + 2]
    f_hat = F_GRID_PERMILLE[best]
    curvature = y0 - 2 * y1 + y2
    if curvature > 0:
        step = F_GRID_PERMILLE[1] - F_GRID_PERMILLE[0]
        f_hat += 0.5 * step * (y0 - y2) / curvature
    return float(f_hat), float(np.sqrt(sse[best] / len(measures)))


def _roll(
    profile: Profile,
    run: CoastingRun,
    f_permille: np.ndarray,
    config: PredictorConfig,
    caps: Mapping[int, float],
    start: tuple[float, float] | None = None,
) -> np.ndarray:
    """Speeds [m/s] at ``profile``'s chainages of one run, one row per f_eq value, from the
    release (or from ``start`` = (chainage [m], speed [m/s])); ``caps``: the retarders' exit
    speeds [m/s] by report index."""
    r = run.release
    vehicle = config.vehicle
    area = vehicle.frontal_area_m2 if math.isnan(r.frontal_area_m2) else r.frontal_area_m2
    cd = vehicle.drag_coefficient if math.isnan(r.drag_coefficient) else r.drag_coefficient
    chainage_m, speed_mps = start if start is not None else (0.0, r.speed_mps)
    samples = SampleSet(
        release_speed_mps=speed_mps,
        mass_kg=r.mass_kg,
        kappa=vehicle.kappa,
        frontal_area_m2=area,
        drag_coefficient=cd,
        resistance_permille=f_permille,
        gradient_offset_permille=0.0,
        wind_mps=run.wind_mps,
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


@dataclass(frozen=True)
class ClassFit:
    """The fitted prior of one (season, loading) class."""

    season: str
    loading: str
    runs: int
    mean_permille: float
    std_permille: float


def fit_classes(
    runs: Sequence[CoastingRun],
    config: PredictorConfig,
) -> tuple[list[ClassFit], dict[str, float]]:
    """Identify every run and fit a gamma prior (mean, std) per season and loading.

    Runs of unknown loading are not used: a prior per loading state needs the state.
    Returns the fits and the per-run f_eq estimates [permille], by run key.
    """
    estimates: dict[str, float] = {}
    groups: dict[tuple[str, str], list[float]] = {}
    for run in runs:
        if run.release.loading is Loading.UNKNOWN:
            continue
        f_hat, _ = identify(run, config)
        if math.isfinite(f_hat):
            estimates[run.key] = f_hat
            groups.setdefault((run.season, Loading(run.release.loading).label), []).append(f_hat)
    fits = [
        ClassFit(
            season,
            loading,
            len(values),
            float(np.mean(values)),
            float(np.std(values, ddof=1)) if len(values) > 1 else math.nan,
        )
        for (season, loading), values in sorted(groups.items())
        if len(values) >= MIN_RUNS_PER_CLASS
    ]
    return fits, estimates


def calibrations_from(
    fits: Sequence[ClassFit], config: PredictorConfig, calibration_id: str
) -> dict[str, SeasonCalibration]:
    """Season calibrations from class fits; a class without a fit keeps the current prior."""
    out = {}
    for season in sorted({f.season for f in fits}):
        current = config.calibration.seasons.get(season, config.calibration.active)
        by_loading = {
            f.loading: Gamma(f.mean_permille, max(f.std_permille, 0.05))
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


@dataclass
class Scored:
    """Measured against release-time predicted speeds of the validation runs.

    Attributes
    ----------
    rows : list of dict
        One scored measurement each: the run, ``season``, ``loading``, ``wind_class``,
        ``track``, ``route_group``, the detector and its chainage, the measured and
        predicted speeds and the error [m/s], and whether it fell inside P5-P95.
    """

    rows: list[dict[str, Any]] = field(default_factory=list)

    def metrics(self, *keys: str) -> dict[tuple[str, ...], RunningMetrics]:
        """The metrics of the rows grouped by the values of ``keys`` (e.g. ``"season",
        "loading"`` or ``"route_group"``), in sorted order."""
        out: dict[tuple[str, ...], RunningMetrics] = {}
        for row in sorted(self.rows, key=lambda r: tuple(str(r[k]) for k in keys)):
            group = tuple(str(row[k]) for k in keys)
            out.setdefault(group, RunningMetrics()).add(row["error_mps"], row["inside"])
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
        predictor = Predictor(PredictorConfig.from_parameters(values, config.yard), 0.0)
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
                outcome = predictor.on_measurement(event, event.stamp_s)
                if outcome.rejected:
                    continue
                scored.rows.append(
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
                    }
                )
    return scored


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
    out = []
    for track in config.yard.tracks:
        route = config.yard.route(track)
        split = _split_point(route)
        if split is None:
            continue
        offsets = [
            offset
            for run in runs
            if run.track == track and run.release.loading is not Loading.UNKNOWN
            for offset in [_offset(route, split.chainage_m, run, config)]
            if math.isfinite(offset)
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
    """Champion (the calibration in force) against challenger on the same blind runs."""

    champion_rmse_mps: float
    challenger_rmse_mps: float
    champion_coverage: float
    challenger_coverage: float
    swap: bool
    reason: str


def compare(champion: Scored, challenger: Scored, target_coverage: float = 0.90) -> Comparison:
    """Recommend the challenger only if it predicts better: a lower RMSE, and a P5-P95
    coverage no further from ``target_coverage`` [-] than the champion's (+0.02)."""

    def totals(scored: Scored) -> tuple[float, float]:
        errors = np.array([r["error_mps"] for r in scored.rows])
        inside = np.array([r["inside"] for r in scored.rows])
        if errors.size == 0:
            return math.nan, math.nan
        return float(np.sqrt(np.mean(errors**2))), float(inside.mean())

    rmse_a, cov_a = totals(champion)
    rmse_b, cov_b = totals(challenger)
    better = rmse_b < rmse_a
    calibrated = abs(cov_b - target_coverage) <= abs(cov_a - target_coverage) + 0.02
    swap = bool(better and calibrated)
    if swap:
        reason = f"challenger RMSE {rmse_b:.4f} < {rmse_a:.4f} m/s, coverage {cov_b:.0%}"
    elif not better:
        reason = f"challenger RMSE {rmse_b:.4f} m/s is not below the champion's {rmse_a:.4f}"
    else:
        reason = (
            f"challenger coverage {cov_b:.0%} is further from {target_coverage:.0%} "
            f"than the champion's {cov_a:.0%}"
        )
    return Comparison(rmse_a, rmse_b, cov_a, cov_b, swap, reason)
