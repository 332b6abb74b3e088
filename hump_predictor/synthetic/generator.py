"""A deterministic synthetic hump yard: wind, releases, detector speeds and track occupancy,
with a hidden truth.

The generator stands in for a real hump yard when the node is developed, demonstrated or
tested.  The yard is the route tree of a :class:`~hump_predictor.params.config.PredictorConfig`
(its ``yard``: the embedded default yard unless told otherwise).  Cut by cut, in release order:

1. a sorting plan (:class:`SortingPlan`) sends the cut to a classification track: tracks drawn
   by weight, now and then the same track as the cut before, never a track closed because it
   is full; a small share of the cuts is re-routed by a second release event (same cut id, a
   higher sequence, another track) sent before the cut reaches the switch where the two
   routes part, and the truth follows the new track;
2. the cut's equivalent resistance f_eq [‰] is drawn from a :class:`TruthModel` (per season
   and per true loading) that the node is *not* told, and the cut is rolled over its own
   route with :func:`hump_predictor.physics.dynamics.integrate_distance`, with its true values
   and the retarders bringing a faster cut to the configured exit speed of their braking
   position (``decision.retarder_exit_speeds_mps``, as the node assumes);
3. the cut couples where the wagons already standing on its track begin: at the track's
   clearance point plus its true free length (:class:`TrackFillModel`; tracks start with a
   random fill).  It then stands, and the free length shrinks by the cut's true length (its
   wagons' lengths, drawn per wagon).  A cut that stops short stands where it stopped: its
   front at the stop chainage, its length behind it, so the track's free length ends at its
   rear, and the gap beyond it is lost until the yard's trimmer pushes it down onto the
   standing wagons (``trim_after_s`` later; a cut that stopped before the clearance point
   blocks the track's entry until then).  The plan sends no cut to a track whose free length
   is below ``pull_below_m``; once its gaps are closed and it is still that full, the track
   is pulled out (emptied) ``pull_after_s`` later.

The detectors report the true speeds plus sensor noise: the speed detectors of the yard's
routes (the points of kind ``detector``: a radar ahead of every retarder and the two
rollability detectors) and a reading at the coupling point (``coupling_point``, the speed at
which the cut really couples, at its true chainage), so that the coverage there can be
scored.  Each track's fill is reported periodically (:class:`OccupancyReports`) with the
defects of real track circuits: a report describes the track as it was a few seconds before
its stamp, its free length is rounded down to the circuits' resolution, now and then a
report is lost, and now and then a track's reporting fails for a while (an outage, after
which the node's own estimate has aged past ``track.stale_after_s``).  The truth of every
cut is kept in :attr:`SyntheticStream.truth`, and each track's true fill in
:attr:`SyntheticStream.tracks`, so that predictions can be scored against them.

Everything is seeded: the same arguments and ``seed`` always give the same stream.  Wind,
cuts, sensor noise, the sorting plan, the track fill and the occupancy reports draw from
independent child streams of one ``numpy.random.SeedSequence``, so that, e.g., a change of the
wind model leaves the cuts unchanged.  The wind varies during each roll: a cut meets the
along-track component of the anemometer's own wind at every instant of its roll (linear
between the samples, constant over each integration step of ``TRUTH_STEP_M``), so the
anemometer's samples and the wind the cuts feel are one series: slow drift, turbulence, gusts
and a turning direction (:class:`WindModel`).

All numbers of the default models are illustrative (plausible for a medium 1520 mm hump yard),
not measurements of any yard.
"""

from __future__ import annotations

import bisect
import functools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hump_predictor.checks import InputError, finite, in_range
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import EnsembleRun, integrate_distance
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
from hump_predictor.physics.yard import COUPLING_POINT, PointKind, Route, Yard
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.routing import CutPlan, plan_cut
from hump_predictor.service.wind import along_track_mps
from hump_predictor.uncertainty.distributions import Gamma

SEASONS = ("winter", "spring", "summer", "autumn")
"""Season names accepted by the generator."""

MAX_DURATION_S = 30 * 86_400.0
MAX_WAGON_MASS_KG = 200_000.0
"""Heaviest single wagon of a cut population [kg] (a plausibility limit of the model)."""

Event = WindSample | Release | Measurement | Occupancy
"""One event of the stream."""

TRUTH_STEP_M = 5.0
"""Distance step of a cut's true roll [m]: the wind it meets changes from step to step."""
ROLL_HORIZON_S = 900.0
"""Wind drawn beyond the last release [s], so the last cuts meet a wind all their roll."""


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
    wagon_length_m : (float, float)
        Uniform range of one wagon's length over its couplers [m]; a cut's length is the sum
        of its wagons'.  The default's mean, 14 m, is the node's ``track.wagon_length_m``.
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
    wagon_length_m: tuple[float, float] = (12.0, 16.0)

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
        _check_range("cuts.wagon_length_m", self.wagon_length_m, "m", 5.0, 40.0)


