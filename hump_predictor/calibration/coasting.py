"""Resistance calibration from recorded coasting runs, with blind validation.

The protocol of the paper's Section 4.4:

1. The runs are split into a calibration and a validation subset, by day or
   by run, with a seed; the split is recorded.
2. On the calibration subset only, each cut's equivalent resistance f_eq is
   identified from its measured speeds.  Geometry (the surveyed profile), mass
   (weighed) and release speed (radar) stay as observed, and the wind is the
   recorded one; f_eq is the only unknown.  The per-cut values give a gamma
   prior per season and loading state.
3. The priors are applied, unchanged, to the blind validation subset through
   the same predictor the node runs, and the release-time predictions are
   scored against the measured speeds.

Speed data alone cannot separate a gradient error from a resistance error:
a fitted f_eq absorbs a consistent profile bias.  The tell-tale is a residual
that changes along the chainage, which is tested for and reported.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.season import SeasonCalibration
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.physics.profile import Chainage, Profile
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.service.metrics import RunningMetrics
from hump_predictor.service.predictor import Predictor
from hump_predictor.uncertainty.distributions import Gamma

Event = WindSample | Release | Measurement  # a recorded event, in the core's types
F_GRID_PERMILLE = np.linspace(0.1, 10.0, 397)  # candidate f_eq values of the search
WIND_CLASS_MPS = 2.0  # |u_w| below this is "calm"
MIN_RUNS_PER_CLASS = 3
MATERIAL_DRIFT_PERMILLE = 0.1  # f_eq drift along the route worth a warning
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


def season_of(stamp_s: float) -> str:
    """Meteorological season (northern hemisphere) of a time [s since epoch]."""
    import datetime

    month = datetime.datetime.fromtimestamp(stamp_s, tz=datetime.UTC).month
    return SEASON_OF_MONTH[month]


def runs_from_events(
    events: Iterable[Event], config: PredictorConfig, season: str | None = None
) -> list[CoastingRun]:
    """Group recorded wind, releases and measurements into coasting runs.

    Events are taken in time order; the wind at each release is the node's
    estimate from the samples before it.  ``season`` forces one season for all
    runs; by default it is the meteorological season of the release date.
    """
    import datetime

    predictor = Predictor(config, 0.0)
    found: list[tuple[Release, float, list[Measurement]]] = []
    latest: dict[str, int] = {}  # a measurement belongs to the latest release of its cut id
    for event in sorted(events, key=lambda e: e.stamp_s):
        if isinstance(event, WindSample):
            predictor.on_wind(event, event.stamp_s)
        elif isinstance(event, Release):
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
    """The f_eq [permille] that best explains one run's measured speeds, and its RMS
    residual [m/s]; NaN when the run has no usable measurement.

    All other inputs are fixed at their observed values; the search runs every
    candidate of ``F_GRID_PERMILLE`` as one vectorised ensemble, then refines the
    least-squares minimum by a parabola through its neighbours.
    """
    measures = [
        m
        for m in run.measurements
        if 0.0 < m.chainage_m <= config.profile.chainage_m[-1] and m.speed_mps > 0
    ]
    if not measures:
        return math.nan, math.nan
    profile, columns = _with_points(config.profile, [m.chainage_m for m in measures])
    speeds = _roll(profile, run, F_GRID_PERMILLE, config)[:, columns]
    target = np.array([m.speed_mps for m in measures])
    sse = np.where(np.isfinite(speeds), (speeds - target) ** 2, 1e6).sum(axis=1)
    best = int(np.argmin(sse))
    f_hat = F_GRID_PERMILLE[best]
    if 0 < best < F_GRID_PERMILLE.size - 1:
        y0, y1, y2 = sse[best - 1 : best + 2]
        curvature = y0 - 2 * y1 + y2
        if curvature > 0:
            step = F_GRID_PERMILLE[1] - F_GRID_PERMILLE[0]
            f_hat += 0.5 * step * (y0 - y2) / curvature
    return float(f_hat), float(np.sqrt(sse[best] / len(measures)))


def _roll(
    profile: Profile, run: CoastingRun, f_permille: np.ndarray, config: PredictorConfig
) -> np.ndarray:
    """Speeds [m/s] at ``profile``'s chainages of one run, one row per f_eq value."""
    r = run.release
    vehicle = config.vehicle
    area = vehicle.frontal_area_m2 if math.isnan(r.frontal_area_m2) else r.frontal_area_m2
    cd = vehicle.drag_coefficient if math.isnan(r.drag_coefficient) else r.drag_coefficient
    samples = SampleSet(
        release_speed_mps=r.speed_mps,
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
        speed_caps_mps=_caps_for(profile, config),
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


def _caps_for(profile: Profile, config: PredictorConfig) -> dict[int, float]:
    names = list(profile.chainage_names)
    original = config.profile.chainage_names
    return {names.index(original[i]): v for i, v in config.decision.speed_caps_mps.items()}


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
    """Measured against release-time predicted speeds of the validation runs."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    by_class: dict[tuple[str, str], RunningMetrics] = field(default_factory=dict)

    def add(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        key = (row["loading"], row["wind_class"])
        self.by_class.setdefault(key, RunningMetrics()).add(row["error_mps"], row["inside"])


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

    The recorded events are replayed through one :class:`Predictor` per season,
    exactly as the node would see them; only the validation runs' releases are
    scored.
    """
    scored = Scored()
    wanted = {id(r.release): r for r in runs}
    for season in sorted({r.season for r in runs}):
        values = dict(config.values)
        if season in calibrations:
            values.update(calibrations[season].as_parameters())
        if season in config.calibration.seasons:
            values["calibration.active_season"] = season
        values["update.enabled"] = False
        predictor = Predictor(PredictorConfig.from_parameters(values), 0.0)
        current: dict[str, CoastingRun] = {}
        for event in sorted(events, key=lambda e: e.stamp_s):
            if isinstance(event, WindSample):
                predictor.on_wind(event, event.stamp_s)
            elif isinstance(event, Release):
                run = wanted.get(id(event))
                current.pop(event.cut_id, None)
                if run is not None and run.season == season:
                    predictor.on_release(event, event.stamp_s)
                    current[event.cut_id] = run
            elif isinstance(event, Measurement) and event.cut_id in current:
                run = current[event.cut_id]
                outcome = predictor.on_measurement(event, event.stamp_s)
                if outcome.rejected:
                    continue
                scored.add(
                    {
                        "run": run.key,
                        "season": season,
                        "loading": Loading(run.release.loading).label,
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


def profile_consistency(
    runs: Sequence[CoastingRun],
    config: PredictorConfig,
) -> dict[str, tuple[float, float, int]]:
    """Per loading state: mean and standard error of f_eq identified from each run's last
    detector minus f_eq from its first detector [permille], and the number of runs.

    With a true profile both estimate the same f_eq; a consistent difference means
    the resistance the speeds imply changes along the route, which is what a
    gradient (survey) error on part of the route looks like.
    """
    differences: dict[str, list[float]] = {}
    for run in runs:
        usable = [
            m
            for m in run.measurements
            if 0.0 < m.chainage_m <= config.profile.chainage_m[-1] and m.speed_mps > 0
        ]
        if len(usable) < 2 or run.release.loading is Loading.UNKNOWN:
            continue
        first = identify(replace(run, measurements=(usable[0],)), config)[0]
        last = identify(replace(run, measurements=(usable[-1],)), config)[0]
        if math.isfinite(first) and math.isfinite(last):
            differences.setdefault(Loading(run.release.loading).label, []).append(last - first)
    return {
        loading: (float(np.mean(d)), float(np.std(d, ddof=1) / np.sqrt(len(d))), len(d))
        for loading, d in sorted(differences.items())
        if len(d) >= MIN_RUNS_PER_CLASS
    }


def identifiability_warnings(consistency: dict[str, tuple[float, float, int]]) -> list[str]:
    """Warnings where f_eq changes along the route more than chance allows."""
    warnings = []
    for loading, (mean, se, count) in consistency.items():
        if abs(mean) > 3 * se and abs(mean) > MATERIAL_DRIFT_PERMILLE:
            warnings.append(
                f"{loading}: the speeds at the last detector imply an f_eq {mean:+.2f} permille "
                f"away from the first detector's (3 sigma = {3 * se:.2f}, {count} runs). The "
                "fitted resistance is absorbing something that changes along the route, most "
                "likely a gradient (survey) error: speed data alone cannot tell the two apart. "
                "Check the profile survey before trusting this calibration."
            )
    return warnings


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
