"""A deterministic synthetic yard: wind, releases and downstream measurements with a hidden truth.

The generator stands in for a real hump yard when the node is developed, demonstrated or
tested.  Each cut's equivalent resistance f_eq [‰] is drawn from a :class:`TruthModel`
(per season and per true loading) that the node is *not* told; the cut is then rolled over
the profile with :func:`hump_predictor.physics.dynamics.integrate_distance` using its true values,
and the detectors report the true speeds plus sensor noise.  The truth of every cut is kept
in :attr:`SyntheticStream.truth` so that predictions can be scored against it.

Everything is seeded: the same arguments and ``seed`` always give the same stream.  Wind,
cuts and sensor noise draw from independent child streams of one ``numpy.random.SeedSequence``
so that, e.g., a change of the wind model leaves the cuts unchanged.

All numbers of the default models are illustrative (plausible for a medium hump yard of
standard-gauge wagons), not measurements of any yard.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hump_predictor.checks import InputError, finite, in_range
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import (
    MAX_AIR_DENSITY_KGPM3,
    MAX_DRAG_COEFFICIENT,
    MAX_FRONTAL_AREA_M2,
    MAX_KAPPA,
    MAX_WIND_MPS,
    MIN_AIR_DENSITY_KGPM3,
    MIN_MASS_KG,
    Loading,
    SampleSet,
)
from hump_predictor.physics.profile import Profile, default_yard
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.service.wind import along_track_mps
from hump_predictor.uncertainty.distributions import Gamma

SEASONS = ("winter", "spring", "summer", "autumn")
"""Season names accepted by the generator."""

DEFAULT_DETECTORS = ("retarder_1_entry", "switch_2", "retarder_2_entry", "coupling_point")
"""Chainage names of the default yard where speed detectors report."""

MAX_DURATION_S = 30 * 86_400.0
MAX_WAGON_MASS_KG = 200_000.0
"""Heaviest single wagon of a cut population [kg] (a plausibility limit of the model)."""

Event = WindSample | Release | Measurement
"""One event of the stream."""


def _loading_key(loading: Loading | str) -> Loading:
    if isinstance(loading, Loading):
        return loading
    try:
        return Loading[str(loading).upper()]
    except KeyError:
        raise InputError("loading", loading, "-", "empty or loaded") from None


def _check_season(season: str) -> str:
    if season not in SEASONS:
        raise InputError("season", season, "-", f"one of {list(SEASONS)}")
    return season


@dataclass(frozen=True)
class TruthModel:
    """The hidden truth of the yard: per-wagon resistance by season and true loading.

    Parameters
    ----------
    resistance_permille : mapping of (season, Loading) to Gamma
        Distribution of one wagon's equivalent resistance f_eq [‰] for each season of
        :data:`SEASONS` and each of ``Loading.EMPTY`` and ``Loading.LOADED``.  A cut's
        f_eq is the mass-weighted mean of its wagons' draws (resistance forces add up).
    air_density_kgpm3 : float
        True air density rho [kg/m^3], in (0.5, 2].
    """

    resistance_permille: Mapping[tuple[str, Loading], Gamma]
    air_density_kgpm3: float = 1.225

    def __post_init__(self) -> None:
        for season in SEASONS:
            for loading in (Loading.EMPTY, Loading.LOADED):
                dist = self.resistance_permille.get((season, loading))
                if not isinstance(dist, Gamma):
                    raise InputError(
                        f"truth.resistance_permille[{season}, {loading.label}]",
                        dist,
                        "permille",
                        "a Gamma distribution",
                    )
        in_range(
            "truth.air_density_kgpm3",
            self.air_density_kgpm3,
            "kg/m^3",
            MIN_AIR_DENSITY_KGPM3,
            MAX_AIR_DENSITY_KGPM3,
            low_open=True,
        )

    def distribution(self, season: str, loading: Loading | str) -> Gamma:
        """The per-wagon f_eq distribution [‰] of one season and true loading."""
        key = _loading_key(loading)
        if key is Loading.UNKNOWN:
            raise InputError("loading", loading, "-", "a true loading: empty or loaded")
        return self.resistance_permille[(_check_season(season), key)]


# Illustrative per-wagon f_eq [‰] (mean, std): cold grease makes winter worst, empty
# wagons roll worse and scatter more than loaded ones.
DEFAULT_RESISTANCE_PERMILLE: dict[str, dict[str, tuple[float, float]]] = {
    "winter": {"loaded": (1.9, 0.35), "empty": (2.8, 0.6)},
    "spring": {"loaded": (1.5, 0.35), "empty": (2.2, 0.6)},
    "summer": {"loaded": (1.3, 0.35), "empty": (1.9, 0.6)},
    "autumn": {"loaded": (1.6, 0.35), "empty": (2.4, 0.6)},
}


def default_truth() -> TruthModel:
    """The default :class:`TruthModel`, from :data:`DEFAULT_RESISTANCE_PERMILLE` (illustrative)."""
    return TruthModel(
        {
            (season, Loading[label.upper()]): Gamma(mean, std)
            for season, table in DEFAULT_RESISTANCE_PERMILLE.items()
            for label, (mean, std) in table.items()
        }
    )


def _check_range(
    name: str, bounds: tuple[float, float], unit: str, low: float, high: float
) -> None:
    lo = in_range(f"{name}[0]", bounds[0], unit, low, high)
    in_range(f"{name}[1]", bounds[1], unit, lo, high)


@dataclass(frozen=True)
class CutPopulation:
    """How the released cuts are made up (true values; illustrative defaults).

    Parameters
    ----------
    loaded_fraction, empty_fraction, unknown_fraction : float
        Shares of cuts reported as loaded, empty and ``Loading.UNKNOWN`` [-], summing to 1.
        A cut reported unknown still has a true loading, loaded with probability
        ``loaded_fraction / (loaded_fraction + empty_fraction)``.
    wagon_count_weights : tuple of float
        Probability of 1, 2, 3, ... wagons per cut [-], summing to 1.
    empty_mass_per_wagon_kg, loaded_mass_per_wagon_kg : (float, float)
        Uniform range of one wagon's gross mass [kg].
    release_speed_mps : (float, float)
        Uniform range of the true release speed [m/s].
    frontal_area_m2 : float
        True frontal area of a cut without override [m^2] (the node's configured value).
    drag_coefficient : float
        True C_D of a cut without override [-].
    kappa : float
        Rotating-mass coefficient [-].
    override_fraction : float
        Share of cuts whose release carries an area and C_D override [-]; their true values
        are drawn from ``override_area_m2`` and ``override_drag_coefficient`` and reported.
    override_area_m2 : (float, float)
        Uniform range of an overridden frontal area [m^2].
    override_drag_coefficient : (float, float)
        Uniform range of an overridden C_D [-].
    """

    loaded_fraction: float = 0.55
    empty_fraction: float = 0.35
    unknown_fraction: float = 0.10
    wagon_count_weights: tuple[float, ...] = (0.7, 0.2, 0.1)
    empty_mass_per_wagon_kg: tuple[float, float] = (20_000.0, 27_000.0)
    loaded_mass_per_wagon_kg: tuple[float, float] = (55_000.0, 88_000.0)
    release_speed_mps: tuple[float, float] = (0.4, 1.6)
    frontal_area_m2: float = 9.5
    drag_coefficient: float = 1.2
    kappa: float = 0.06
    override_fraction: float = 0.05
    override_area_m2: tuple[float, float] = (7.5, 11.5)
    override_drag_coefficient: tuple[float, float] = (1.0, 1.5)

    def __post_init__(self) -> None:
        shares = (self.loaded_fraction, self.empty_fraction, self.unknown_fraction)
        for name, value in zip(
            ("loaded_fraction", "empty_fraction", "unknown_fraction"), shares, strict=True
        ):
            in_range(f"cuts.{name}", value, "-", 0.0, 1.0)
        in_range(
            "cuts.loaded_fraction + empty_fraction + unknown_fraction",
            sum(shares),
            "-",
            1.0 - 1e-9,
            1.0 + 1e-9,
        )
        if self.loaded_fraction + self.empty_fraction <= 0.0:
            raise InputError(
                "cuts.loaded_fraction + empty_fraction",
                0.0,
                "-",
                "a positive share of cuts with a reported loading",
            )
        if not self.wagon_count_weights:
            raise InputError("cuts.wagon_count_weights", [], "-", "at least one weight")
        for i, weight in enumerate(self.wagon_count_weights):
            in_range(f"cuts.wagon_count_weights[{i}]", weight, "-", 0.0, 1.0)
        in_range(
            "sum(cuts.wagon_count_weights)",
            sum(self.wagon_count_weights),
            "-",
            1.0 - 1e-9,
            1.0 + 1e-9,
        )
        _check_range(
            "cuts.empty_mass_per_wagon_kg",
            self.empty_mass_per_wagon_kg,
            "kg",
            MIN_MASS_KG,
            MAX_WAGON_MASS_KG,
        )
        _check_range(
            "cuts.loaded_mass_per_wagon_kg",
            self.loaded_mass_per_wagon_kg,
            "kg",
            MIN_MASS_KG,
            MAX_WAGON_MASS_KG,
        )
        _check_range("cuts.release_speed_mps", self.release_speed_mps, "m/s", 0.05, 10.0)
        in_range("cuts.frontal_area_m2", self.frontal_area_m2, "m^2", 0.0, MAX_FRONTAL_AREA_M2)
        in_range("cuts.drag_coefficient", self.drag_coefficient, "-", 0.0, MAX_DRAG_COEFFICIENT)
        in_range("cuts.kappa", self.kappa, "-", 0.0, MAX_KAPPA)
        in_range("cuts.override_fraction", self.override_fraction, "-", 0.0, 1.0)
        _check_range(
            "cuts.override_area_m2", self.override_area_m2, "m^2", 0.0, MAX_FRONTAL_AREA_M2
        )
        _check_range(
            "cuts.override_drag_coefficient",
            self.override_drag_coefficient,
            "-",
            0.0,
            MAX_DRAG_COEFFICIENT,
        )


@dataclass(frozen=True)
class WindModel:
    """The anemometer's wind (illustrative defaults).

    The mean speed is an Ornstein-Uhlenbeck process around ``mean_speed_mps``; each sample
    adds turbulence.  The direction is a random walk with occasional shifts.  The gust is
    the sample's speed plus a positive gamma-distributed excursion, so gust >= speed.

    Parameters
    ----------
    mean_speed_mps : float
        Regime mean of the wind speed [m/s], in [0, 40].
    speed_std_mps : float
        Stationary standard deviation of the slow mean speed [m/s], >= 0.
    time_constant_s : float
        Mean-reversion time of the mean speed [s], > 0.
    turbulence_std_mps : float
        Sample-to-sample turbulence added to the mean speed [m/s], >= 0.
    direction_from_deg : float
        Initial direction the wind blows from [deg], in [0, 360).
    direction_walk_deg : float
        Random-walk standard deviation of the direction per sqrt(second) [deg/sqrt(s)], >= 0.
    shift_rate_per_h : float
        Mean number of sudden direction shifts per hour [1/h], >= 0.
    shift_deg : (float, float)
        Uniform range of a shift's magnitude [deg] (its sign is random).
    gust_factor : float
        Mean gust excursion as a share of the speed [-], >= 0 (plus ``gust_floor_mps``).
    gust_floor_mps : float
        Mean gust excursion added at any speed [m/s], > 0.
    period_s : float
        Sampling period of the anemometer [s], in (0, 600].
    anemometer_id : str
        ``WindSample.anemometer_id`` of every sample.
    """

    mean_speed_mps: float = 6.0
    speed_std_mps: float = 2.0
    time_constant_s: float = 600.0
    turbulence_std_mps: float = 0.3
    direction_from_deg: float = 250.0
    direction_walk_deg: float = 0.3
    shift_rate_per_h: float = 2.0
    shift_deg: tuple[float, float] = (20.0, 60.0)
    gust_factor: float = 0.35
    gust_floor_mps: float = 0.2
    period_s: float = 1.0
    anemometer_id: str = "anemometer_1"

    def __post_init__(self) -> None:
        in_range("wind.mean_speed_mps", self.mean_speed_mps, "m/s", 0.0, 40.0)
        in_range("wind.speed_std_mps", self.speed_std_mps, "m/s", 0.0, 20.0)
        in_range("wind.time_constant_s", self.time_constant_s, "s", 0.0, None, low_open=True)
        in_range("wind.turbulence_std_mps", self.turbulence_std_mps, "m/s", 0.0, 10.0)
        in_range("wind.direction_from_deg", self.direction_from_deg, "deg", 0.0, 360.0)
        in_range("wind.direction_walk_deg", self.direction_walk_deg, "deg/sqrt(s)", 0.0, 30.0)
        in_range("wind.shift_rate_per_h", self.shift_rate_per_h, "1/h", 0.0, 3600.0)
        _check_range("wind.shift_deg", self.shift_deg, "deg", 0.0, 180.0)
        in_range("wind.gust_factor", self.gust_factor, "-", 0.0, 5.0)
        in_range("wind.gust_floor_mps", self.gust_floor_mps, "m/s", 0.0, 10.0, low_open=True)
        in_range("wind.period_s", self.period_s, "s", 0.0, 600.0, low_open=True)
        if not isinstance(self.anemometer_id, str) or not self.anemometer_id.strip():
            raise InputError("wind.anemometer_id", self.anemometer_id, "-", "a non-empty id")


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the sensors' errors (Gaussian, unbiased).

    Parameters
    ----------
    release_speed_std_mps : float
        Radar at the release point [m/s], >= 0.
    mass_rel_std : float
        Weighing, relative to the true mass [-], in [0, 0.2].
    detector_speed_std_mps : float
        Downstream speed detectors [m/s], >= 0.
    """

    release_speed_std_mps: float = 0.03
    mass_rel_std: float = 0.01
    detector_speed_std_mps: float = 0.05

    def __post_init__(self) -> None:
        in_range("noise.release_speed_std_mps", self.release_speed_std_mps, "m/s", 0.0, 1.0)
        in_range("noise.mass_rel_std", self.mass_rel_std, "-", 0.0, 0.2)
        in_range("noise.detector_speed_std_mps", self.detector_speed_std_mps, "m/s", 0.0, 1.0)


@dataclass(frozen=True)
class CutTruth:
    """What really happened to one cut.

    Attributes
    ----------
    cut_id : str
    release_stamp_s : float
        Release time [s since epoch].
    season : str
    true_loading, reported_loading : Loading
    wagon_count : int
    resistance_permille : float
        True f_eq of the cut [‰].
    release_speed_mps : float
        True release speed [m/s].
    mass_kg : float
        True mass [kg].
    frontal_area_m2, drag_coefficient, kappa : float
        True values used in the roll [m^2], [-], [-].
    override : bool
        Whether the release reported ``frontal_area_m2`` and ``drag_coefficient``.
    wind_along_track_mps : float
        Along-track wind used for the whole roll [m/s], positive = tailwind.
    arrived : bool
        Whether the cut reached the last detector.
    stop_chainage_m : float
        Where the cut stopped [m]; NaN if it rolled to the end of the profile.
    speed_mps : dict of str to float
        True speed at each detector [m/s]; NaN where it did not arrive.
    time_s : dict of str to float
        True time after release at each detector [s]; NaN where it did not arrive.
    """

    cut_id: str
    release_stamp_s: float
    season: str
    true_loading: Loading
    reported_loading: Loading
    wagon_count: int
    resistance_permille: float
    release_speed_mps: float
    mass_kg: float
    frontal_area_m2: float
    drag_coefficient: float
    kappa: float
    override: bool
    wind_along_track_mps: float
    arrived: bool
    stop_chainage_m: float
    speed_mps: dict[str, float] = field(default_factory=dict)
    time_s: dict[str, float] = field(default_factory=dict)

    def to_record(self) -> dict[str, object]:
        """A JSON-ready dict: loadings as labels, NaN as None."""

        def clean(value: float) -> float | None:
            return float(value) if math.isfinite(value) else None

        return {
            "cut_id": self.cut_id,
            "release_stamp_s": self.release_stamp_s,
            "season": self.season,
            "true_loading": self.true_loading.label,
            "reported_loading": self.reported_loading.label,
            "wagon_count": self.wagon_count,
            "resistance_permille": self.resistance_permille,
            "release_speed_mps": self.release_speed_mps,
            "mass_kg": self.mass_kg,
            "frontal_area_m2": self.frontal_area_m2,
            "drag_coefficient": self.drag_coefficient,
            "kappa": self.kappa,
            "override": self.override,
            "wind_along_track_mps": self.wind_along_track_mps,
            "arrived": self.arrived,
            "stop_chainage_m": clean(self.stop_chainage_m),
            "speed_mps": {k: clean(v) for k, v in self.speed_mps.items()},
            "time_s": {k: clean(v) for k, v in self.time_s.items()},
        }


@dataclass(frozen=True)
class SyntheticStream:
    """A generated stream and its truth.

    Attributes
    ----------
    events : list of WindSample | Release | Measurement
        Sorted by ``stamp_s`` (ties: wind, then releases, then measurements).
    truth : list of CutTruth
        One record per released cut, in release order.
    start_s : float
        First instant of the stream [s since epoch]; the first wind sample is stamped here.
    end_s : float
        Last instant [s since epoch]: releases happen in ``[start_s, start_s + duration_s)``,
        but wind samples continue until the last measurement of the last cut, so
        ``end_s >= start_s + duration_s`` in general.
    seed : int
    season : str
    track_bearing_deg : float
        Direction of motion of the cuts, clockwise from north [deg].
    detectors : dict of str to float
        Detector name (``Measurement.detector_id``) -> chainage [m].
    """

    events: list[Event]
    truth: list[CutTruth]
    start_s: float
    end_s: float
    seed: int
    season: str
    track_bearing_deg: float
    detectors: dict[str, float]

    @property
    def wind(self) -> list[WindSample]:
        """The wind samples, in time order."""
        return [e for e in self.events if isinstance(e, WindSample)]

    @property
    def releases(self) -> list[Release]:
        """The releases, in time order."""
        return [e for e in self.events if isinstance(e, Release)]

    @property
    def measurements(self) -> list[Measurement]:
        """The measurements, in time order."""
        return [e for e in self.events if isinstance(e, Measurement)]

    def truth_records(self) -> list[dict[str, object]]:
        """The truth as JSON-ready dicts (:meth:`CutTruth.to_record`), in release order."""
        return [t.to_record() for t in self.truth]

    def to_jsonl(self, path: str | Path) -> None:
        """Write the truth sidecar: one JSON object per cut and line (see :meth:`truth_records`).

        Parameters
        ----------
        path : str or Path
            Output file, overwritten.
        """
        write_jsonl(path, self.truth_records())


def write_jsonl(path: str | Path, records: Iterable[Mapping[str, object]]) -> None:
    """Write ``records`` as JSON lines (UTF-8, one object per line) to ``path``."""
    with open(path, "w", encoding="utf-8") as handle:
        for record in records:
            handle.write(json.dumps(record, ensure_ascii=False, allow_nan=False) + "\n")


class _WindProcess:
    """The wind model's state, advanced in blocks so the series can be extended."""

    def __init__(self, model: WindModel, rng: np.random.Generator) -> None:
        self.model = model
        self.rng = rng
        self.mean = model.mean_speed_mps + model.speed_std_mps * rng.standard_normal()
        self.direction = model.direction_from_deg

    def advance(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next ``n`` samples: speed [m/s], direction from [deg], gust [m/s], each (n,)."""
        m, rng, dt = self.model, self.rng, self.model.period_s
        decay = math.exp(-dt / m.time_constant_s)
        kick = m.speed_std_mps * math.sqrt(1.0 - decay**2)
        z_mean, z_turb = rng.standard_normal(n), rng.standard_normal(n)
        z_dir = rng.standard_normal(n)
        shifted = rng.random(n) < m.shift_rate_per_h / 3600.0 * dt
        shift = rng.uniform(*m.shift_deg, n) * rng.choice((-1.0, 1.0), n)
        means = np.empty(n)
        for i in range(n):
            self.mean = m.mean_speed_mps + (self.mean - m.mean_speed_mps) * decay
            self.mean += kick * z_mean[i]
            means[i] = self.mean
        steps = m.direction_walk_deg * math.sqrt(dt) * z_dir + np.where(shifted, shift, 0.0)
        directions = self.direction + np.cumsum(steps)
        if n:
            self.direction = float(directions[-1])
        speed = np.clip(means + m.turbulence_std_mps * z_turb, 0.0, MAX_WIND_MPS)
        excursion_mps = m.gust_factor * speed + m.gust_floor_mps
        gust = speed + rng.gamma(2.0, excursion_mps / 2.0)
        return speed, np.mod(directions, 360.0), gust


def _resolve_detectors(profile: Profile, detectors: Sequence[str] | None) -> dict[str, float]:
    positions = dict(zip(profile.chainage_names, profile.chainage_m.tolist(), strict=True))
    if detectors is None:
        names = [n for n in DEFAULT_DETECTORS if n in positions] or list(positions)
    else:
        names = list(detectors)
        if not names:
            raise InputError("detectors", names, "-", "at least one chainage name")
        for name in names:
            if name not in positions:
                raise InputError(
                    "detectors", name, "-", f"a chainage name of the profile: {list(positions)}"
                )
        if len(set(names)) != len(names):
            raise InputError("detectors", names, "-", "unique chainage names")
    return {n: positions[n] for n in sorted(names, key=positions.__getitem__)}


@functools.lru_cache(maxsize=1)
def _default_retarder_exits() -> tuple[tuple[str, float], ...]:
    """The node's default retarders: (report chainage name, exit speed [m/s]) each."""
    config = PredictorConfig.from_parameters(defaults())
    names = config.profile.chainage_names
    decision = config.decision
    return tuple(
        (names[i], speed)
        for i, speed in zip(
            decision.retarder_indices, decision.retarder_exit_speeds_mps, strict=True
        )
    )


def _retarder_caps(profile: Profile, exits: Mapping[str, float] | None) -> dict[int, float]:
    if exits is None:  # the node's default retarders, where the profile has them
        exits = {
            name: speed
            for name, speed in _default_retarder_exits()
            if name in profile.chainage_names
        }
    caps = {}
    for name, speed in exits.items():
        if name not in profile.chainage_names:
            raise InputError(
                "retarder_exits_mps",
                name,
                "-",
                f"a report chainage of the profile {list(profile.chainage_names)}",
            )
        caps[profile.chainage_names.index(name)] = in_range(
            f"retarder_exits_mps[{name}]", speed, "m/s", 0.3, 15.0
        )
    return caps


@dataclass(frozen=True)
class _StreamSpan:
    """The checked timing arguments of :func:`generate_stream` [s]."""

    start_s: float
    duration_s: float
    bearing_deg: float
    interval_s: float
    jitter_s: float
    window_s: float


def _check_span(
    start_s: float,
    duration_s: float,
    seed: int,
    season: str,
    track_bearing_deg: float,
    release_interval_s: float,
    release_jitter_s: float,
    wind_window_s: float,
) -> _StreamSpan:
    start = in_range("start_s", start_s, "s", 0.0)
    duration = in_range("duration_s", duration_s, "s", 0.0, MAX_DURATION_S, low_open=True)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError("seed", seed, "-", "a non-negative integer")
    _check_season(season)
    bearing = finite("track_bearing_deg", track_bearing_deg, "deg")
    if not 0.0 <= bearing < 360.0:
        raise InputError("track_bearing_deg", track_bearing_deg, "deg", "a value in [0, 360) deg")
    interval = in_range("release_interval_s", release_interval_s, "s", 0.0, 3600.0, low_open=True)
    jitter = in_range("release_jitter_s", release_jitter_s, "s", 0.0)
    if jitter >= interval / 2.0:
        raise InputError(
            "release_jitter_s",
            release_jitter_s,
            "s",
            f"a value in [0, {interval / 2.0:g}) s (half the release interval)",
        )
    window = in_range("wind_window_s", wind_window_s, "s", 0.0, 3600.0, low_open=True)
    return _StreamSpan(start, duration, bearing, interval, jitter, window)


def _release_times(rng: np.random.Generator, span: _StreamSpan) -> np.ndarray:
    """Planned every interval after the start, jittered, and cut at the end of the span [s]."""
    planned = span.start_s + span.interval_s * np.arange(
        1, math.ceil(span.duration_s / span.interval_s) + 1
    )
    release_t = planned + rng.uniform(-span.jitter_s, span.jitter_s, planned.size)
    return release_t[release_t < span.start_s + span.duration_s]


@dataclass(frozen=True)
class _Cuts:
    """The true make-up of ``n`` released cuts, each field an array of shape (n,)."""

    reported: np.ndarray  # reported Loading
    true_loading: np.ndarray  # Loading.EMPTY or Loading.LOADED
    wagons: np.ndarray
    mass_kg: np.ndarray
    resistance_permille: np.ndarray
    release_speed_mps: np.ndarray
    override: np.ndarray  # bool: the release reports area and C_D
    frontal_area_m2: np.ndarray
    drag_coefficient: np.ndarray


def _draw_cuts(
    rng: np.random.Generator, n: int, cuts: CutPopulation, truth: TruthModel, season: str
) -> _Cuts:
    """Loadings (reported and true), wagons, masses, resistances, speeds and overrides."""
    reported = rng.choice(
        np.array([Loading.LOADED, Loading.EMPTY, Loading.UNKNOWN]),
        size=n,
        p=[cuts.loaded_fraction, cuts.empty_fraction, cuts.unknown_fraction],
    )
    p_loaded = cuts.loaded_fraction / (cuts.loaded_fraction + cuts.empty_fraction)
    hidden = np.where(rng.random(n) < p_loaded, Loading.LOADED, Loading.EMPTY)
    true_loading = np.where(reported == Loading.UNKNOWN, hidden, reported)
    weights = np.asarray(cuts.wagon_count_weights) / sum(cuts.wagon_count_weights)
    wagons = 1 + rng.choice(weights.size, size=n, p=weights)
    mass = np.empty(n)
    resistance = np.empty(n)
    for i in range(n):
        loaded = true_loading[i] == Loading.LOADED
        bounds = cuts.loaded_mass_per_wagon_kg if loaded else cuts.empty_mass_per_wagon_kg
        wagon_mass = rng.uniform(*bounds, wagons[i])
        wagon_f = truth.distribution(season, Loading(int(true_loading[i]))).sample(
            rng, int(wagons[i])
        )
        mass[i] = wagon_mass.sum()
        # resistance forces add up: the cut's f_eq is the mass-weighted mean
        resistance[i] = float(np.dot(wagon_mass, wagon_f) / mass[i])
    v0 = rng.uniform(*cuts.release_speed_mps, n)
    override = rng.random(n) < cuts.override_fraction
    area = np.where(override, rng.uniform(*cuts.override_area_m2, n), cuts.frontal_area_m2)
    cd = np.where(override, rng.uniform(*cuts.override_drag_coefficient, n), cuts.drag_coefficient)
    return _Cuts(reported, true_loading, wagons, mass, resistance, v0, override, area, cd)


def _wind_at_releases(
    along_mps: np.ndarray, wind_t: np.ndarray, release_t: np.ndarray, window_s: float
) -> np.ndarray:
    """Mean along-track wind [m/s] of the samples in the window before each release (all
    samples up to the release when the window holds none)."""
    wind_at_release = np.empty(release_t.size)
    for i, t in enumerate(release_t):
        recent = (wind_t > t - window_s) & (wind_t <= t)
        if not recent.any():
            recent = wind_t <= t
        wind_at_release[i] = float(np.mean(along_mps[recent]))
    return wind_at_release


def _roll(
    profile: Profile,
    cuts: _Cuts,
    kappa: float,
    wind_mps: np.ndarray,
    air_density_kgpm3: float,
    gravity_mps2: float,
    caps: Mapping[int, float],
    columns: list[int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True speed [m/s] and time after release [s] at the detectors, shape (n, detectors),
    NaN where a cut does not arrive, and each cut's stop chainage [m]."""
    n = cuts.mass_kg.size
    if not n:
        empty = np.empty((0, len(columns)))
        return empty, empty, np.empty(0)
    run = integrate_distance(
        profile,
        SampleSet(
            release_speed_mps=cuts.release_speed_mps,
            mass_kg=cuts.mass_kg,
            kappa=kappa,
            frontal_area_m2=cuts.frontal_area_m2,
            drag_coefficient=cuts.drag_coefficient,
            resistance_permille=cuts.resistance_permille,
            gradient_offset_permille=0.0,
            wind_mps=wind_mps,
            air_density_kgpm3=air_density_kgpm3,
        ),
        gravity_mps2=gravity_mps2,
        speed_caps_mps=caps,
    )
    return run.speed_mps[:, columns], run.time_s[:, columns], run.stop_chainage_m


def _releases(
    release_t: np.ndarray, cuts: _Cuts, speed_mps: np.ndarray, mass_kg: np.ndarray
) -> list[Release]:
    """The release events, as the release radar and the weighing report them."""
    return [
        Release(
            stamp_s=float(release_t[i]),
            cut_id=_cut_id(i),
            sequence=i + 1,
            speed_mps=float(speed_mps[i]),
            mass_kg=float(mass_kg[i]),
            wagon_count=int(cuts.wagons[i]),
            loading=Loading(int(cuts.reported[i])),
            frontal_area_m2=float(cuts.frontal_area_m2[i]) if cuts.override[i] else math.nan,
            drag_coefficient=float(cuts.drag_coefficient[i]) if cuts.override[i] else math.nan,
        )
        for i in range(release_t.size)
    ]


def _cut_id(index: int) -> str:
    return f"C{index + 1:04d}"


def _measurements(
    release_t: np.ndarray,
    detector_m: Mapping[str, float],
    true_speed: np.ndarray,
    true_time: np.ndarray,
    measured_mps: np.ndarray,
) -> list[Measurement]:
    """What the detectors report, in cut order: one per detector a cut reaches."""
    return [
        Measurement(
            stamp_s=float(release_t[i] + true_time[i, j]),
            cut_id=_cut_id(i),
            detector_id=name,
            chainage_m=detector_m[name],
            speed_mps=float(measured_mps[i, j]),
        )
        for i in range(release_t.size)
        for j, name in enumerate(detector_m)
        if np.isfinite(true_speed[i, j])
    ]


def _truths(
    release_t: np.ndarray,
    season: str,
    cuts: _Cuts,
    kappa: float,
    wind_at_release: np.ndarray,
    names: list[str],
    true_speed: np.ndarray,
    true_time: np.ndarray,
    stop_m: np.ndarray,
) -> list[CutTruth]:
    """What really happened to each cut."""
    return [
        CutTruth(
            cut_id=_cut_id(i),
            release_stamp_s=float(release_t[i]),
            season=season,
            true_loading=Loading(int(cuts.true_loading[i])),
            reported_loading=Loading(int(cuts.reported[i])),
            wagon_count=int(cuts.wagons[i]),
            resistance_permille=float(cuts.resistance_permille[i]),
            release_speed_mps=float(cuts.release_speed_mps[i]),
            mass_kg=float(cuts.mass_kg[i]),
            frontal_area_m2=float(cuts.frontal_area_m2[i]),
            drag_coefficient=float(cuts.drag_coefficient[i]),
            kappa=float(kappa),
            override=bool(cuts.override[i]),
            wind_along_track_mps=float(wind_at_release[i]),
            arrived=bool(np.isfinite(true_speed[i, -1])),
            stop_chainage_m=float(stop_m[i]),
            speed_mps={name: float(true_speed[i, j]) for j, name in enumerate(names)},
            time_s={name: float(true_time[i, j]) for j, name in enumerate(names)},
        )
        for i in range(release_t.size)
    ]


def _wind_samples(
    process: _WindProcess,
    first: tuple[np.ndarray, np.ndarray, np.ndarray],
    start_s: float,
    until_s: float,
) -> list[WindSample]:
    """The anemometer's samples from ``start_s`` on: the ``first`` block (speed, direction,
    gust), extended by ``process`` until ``until_s`` [s] (the last measurement)."""
    model = process.model
    speed, direction, gust = first
    n = speed.size
    extra = math.ceil((until_s - (start_s + model.period_s * (n - 1))) / model.period_s - 1e-9)
    if extra > 0:
        more = process.advance(extra)
        speed, direction, gust = (
            np.concatenate(pair) for pair in zip((speed, direction, gust), more, strict=True)
        )
        n += extra
    wind_t = start_s + model.period_s * np.arange(n)
    return [
        WindSample(
            stamp_s=float(t),
            anemometer_id=model.anemometer_id,
            speed_mps=float(s),
            direction_from_deg=float(d),
            gust_mps=float(g),
        )
        for t, s, d, g in zip(wind_t, speed, direction, gust, strict=True)
    ]


def generate_stream(
    start_s: float,
    duration_s: float,
    *,
    seed: int = 0,
    season: str = "summer",
    track_bearing_deg: float = 180.0,
    release_interval_s: float = 20.0,
    release_jitter_s: float = 4.0,
    profile: Profile | None = None,
    detectors: Sequence[str] | None = None,
    truth: TruthModel | None = None,
    cuts: CutPopulation | None = None,
    wind: WindModel | None = None,
    noise: SensorNoise | None = None,
    wind_window_s: float = 30.0,
    gravity_mps2: float = 9.81,
    retarder_exits_mps: Mapping[str, float] | None = None,
) -> SyntheticStream:
    """Generate a synthetic yard stream and its truth.

    Releases are planned at ``start_s + k * release_interval_s`` (k = 1, 2, ...) shifted by
    a uniform jitter in ``[-release_jitter_s, +release_jitter_s]``, as long as they fall
    before ``start_s + duration_s``; cut ids are ``C0001``, ``C0002``, ... and sequence
    numbers 1, 2, ... .  Wind samples start at ``start_s`` every ``wind.period_s`` and run
    until the last measurement (see :attr:`SyntheticStream.end_s`).  Each cut rolls over
    ``profile`` with its true values and the mean along-track wind of the samples in the
    ``wind_window_s`` before its release, constant over the roll.  A detector reports
    ``release stamp + true arrival time`` and ``true speed + noise``; a cut that stalls
    before a detector produces no measurement there.

    Parameters
    ----------
    start_s : float
        Start of the stream [s since epoch], >= 0.
    duration_s : float
        Span in which cuts are released [s], in (0, 30 days].
    seed : int
        Seed of all random draws, >= 0.
    season : str
        One of :data:`SEASONS`; selects the truth's resistance distributions.
    track_bearing_deg : float
        Direction of motion of the cuts, clockwise from north [deg], in [0, 360).
    release_interval_s : float
        Mean time between releases [s], in (0, 3600].
    release_jitter_s : float
        Largest shift of a release from its planned time [s], in [0, release_interval_s / 2).
    profile : Profile, optional
        The yard; :func:`hump_predictor.physics.profile.default_yard` by default.
    detectors : sequence of str, optional
        Names of the profile chainages with a speed detector.  By default those of
        :data:`DEFAULT_DETECTORS` that the profile has, or all its chainages if none.
    truth : TruthModel, optional
        :func:`default_truth` by default.
    cuts : CutPopulation, optional
    wind : WindModel, optional
    noise : SensorNoise, optional
    wind_window_s : float
        Averaging window of the true along-track wind before a release [s], in (0, 3600].
    gravity_mps2 : float
        g [m/s^2].
    retarder_exits_mps : mapping of str to float, optional
        Retarders of the yard: report chainage name -> exit speed [m/s] they bring a
        faster cut to, as the real retarders do to the true cuts.  By default the node's
        default ``decision.retarder_chainage_names`` and ``..._exit_speeds_mps`` that the
        profile has; an empty mapping means free rolling through them.

    Returns
    -------
    SyntheticStream
    """
    span = _check_span(
        start_s,
        duration_s,
        seed,
        season,
        track_bearing_deg,
        release_interval_s,
        release_jitter_s,
        wind_window_s,
    )
    profile = default_yard() if profile is None else profile
    detector_m = _resolve_detectors(profile, detectors)
    truth = default_truth() if truth is None else truth
    cuts = CutPopulation() if cuts is None else cuts
    wind = WindModel() if wind is None else wind
    noise = SensorNoise() if noise is None else noise
    # independent child streams: a change of one model leaves the others' draws unchanged
    wind_rng, cut_rng, noise_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(3)
    )

    # the wind over the release span, and the truth of every cut released in it
    process = _WindProcess(wind, wind_rng)
    n_wind = math.floor(span.duration_s / wind.period_s) + 1
    first_wind = process.advance(n_wind)
    wind_t = span.start_s + wind.period_s * np.arange(n_wind)
    release_t = _release_times(cut_rng, span)
    drawn = _draw_cuts(cut_rng, release_t.size, cuts, truth, season)
    speed, direction, _ = first_wind
    along = np.asarray(along_track_mps(speed, direction, span.bearing_deg))
    wind_at_release = _wind_at_releases(along, wind_t, release_t, span.window_s)
    names = list(detector_m)
    true_speed, true_time, stop_m = _roll(
        profile,
        drawn,
        cuts.kappa,
        wind_at_release,
        truth.air_density_kgpm3,
        gravity_mps2,
        _retarder_caps(profile, retarder_exits_mps),
        [profile.chainage_names.index(name) for name in names],
    )

    # what the sensors report
    n = release_t.size
    reported_v0 = np.maximum(
        drawn.release_speed_mps + noise.release_speed_std_mps * noise_rng.standard_normal(n),
        0.01,
    )
    reported_mass = drawn.mass_kg * (1.0 + noise.mass_rel_std * noise_rng.standard_normal(n))
    measured = np.maximum(
        true_speed + noise.detector_speed_std_mps * noise_rng.standard_normal(true_speed.shape),
        0.0,
    )
    releases = _releases(release_t, drawn, reported_v0, reported_mass)
    measurements = _measurements(release_t, detector_m, true_speed, true_time, measured)
    records = _truths(
        release_t,
        season,
        drawn,
        cuts.kappa,
        wind_at_release,
        names,
        true_speed,
        true_time,
        stop_m,
    )

    # the anemometer runs on until the last measurement
    last_s = max([span.start_s + (n_wind - 1) * wind.period_s] + [m.stamp_s for m in measurements])
    samples = _wind_samples(process, first_wind, span.start_s, last_s)
    rank = {WindSample: 0, Release: 1, Measurement: 2}
    events: list[Event] = sorted(
        [*samples, *releases, *measurements], key=lambda e: (e.stamp_s, rank[type(e)])
    )
    return SyntheticStream(
        events=events,
        truth=records,
        start_s=span.start_s,
        end_s=samples[-1].stamp_s,
        seed=int(seed),
        season=season,
        track_bearing_deg=span.bearing_deg,
        detectors=detector_m,
    )