@dataclass(frozen=True)
class WindModel:
    """The anemometer's wind (illustrative defaults).

    The slow mean speed is an Ornstein-Uhlenbeck process around ``mean_speed_mps``.  On it
    ride turbulence (a fast Ornstein-Uhlenbeck process) and gusts: shot noise, gamma
    distributed jumps (mean ``gust_jump_share`` of the mean speed) at Poisson times that
    decay over ``gust_decay_s``, so the wind is skewed, and fluctuates on more than one time
    scale (harder than the single Gaussian process the ensemble assumes).  The direction is
    a random walk with occasional shifts plus a fast wobble (Ornstein-Uhlenbeck), so the
    along-track component also turns with the wind.  A sample reports the instantaneous
    speed and direction; its gust is the speed plus a positive gamma-distributed excursion
    (the peak within the sample), so gust >= speed.

    Parameters
    ----------
    mean_speed_mps : float
        Regime mean of the wind speed [m/s], in [0, 40].
    speed_std_mps : float
        Stationary standard deviation of the slow mean speed [m/s], >= 0.
    time_constant_s : float
        Mean-reversion time of the mean speed [s], > 0.
    turbulence_std_mps : float
        Stationary standard deviation of the turbulence added to the mean speed [m/s], >= 0.
    turbulence_time_s : float
        Correlation time of the turbulence [s], > 0.
    gust_rate_per_min : float
        Mean number of gusts per minute [1/min], >= 0.
    gust_jump_share : float
        Mean jump of a gust as a share of the regime's mean speed [-], >= 0 (plus 0.3 m/s).
    gust_decay_s : float
        Decay time of a gust [s], > 0.
    direction_from_deg : float
        Initial direction the wind blows from [deg], in [0, 360).
    direction_walk_deg : float
        Random-walk standard deviation of the direction per sqrt(second) [deg/sqrt(s)], >= 0.
    direction_wobble_deg : float
        Stationary standard deviation of the direction's fast wobble [deg], >= 0.
    direction_wobble_time_s : float
        Correlation time of the wobble [s], > 0.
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
    turbulence_std_mps: float = 0.9
    turbulence_time_s: float = 8.0
    gust_rate_per_min: float = 1.5
    gust_jump_share: float = 0.25
    gust_decay_s: float = 6.0
    direction_from_deg: float = 250.0
    direction_walk_deg: float = 0.3
    direction_wobble_deg: float = 12.0
    direction_wobble_time_s: float = 20.0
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
        for name in ("turbulence_time_s", "gust_decay_s", "direction_wobble_time_s"):
            in_range(f"wind.{name}", getattr(self, name), "s", 0.0, 3600.0, low_open=True)
        in_range("wind.gust_rate_per_min", self.gust_rate_per_min, "1/min", 0.0, 60.0)
        in_range("wind.gust_jump_share", self.gust_jump_share, "-", 0.0, 5.0)
        in_range("wind.direction_wobble_deg", self.direction_wobble_deg, "deg", 0.0, 90.0)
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
class SortingPlan:
    """How the yard's sorting plan spreads the cuts over the classification tracks.

    Parameters
    ----------
    track_weights : mapping of str to float, optional
        Relative share of the cuts sent to each track [-], >= 0; a track left out gets none.
        None: every track of the yard alike.
    same_track_share : float
        Probability that a cut goes to the same track as the cut released before it [-]
        (a long group for one destination humped as two cuts), in [0, 1].  Otherwise the
        cut goes to another open track, drawn by weight.
    reroute_share : float
        Share of the cuts re-routed [-], in [0, 1]: the first release event names another
        track (drawn alike among the others), and a second one, with the same cut id and a
        higher sequence, the track the cut really goes to.
    reroute_at : (float, float)
        When the re-route is sent: a uniform share of the cut's true time from its release
        to the switch where the two routes part [-], within (0, 1).
    """

    track_weights: Mapping[str, float] | None = None
    same_track_share: float = 0.1
    reroute_share: float = 0.03
    reroute_at: tuple[float, float] = (0.2, 0.7)

    def __post_init__(self) -> None:
        for track, weight in (self.track_weights or {}).items():
            in_range(f"plan.track_weights[{track}]", weight, "-", 0.0, None)
        in_range("plan.same_track_share", self.same_track_share, "-", 0.0, 1.0)
        in_range("plan.reroute_share", self.reroute_share, "-", 0.0, 1.0)
        low = in_range("plan.reroute_at[0]", self.reroute_at[0], "-", 0.0, 1.0, low_open=True)
        in_range("plan.reroute_at[1]", self.reroute_at[1], "-", low, 1.0)
        if self.reroute_at[1] >= 1.0:
            raise InputError(
                "plan.reroute_at[1]",
                self.reroute_at[1],
                "-",
                "a share below 1: a re-route is sent before the cut reaches the switch",
            )

    def weights(self, tracks: Sequence[str]) -> dict[str, float]:
        """The weight of each of the yard's ``tracks`` [-]; an InputError for an unknown
        track or weights that are all zero."""
        if self.track_weights is None:
            return dict.fromkeys(tracks, 1.0)
        unknown = sorted(set(self.track_weights) - set(tracks))
        if unknown:
            raise InputError(
                "plan.track_weights", unknown, "-", f"tracks of the yard {list(tracks)}"
            )
        weights = {t: float(self.track_weights.get(t, 0.0)) for t in tracks}
        if not any(weights.values()):
            raise InputError("plan.track_weights", weights, "-", "a positive weight somewhere")
        return weights


@dataclass(frozen=True)
class TrackFillModel:
    """The true fill of the classification tracks (illustrative defaults).

    Parameters
    ----------
    initial_free_share : (float, float)
        Uniform range of each track's free share of its usable length (from the clearance
        point to the track's end) at the start of the stream [-], within [0, 1].
    trim_after_s : float
        A cut that stopped short is pushed down onto the standing wagons by the yard's
        trimmer this long after it stopped [s], > 0: the gap it left is closed then.
    pull_below_m : float
        A track is closed to new cuts while its free length is below this [m], >= 0; once
        that holds with its gaps closed ...
    pull_after_s : float
        ... it is pulled out (its wagons leave, the track is free again) this long after the
        cut that filled it came to stand [s], > 0.
    """

    initial_free_share: tuple[float, float] = (0.3, 0.9)
    trim_after_s: float = 300.0
    pull_below_m: float = 60.0
    pull_after_s: float = 900.0

    def __post_init__(self) -> None:
        _check_range("fill.initial_free_share", self.initial_free_share, "-", 0.0, 1.0)
        in_range("fill.trim_after_s", self.trim_after_s, "s", 0.0, 86_400.0, low_open=True)
        in_range("fill.pull_below_m", self.pull_below_m, "m", 0.0, 5000.0)
        in_range("fill.pull_after_s", self.pull_after_s, "s", 0.0, 86_400.0, low_open=True)


@dataclass(frozen=True)
class OccupancyReports:
    """How the yard's track circuits report each track's fill (illustrative defaults).

    Parameters
    ----------
    period_s : (float, float)
        Uniform range of each track's reporting period [s]; the first report of a track
        comes at a uniform phase within its period after the start.
    lag_s : (float, float)
        Uniform range of a report's lag [s]: it describes the track as it was this long
        before its stamp (the circuits' release delay), which the node cannot know.
    step_m : float
        Resolution of the track circuits [m], >= 0: the free length is reported rounded down
        to a multiple of it (to the first occupied circuit); 0 reports it exactly.
    missed_share : float
        Share of the single reports lost [-], in [0, 1).
    outage_rate_per_h : float
        Mean number of outages of a track's reporting per hour [1/h], >= 0: no report of the
        track gets through during an outage, so the node's estimate ages and turns STALE.
    outage_s : (float, float)
        Uniform range of an outage's duration [s].
    """

    period_s: tuple[float, float] = (120.0, 300.0)
    lag_s: tuple[float, float] = (2.0, 8.0)
    step_m: float = 4.0
    missed_share: float = 0.05
    outage_rate_per_h: float = 0.25
    outage_s: tuple[float, float] = (900.0, 2700.0)

    def __post_init__(self) -> None:
        _check_range("reports.period_s", self.period_s, "s", 1.0, 86_400.0)
        _check_range("reports.lag_s", self.lag_s, "s", 0.0, 60.0)
        in_range("reports.step_m", self.step_m, "m", 0.0, 100.0)
        in_range("reports.missed_share", self.missed_share, "-", 0.0, 1.0)
        if self.missed_share >= 1.0:
            raise InputError(
                "reports.missed_share", self.missed_share, "-", "a share below 1 (some arrive)"
            )
        in_range("reports.outage_rate_per_h", self.outage_rate_per_h, "1/h", 0.0, 60.0)
        _check_range("reports.outage_s", self.outage_s, "s", 0.0, 86_400.0)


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
        Mean along-track wind of the samples in the ``wind_window_s`` before the release
        [m/s], positive = tailwind; during the roll the cut meets the varying wind itself.
    destination_track : str
        The track the cut really went to.
    planned_track : str
        The track its first release event named; another one when it was re-routed.
    reroute_stamp_s : float
        When the re-routing release event was sent [s since epoch]; NaN if none was.
    length_m : float
        True length of the cut over its couplers [m].
    free_length_m : float
        Free length of its track when it arrived there [m from the clearance point].
    coupling_chainage_m : float
        Where it met the wagons standing on its track [m from the release point]: the
        clearance point plus ``free_length_m`` (kept within the track, as the node keeps
        its own coupling points).
    arrived : bool
        Whether the cut reached its coupling point (and coupled).
    stop_chainage_m : float
        Where the cut stopped short of it [m]; NaN if it coupled.
    stand_stamp_s : float
        When it came to stand [s since epoch]: its coupling, or its stop (the time at the
        last report point it passed, plus the rest at uniform deceleration).
    speed_mps : dict of str to float
        True speed at each detector of its route [m/s], ``coupling_point`` included; NaN
        where it did not arrive.
    time_s : dict of str to float
        True time after release at each of them [s]; NaN where it did not arrive.
    chainage_m : dict of str to float
        Their chainages on its route [m from the release point].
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
    destination_track: str
    planned_track: str
    reroute_stamp_s: float
    length_m: float
    free_length_m: float
    coupling_chainage_m: float
    arrived: bool
    stop_chainage_m: float
    stand_stamp_s: float
    speed_mps: dict[str, float] = field(default_factory=dict)
    time_s: dict[str, float] = field(default_factory=dict)
    chainage_m: dict[str, float] = field(default_factory=dict)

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
            "destination_track": self.destination_track,
            "planned_track": self.planned_track,
            "reroute_stamp_s": clean(self.reroute_stamp_s),
            "length_m": self.length_m,
            "free_length_m": self.free_length_m,
            "coupling_chainage_m": self.coupling_chainage_m,
            "arrived": self.arrived,
            "stop_chainage_m": clean(self.stop_chainage_m),
            "stand_stamp_s": clean(self.stand_stamp_s),
            "speed_mps": {k: clean(v) for k, v in self.speed_mps.items()},
            "time_s": {k: clean(v) for k, v in self.time_s.items()},
            "chainage_m": dict(self.chainage_m),
        }


@dataclass(frozen=True)
class TrackState:
    """A classification track's true fill from ``stamp_s`` on.

    Attributes
    ----------
    stamp_s : float
        [s since epoch].
    free_length_m : float
        From the clearance point to the last standing wagon [m].
    wagons_standing : int
    cut_id : str
        The cut that came to stand then; empty for the initial fill and a pull-out.
    """

    stamp_s: float
    free_length_m: float
    wagons_standing: int
    cut_id: str = ""


@dataclass(frozen=True)
class SyntheticStream:
    """A generated stream and its truth.

    Attributes
    ----------
    events : list of WindSample | Occupancy | Release | Measurement
        Sorted by ``stamp_s`` (ties: wind, occupancy, releases, then measurements).
    truth : list of CutTruth
        One record per released cut, in release order.
    start_s : float
        First instant of the stream [s since epoch]; the first wind sample is stamped here.
    end_s : float
        Last instant [s since epoch]: releases happen in ``[start_s, start_s + duration_s)``,
        but wind samples and occupancy reports continue until the last measurement of the
        last cut, so ``end_s >= start_s + duration_s`` in general.
    seed : int
    season : str
    track_bearing_deg : float
        Direction of motion of the cuts, clockwise from north [deg].
    detectors : tuple of str
        The detectors (``Measurement.detector_id``): report points of the yard, and
        ``coupling_point``.
    tracks : dict of str to tuple of TrackState
        Each track's true fill, in time order, from its initial fill at ``start_s``.
    """

    events: list[Event]
    truth: list[CutTruth]
    start_s: float
    end_s: float
    seed: int
    season: str
    track_bearing_deg: float
    detectors: tuple[str, ...]
    tracks: dict[str, tuple[TrackState, ...]]

    @property
    def wind(self) -> list[WindSample]:
        """The wind samples, in time order."""
        return [e for e in self.events if isinstance(e, WindSample)]

    @property
    def releases(self) -> list[Release]:
        """The release events, re-routes included, in time order."""
        return [e for e in self.events if isinstance(e, Release)]

    @property
    def measurements(self) -> list[Measurement]:
        """The measurements, in time order."""
        return [e for e in self.events if isinstance(e, Measurement)]

    @property
    def occupancy(self) -> list[Occupancy]:
        """The occupancy reports, in time order."""
        return [e for e in self.events if isinstance(e, Occupancy)]

    def fill_at(self, track: str, stamp_s: float) -> TrackState:
        """The true fill of ``track`` at ``stamp_s`` [s since epoch] (its initial fill before
        the start)."""
        states = self.tracks[track]
        index = bisect.bisect_right([s.stamp_s for s in states], stamp_s) - 1
        return states[max(index, 0)]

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
        self.turbulence = 0.0
        self.gusts = 0.0
        self.wobble = 0.0

    def advance(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next ``n`` samples: speed [m/s], direction from [deg], gust [m/s], each (n,)."""
        m, rng, dt = self.model, self.rng, self.model.period_s
        decay = math.exp(-dt / m.time_constant_s)
        kick = m.speed_std_mps * math.sqrt(1.0 - decay**2)
        z_mean, z_turb = rng.standard_normal(n), rng.standard_normal(n)
        z_dir = rng.standard_normal(n)
        shifted = rng.random(n) < m.shift_rate_per_h / 3600.0 * dt
        shift = rng.uniform(*m.shift_deg, n) * rng.choice((-1.0, 1.0), n)
        # the fast parts: exact OU transitions over a period, and gust shot noise
        z_wobble = rng.standard_normal(n)
        gusting = rng.random(n) < 1.0 - math.exp(-m.gust_rate_per_min / 60.0 * dt)
        jump_mps = m.gust_jump_share * m.mean_speed_mps + 0.3
        jumps = np.where(gusting, rng.gamma(2.0, jump_mps / 2.0, n), 0.0)
        turb_decay = math.exp(-dt / m.turbulence_time_s)
        turb_kick = m.turbulence_std_mps * math.sqrt(1.0 - turb_decay**2)
        wobble_decay = math.exp(-dt / m.direction_wobble_time_s)
        wobble_kick = m.direction_wobble_deg * math.sqrt(1.0 - wobble_decay**2)
        gust_decay = math.exp(-dt / m.gust_decay_s)
        means, wobbles = np.empty(n), np.empty(n)
        for i in range(n):
            self.mean = m.mean_speed_mps + (self.mean - m.mean_speed_mps) * decay
            self.mean += kick * z_mean[i]
            self.turbulence = self.turbulence * turb_decay + turb_kick * z_turb[i]
            self.gusts = self.gusts * gust_decay + jumps[i]
            self.wobble = self.wobble * wobble_decay + wobble_kick * z_wobble[i]
            means[i] = self.mean + self.turbulence + self.gusts
            wobbles[i] = self.wobble
        steps = m.direction_walk_deg * math.sqrt(dt) * z_dir + np.where(shifted, shift, 0.0)
        directions = self.direction + np.cumsum(steps)
        if n:
            self.direction = float(directions[-1])
        speed = np.clip(means, 0.0, MAX_WIND_MPS)
        excursion_mps = m.gust_factor * speed + m.gust_floor_mps
        gust = speed + rng.gamma(2.0, excursion_mps / 2.0)
        return speed, np.mod(directions + wobbles, 360.0), gust


@dataclass(frozen=True)
class _SeriesWind:
    """The wind one cut meets during its roll: the along-track series of the anemometer,
    linear between its samples (a :class:`~hump_predictor.physics.dynamics.WindPath`)."""

    elapsed_s: np.ndarray  # sample stamps relative to the cut's release [s], increasing
    along_mps: np.ndarray  # along-track wind at them [m/s], positive = tailwind

    def initial(self) -> np.ndarray:
        return self.at(np.zeros(1))

    def advance(self, wind_mps: np.ndarray, time_s: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        return self.at(time_s)

    def at(self, elapsed_s: np.ndarray) -> np.ndarray:
        """The wind [m/s] at ``elapsed_s`` [s] after the release, shape of ``elapsed_s``.

        Relative times keep the interpolation exact to ~1e-15 s (absolute stamps of ~1.8e9 s
        would round to ~2e-7 s)."""
        return np.interp(np.asarray(elapsed_s), self.elapsed_s, self.along_mps)


@functools.lru_cache(maxsize=1)
def default_config() -> PredictorConfig:
    """The node's default configuration: the embedded default yard and retarder exits."""
    return PredictorConfig.from_parameters(defaults())


def yard_detectors(yard: Yard) -> tuple[str, ...]:
    """The default detectors of ``yard``: its points of kind ``detector`` in route order,
    then ``coupling_point``."""
    names: dict[str, float] = {}
    for track in yard.tracks:
        for point in yard.route(track).points:
            if point.kind is PointKind.DETECTOR:
                names.setdefault(point.name, point.chainage_m)
    return (*sorted(names, key=names.__getitem__), COUPLING_POINT)


def _resolve_detectors(yard: Yard, detectors: Sequence[str] | None) -> tuple[str, ...]:
    if detectors is None:
        return yard_detectors(yard)
    names = list(detectors)
    if not names:
        raise InputError("detectors", names, "-", "at least one report point name")
    known = {p.name for t in yard.tracks for p in yard.route(t).points} | {COUPLING_POINT}
    for name in names:
        if name not in known:
            raise InputError(
                "detectors", name, "-", f"a report point of the yard or {COUPLING_POINT!r}"
            )
    if len(set(names)) != len(names):
        raise InputError("detectors", names, "-", "unique report point names")
    return tuple(names)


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
    length_m: np.ndarray


def _draw_cuts(
    rng: np.random.Generator, n: int, cuts: CutPopulation, truth: TruthModel, season: str
) -> _Cuts:
    """Loadings (reported and true), wagons, masses, resistances, speeds, overrides and
    lengths."""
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
    length = np.array([rng.uniform(*cuts.wagon_length_m, int(k)).sum() for k in wagons])
    return _Cuts(reported, true_loading, wagons, mass, resistance, v0, override, area, cd, length)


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


@dataclass
class _Track:
    """One classification track's truth while the cuts are sorted.

    ``free_m`` is the real free length (to the rear of the nearest standing wagon),
    ``packed_m`` what it would be with every gap closed [m].
    """

    route: Route
    free_m: float
    packed_m: float
    wagons: int
    history: list[TrackState]
    trim_at_s: float | None = None  # gaps closed at this time [s since epoch]
    pull_at_s: float | None = None  # pulled out at this time [s since epoch]

    def is_open(self, fill: TrackFillModel) -> bool:
        """Whether the plan may send a cut here."""
        return self.pull_at_s is None and self.free_m >= fill.pull_below_m


@dataclass(frozen=True)
class _Roll:
    """How one cut really ran on its route."""

    track: str
    planned_track: str
    reroute_after_s: float  # time after release the re-route is sent [s]; NaN: none
    free_length_m: float
    coupling_chainage_m: float
    stop_chainage_m: float
    stand_stamp_s: float
    speed_mps: dict[str, float]
    time_s: dict[str, float]
    chainage_m: dict[str, float]


@dataclass(frozen=True)
class _Sorting:
    """The checked yard side of :func:`generate_stream`."""

    config: PredictorConfig
    detectors: tuple[str, ...]
    plan: SortingPlan
    weights: dict[str, float]
    fill: TrackFillModel


def _initial_fill(
    sorting: _Sorting, rng: np.random.Generator, start_s: float, wagon_length_m: float
) -> dict[str, _Track]:
    """Every track with a random free share of its usable length (wagons of ``wagon_length_m``
    [m] on the rest)."""
    yard = sorting.config.yard
    tracks = {}
    for name in yard.tracks:
        route = yard.route(name)
        usable = route.length_m - route.clearance_m
        free = float(rng.uniform(*sorting.fill.initial_free_share)) * usable
        wagons = round((usable - free) / wagon_length_m)
        tracks[name] = _Track(route, free, free, wagons, [TrackState(start_s, free, wagons)])
    return tracks


def _yard_moves(tracks: Mapping[str, _Track], now_s: float) -> None:
    """The trims and pull-outs due by ``now_s`` [s since epoch], in time order per track."""
    for state in tracks.values():
        while True:
            due = [t for t in (state.trim_at_s, state.pull_at_s) if t is not None and t <= now_s]
            if not due:
                break
            pull = min(due) == state.pull_at_s
            # a move waits for the cuts already on their way to stand
            at = max(min(due), state.history[-1].stamp_s)
            if pull:
                usable = state.route.length_m - state.route.clearance_m
                state.free_m = state.packed_m = usable
                state.wagons = 0
                state.trim_at_s = state.pull_at_s = None
            else:
                state.free_m = state.packed_m
                state.trim_at_s = None
            state.history.append(TrackState(at, state.free_m, state.wagons))


def _choose_track(
    tracks: Mapping[str, _Track],
    weights: Mapping[str, float],
    previous: str | None,
    plan: SortingPlan,
    fill: TrackFillModel,
    draws: np.ndarray,
) -> str:
    """The plan's track for one cut from uniform ``draws`` (same track, which track)."""
    open_tracks = [t for t, s in tracks.items() if s.is_open(fill) and weights[t] > 0]
    candidates = open_tracks or [t for t in tracks if weights[t] > 0]  # all full: no choice
    if previous in candidates and draws[0] < plan.same_track_share:
        return previous
    others = [t for t in candidates if t != previous] or candidates
    cumulative = np.cumsum([weights[t] for t in others])
    pick = int(np.searchsorted(cumulative, draws[1] * cumulative[-1], side="right"))
    return others[min(pick, len(others) - 1)]


def _roll_cut(
    state: _Track,
    i: int,
    cuts: _Cuts,
    kappa: float,
    wind: _SeriesWind,
    air_density_kgpm3: float,
    config: PredictorConfig,
) -> tuple[CutPlan, EnsembleRun]:
    """Roll cut ``i`` over its route to the wagons standing on its track, in the wind that
    varies during its roll: the plan has its true coupling point (no margin) last."""
    plan = plan_cut(state.route, state.free_m, 0.0, config.decision.retarder_exit_speeds_mps)
    one = slice(i, i + 1)
    run = integrate_distance(
        plan.profile,
        SampleSet(
            release_speed_mps=cuts.release_speed_mps[one],
            mass_kg=cuts.mass_kg[one],
            kappa=kappa,
            frontal_area_m2=cuts.frontal_area_m2[one],
            drag_coefficient=cuts.drag_coefficient[one],
            resistance_permille=cuts.resistance_permille[one],
            gradient_offset_permille=0.0,
            wind_mps=wind.initial(),
            air_density_kgpm3=air_density_kgpm3,
        ),
        gravity_mps2=config.physics.gravity_mps2,
        step_m=TRUTH_STEP_M,
        speed_caps_mps=plan.speed_caps_mps,
        state_dtype=np.float64,
        wind_path=wind,
    )
    return plan, run


def _stand(
    state: _Track,
    stand_s: float,
    front_m: float,
    coupled: bool,
    cut_id: str,
    length_m: float,
    wagons: int,
    fill: TrackFillModel,
) -> float:
    """The cut comes to stand with its front at ``front_m`` [m] at ``stand_s`` [s since
    epoch]: the track's free length now ends at its rear.  A cut that stopped short leaves a
    gap, closed by the trimmer later (one that stopped before the clearance point blocks the
    track's entry until then).  Returns the stand stamp: no earlier than the last change of
    the track (one cut stands behind the other)."""
    stand_s = max(stand_s, state.history[-1].stamp_s)
    state.packed_m = max(state.packed_m - length_m, 0.0)
    state.free_m = max(front_m - length_m - state.route.clearance_m, 0.0)
    state.wagons += wagons
    if not coupled and state.trim_at_s is None:
        state.trim_at_s = stand_s + fill.trim_after_s
    if state.packed_m < fill.pull_below_m and state.pull_at_s is None:
        state.pull_at_s = stand_s + fill.pull_after_s
    state.history.append(TrackState(stand_s, state.free_m, state.wagons, cut_id))
    return stand_s


def _stop_after_s(
    speed: np.ndarray, time_s: np.ndarray, chainage_m: np.ndarray, stop_m: float, v0: float
) -> float:
    """Time after release at which a cut stops at ``stop_m`` [m]: from the last report point
    it passed, at uniform deceleration (from the release point if it passed none) [s]."""
    passed = np.flatnonzero(np.isfinite(speed))
    if passed.size == 0:
        return 2.0 * stop_m / v0
    j = int(passed[-1])
    return float(time_s[j] + 2.0 * (stop_m - chainage_m[j]) / speed[j])


def _sort_and_roll(
    release_t: np.ndarray,
    cuts: _Cuts,
    kappa: float,
    wind_series: tuple[np.ndarray, np.ndarray],
    air_density_kgpm3: float,
    sorting: _Sorting,
    tracks: dict[str, _Track],
    plan_rng: np.random.Generator,
) -> list[_Roll]:
    """Send every cut to a track, roll it there and let it stand, in release order."""
    rolls: list[_Roll] = []
    previous: str | None = None
    yard, plan = sorting.config.yard, sorting.plan
    for i, release_s in enumerate(release_t):
        draws = plan_rng.random(5)  # same track, which track, re-routed, from where, when
        _yard_moves(tracks, float(release_s))
        track = _choose_track(tracks, sorting.weights, previous, plan, sorting.fill, draws[:2])
        state = tracks[track]
        free = state.free_m
        wind = _SeriesWind(wind_series[0] - float(release_s), wind_series[1])
        cut_plan, run = _roll_cut(state, i, cuts, kappa, wind, air_density_kgpm3, sorting.config)
        speed, times, stop = run.speed_mps[0], run.time_s[0], float(run.stop_chainage_m[0])
        chainages = cut_plan.profile.chainage_m
        coupled = math.isnan(stop)
        if coupled:
            front, after = cut_plan.coupling_chainage_m, float(times[-1])
        else:
            v0 = float(cuts.release_speed_mps[i])
            front, after = stop, _stop_after_s(speed, times, chainages, stop, v0)
        stand = _stand(
            state,
            float(release_s) + after,
            front,
            coupled,
            _cut_id(i),
            float(cuts.length_m[i]),
            int(cuts.wagons[i]),
            sorting.fill,
        )
        planned, reroute_after = track, math.nan
        others = [t for t in yard.tracks if t != track]
        if others and draws[2] < plan.reroute_share:
            origin = others[min(int(draws[3] * len(others)), len(others) - 1)]
            switch = yard.parting_switch(origin, track)
            assert switch is not None  # two tracks part somewhere
            at_switch = float(times[cut_plan.index(switch.name)])
            if math.isfinite(at_switch):  # a cut that never gets there is not re-routed
                low, high = plan.reroute_at
                planned, reroute_after = origin, (low + (high - low) * draws[4]) * at_switch
        names = cut_plan.profile.chainage_names
        columns = {
            name: cut_plan.coupling_index if name == COUPLING_POINT else names.index(name)
            for name in sorting.detectors
            if name == COUPLING_POINT or name in names
        }
        rolls.append(
            _Roll(
                track=track,
                planned_track=planned,
                reroute_after_s=reroute_after,
                free_length_m=free,
                coupling_chainage_m=cut_plan.coupling_chainage_m,
                stop_chainage_m=stop,
                stand_stamp_s=stand,
                speed_mps={n: float(speed[j]) for n, j in columns.items()},
                time_s={n: float(times[j]) for n, j in columns.items()},
                chainage_m={n: float(chainages[j]) for n, j in columns.items()},
            )
        )
        previous = track
    return rolls


def _releases(
    release_t: np.ndarray,
    cuts: _Cuts,
    rolls: Sequence[_Roll],
    speed_mps: np.ndarray,
    mass_kg: np.ndarray,
) -> list[Release]:
    """The release events, as the release radar and the weighing report them, and the
    re-routes; numbered in time order, as one release source counts."""
    events = []
    for i, roll in enumerate(rolls):
        first = Release(
            stamp_s=float(release_t[i]),
            cut_id=_cut_id(i),
            sequence=0,
            speed_mps=float(speed_mps[i]),
            mass_kg=float(mass_kg[i]),
            wagon_count=int(cuts.wagons[i]),
            loading=Loading(int(cuts.reported[i])),
            frontal_area_m2=float(cuts.frontal_area_m2[i]) if cuts.override[i] else math.nan,
            drag_coefficient=float(cuts.drag_coefficient[i]) if cuts.override[i] else math.nan,
            destination_track=roll.planned_track,
        )
        events.append(first)
        if math.isfinite(roll.reroute_after_s):
            events.append(
                replace(
                    first,
                    stamp_s=first.stamp_s + roll.reroute_after_s,
                    destination_track=roll.track,
                )
            )
    events.sort(key=lambda r: r.stamp_s)
    return [replace(r, sequence=k + 1) for k, r in enumerate(events)]


def _cut_id(index: int) -> str:
    return f"C{index + 1:04d}"


def _measurements(
    release_t: np.ndarray,
    rolls: Sequence[_Roll],
    detectors: Sequence[str],
    noise_mps: np.ndarray,
) -> list[Measurement]:
    """What the detectors report, in cut order: one per detector of its route a cut reaches;
    ``noise_mps`` [m/s] has a column per detector."""
    return [
        Measurement(
            stamp_s=float(release_t[i] + roll.time_s[name]),
            cut_id=_cut_id(i),
            detector_id=name,
            chainage_m=roll.chainage_m[name],
            speed_mps=max(roll.speed_mps[name] + float(noise_mps[i, j]), 0.0),
        )
        for i, roll in enumerate(rolls)
        for j, name in enumerate(detectors)
        if name in roll.speed_mps and math.isfinite(roll.speed_mps[name])
    ]


def _occupancy_reports(
    tracks: Mapping[str, _Track],
    reports: OccupancyReports,
    rng: np.random.Generator,
    start_s: float,
    end_s: float,
) -> list[Occupancy]:
    """Each track's periodic reports from ``start_s`` to ``end_s`` [s since epoch]: late,
    rounded down to the circuits' step, some lost, none during an outage."""
    out = []
    for name, state in tracks.items():
        period = float(rng.uniform(*reports.period_s))
        first = start_s + float(rng.uniform(0.0, period))
        stamps = first + period * np.arange(max(math.floor((end_s - first) / period) + 1, 0))
        lags = rng.uniform(*reports.lag_s, stamps.size)
        lost = rng.random(stamps.size) < reports.missed_share
        for begin, length in _outages(reports, rng, start_s, end_s):
            lost |= (stamps >= begin) & (stamps < begin + length)
        times = [s.stamp_s for s in state.history]
        for stamp, lag, missed in zip(stamps, lags, lost, strict=True):
            if missed:
                continue
            seen = state.history[max(bisect.bisect_right(times, stamp - lag) - 1, 0)]
            free = seen.free_length_m
            if reports.step_m > 0:
                free = math.floor(free / reports.step_m) * reports.step_m
            out.append(Occupancy(float(stamp), name, free, seen.wagons_standing))
    return out


def _outages(
    reports: OccupancyReports, rng: np.random.Generator, start_s: float, end_s: float
) -> list[tuple[float, float]]:
    """A track's reporting outages in ``[start_s, end_s]``: (begin [s since epoch], length
    [s]), begun as a Poisson process."""
    outages: list[tuple[float, float]] = []
    if reports.outage_rate_per_h <= 0.0:
        return outages
    at = start_s
    while True:
        at += float(rng.exponential(3600.0 / reports.outage_rate_per_h))
        if at >= end_s:
            return outages
        outages.append((at, float(rng.uniform(*reports.outage_s))))


def _truths(
    release_t: np.ndarray,
    season: str,
    cuts: _Cuts,
    kappa: float,
    wind_at_release: np.ndarray,
    rolls: Sequence[_Roll],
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
            destination_track=roll.track,
            planned_track=roll.planned_track,
            reroute_stamp_s=float(release_t[i] + roll.reroute_after_s),
            length_m=float(cuts.length_m[i]),
            free_length_m=roll.free_length_m,
            coupling_chainage_m=roll.coupling_chainage_m,
            arrived=math.isnan(roll.stop_chainage_m),
            stop_chainage_m=roll.stop_chainage_m,
            stand_stamp_s=roll.stand_stamp_s,
            speed_mps=roll.speed_mps,
            time_s=roll.time_s,
            chainage_m=roll.chainage_m,
        )
        for i, roll in enumerate(rolls)
    ]


def _wind_samples(
    process: _WindProcess,
    first: tuple[np.ndarray, np.ndarray, np.ndarray],
    start_s: float,
    until_s: float,
) -> list[WindSample]:
    """The anemometer's samples from ``start_s`` until ``until_s`` [s] (the last measurement):
    the ``first`` block (speed, direction, gust), cut there or extended by ``process``."""
    model = process.model
    n = min(first[0].size, math.floor((until_s - start_s) / model.period_s + 1e-9) + 1)
    speed, direction, gust = (part[:n] for part in first)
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
    config: PredictorConfig | None = None,
    detectors: Sequence[str] | None = None,
    truth: TruthModel | None = None,
    cuts: CutPopulation | None = None,
    wind: WindModel | None = None,
    noise: SensorNoise | None = None,
    plan: SortingPlan | None = None,
    fill: TrackFillModel | None = None,
    reports: OccupancyReports | None = None,
    wind_window_s: float = 30.0,
) -> SyntheticStream:
    """Generate a synthetic yard stream and its truth.

    Releases are planned at ``start_s + k * release_interval_s`` (k = 1, 2, ...) shifted by
    a uniform jitter in ``[-release_jitter_s, +release_jitter_s]``, as long as they fall
    before ``start_s + duration_s``; cut ids are ``C0001``, ``C0002``, ... in release order,
    and the release events (re-routes included) are numbered 1, 2, ... in time order.  Wind
    samples start at ``start_s`` every ``wind.period_s`` and run until the last measurement
    (see :attr:`SyntheticStream.end_s`), and so do the occupancy reports.  Each cut rolls over
    its route (see the module docstring) with its true values, in the along-track wind of the
    anemometer's series as it varies during the roll (linear between samples, constant over
    each ``TRUTH_STEP_M`` step of the integration).  A
    detector reports ``release stamp + true arrival time`` and ``true speed + noise`` at its
    chainage on the cut's route; a cut that stops before a detector produces no measurement
    there.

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
    config : PredictorConfig, optional
        The yard the cuts really roll on (``config.yard``), its retarders' exit speeds
        (``config.decision.retarder_exit_speeds_mps``) and g (``config.physics``);
        :func:`default_config` by default.  A yard other than the node's is a survey error.
    detectors : sequence of str, optional
        Report points of the yard with a speed detector, and ``coupling_point`` for the
        reading at the coupling; :func:`yard_detectors` by default.
    truth : TruthModel, optional
        :func:`default_truth` by default.
    cuts : CutPopulation, optional
    wind : WindModel, optional
    noise : SensorNoise, optional
    plan : SortingPlan, optional
    fill : TrackFillModel, optional
    reports : OccupancyReports, optional
    wind_window_s : float
        Averaging window of the truth record's mean along-track wind before a release [s],
        in (0, 3600].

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
    config = default_config() if config is None else config
    plan = SortingPlan() if plan is None else plan
    sorting = _Sorting(
        config,
        _resolve_detectors(config.yard, detectors),
        plan,
        plan.weights(config.yard.tracks),
        TrackFillModel() if fill is None else fill,
    )
    truth = default_truth() if truth is None else truth
    cuts = CutPopulation() if cuts is None else cuts
    wind = WindModel() if wind is None else wind
    noise = SensorNoise() if noise is None else noise
    reports = OccupancyReports() if reports is None else reports
    # independent child streams: a change of one model leaves the others' draws unchanged
    wind_rng, cut_rng, noise_rng, plan_rng, fill_rng, report_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(6)
    )

    # the wind over the release span and the rolls after it, and the make-up of every cut
    process = _WindProcess(wind, wind_rng)
    n_wind = math.floor(span.duration_s / wind.period_s) + 1
    first_wind = process.advance(n_wind + math.ceil(ROLL_HORIZON_S / wind.period_s))
    wind_t = span.start_s + wind.period_s * np.arange(first_wind[0].size)
    release_t = _release_times(cut_rng, span)
    drawn = _draw_cuts(cut_rng, release_t.size, cuts, truth, season)
    speed, direction, _ = first_wind
    along = np.asarray(along_track_mps(speed, direction, span.bearing_deg))
    wind_at_release = _wind_at_releases(along, wind_t, release_t, span.window_s)

    # the yard: every cut sent to a track, rolled there, standing on it
    mean_wagon_m = 0.5 * sum(cuts.wagon_length_m)
    tracks = _initial_fill(sorting, fill_rng, span.start_s, mean_wagon_m)
    rolls = _sort_and_roll(
        release_t,
        drawn,
        cuts.kappa,
        (wind_t, along),
        truth.air_density_kgpm3,
        sorting,
        tracks,
        plan_rng,
    )

    # what the sensors report
    n = release_t.size
    reported_v0 = np.maximum(
        drawn.release_speed_mps + noise.release_speed_std_mps * noise_rng.standard_normal(n),
        0.01,
    )
    reported_mass = drawn.mass_kg * (1.0 + noise.mass_rel_std * noise_rng.standard_normal(n))
    detector_noise = noise.detector_speed_std_mps * noise_rng.standard_normal(
        (n, len(sorting.detectors))
    )
    releases = _releases(release_t, drawn, rolls, reported_v0, reported_mass)
    measurements = _measurements(release_t, rolls, sorting.detectors, detector_noise)
    records = _truths(release_t, season, drawn, cuts.kappa, wind_at_release, rolls)

    # the anemometer and the track circuits run on until the last measurement
    last_s = max([span.start_s + (n_wind - 1) * wind.period_s] + [m.stamp_s for m in measurements])
    samples = _wind_samples(process, first_wind, span.start_s, last_s)
    end_s = samples[-1].stamp_s
    _yard_moves(tracks, end_s)
    occupancy = _occupancy_reports(tracks, reports, report_rng, span.start_s, end_s)
    rank = {WindSample: 0, Occupancy: 1, Release: 2, Measurement: 3}
    events: list[Event] = sorted(
        [*samples, *occupancy, *releases, *measurements],
        key=lambda e: (e.stamp_s, rank[type(e)]),
    )
    return SyntheticStream(
        events=events,
        truth=records,
        start_s=span.start_s,
        end_s=end_s,
        seed=int(seed),
        season=season,
        track_bearing_deg=span.bearing_deg,
        detectors=sorting.detectors,
        tracks={name: tuple(state.history) for name, state in tracks.items()},
    )
