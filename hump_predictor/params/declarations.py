"""Every parameter of hump_predictor_node, declared once.

One table, in the spirit of generate_parameter_library: each entry gives the
name, the type, the default, the unit, the accepted range, whether the value
is structural (read-only after start-up) and what it means.  Everything else
comes from it: the node's ParameterDescriptors, the validation and the typed
configuration of :mod:`hump_predictor.params.config`, and the documented
``config/hump_predictor.yaml`` and README table that
:mod:`hump_predictor.params.docs` writes.  Seasonal calibration parameters are
generated per season named in ``calibration.seasons``.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from hump_predictor.physics.inputs import (
    MAX_GRAVITY_MPS2,
    MIN_GRAVITY_MPS2,
    RESISTANCE_LIMIT_PERMILLE,
)

DEFAULT_SEASONS = ("winter", "spring", "summer", "autumn")
# A season without its own defaults (a new one in calibration.seasons) starts from these.
FALLBACK_SEASON = "summer"
# Illustrative design-rule-like priors per season [permille]: (empty mean, std, loaded mean, std)
DEFAULT_CALIBRATION = {
    "winter": (2.6, 0.8, 1.8, 0.5),
    "spring": (2.1, 0.7, 1.5, 0.45),
    "summer": (1.9, 0.67, 1.3, 0.4),
    "autumn": (2.2, 0.7, 1.5, 0.45),
}
RESISTANCE_STD_LIMIT_PERMILLE = 10.0

ParameterValue = bool | int | float | str | list[float] | list[str]


class Kind(enum.StrEnum):
    """The type of a parameter, as ROS 2 knows it."""

    BOOL = "bool"
    INT = "int"
    FLOAT = "float"
    STR = "str"
    FLOAT_ARRAY = "float[]"
    STR_ARRAY = "str[]"

    @property
    def numeric(self) -> bool:
        """A number or an array of numbers: it has a range."""
        return self in (Kind.INT, Kind.FLOAT, Kind.FLOAT_ARRAY)


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter.

    Attributes
    ----------
    name : str
        Dotted parameter name.
    kind : Kind
        Its type.
    default : bool, int, float, str or list
        Default value, of type ``kind``.
    unit : str
        Unit of the value, or of every element of an array ("-" when dimensionless).
    description : str
        Meaning, without the unit.
    low, high : float or None
        Inclusive range of a number, or of every element of a number array, in ``unit``;
        None for booleans and strings.
    read_only : bool
        Structural: fixed once the node has started.
    """

    name: str
    kind: Kind
    default: ParameterValue
    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False

    def __post_init__(self) -> None:
        # a wrong declaration fails at import, not when a user first sets the parameter
        if not _of_kind(self.kind, self.default):
            raise TypeError(f"{self.name}: default {self.default!r} is not a {self.kind}")
        if self.kind.numeric != (self.low is not None and self.high is not None):
            raise TypeError(f"{self.name}: a range exactly for numbers")
        if not self.unit or not self.description or self.description.endswith("]"):
            raise TypeError(f"{self.name}: a unit, and a description without it")

    @property
    def documentation(self) -> str:
        """Meaning and unit: ``Air density rho [kg/m^3]``."""
        return f"{self.description} [{self.unit}]"


def _of_kind(kind: Kind, value: object) -> bool:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if kind is Kind.BOOL:
        return isinstance(value, bool)
    if kind is Kind.INT:
        return number and isinstance(value, int)
    if kind is Kind.FLOAT:
        return isinstance(value, float)
    if kind is Kind.STR:
        return isinstance(value, str)
    element = float if kind is Kind.FLOAT_ARRAY else str
    return isinstance(value, list) and all(isinstance(v, element) for v in value)


# Comments of the parameter groups in the documented YAML, by first name component.
GROUPS = {
    "yard": "The yard: the route tree from the release point to every classification track.\n"
    "Structural (read-only): change the file and restart.",
    "physics": "Physical constants.",
    "vehicle": "Cut properties used unless a release overrides them.",
    "ensemble": "The Monte Carlo ensemble run for every release.",
    "wind": "Wind handling: averaging, staleness, and the fallback used when wind is stale "
    "or missing.",
    "release": "Release validation and the release-topic STALE timer.",
    "decision": "Decision limits: coupling speed, arrival probability, retarders, catch-up "
    "headway.",
    "track": "Track fill: where each cut couples, between occupancy reports.",
    "update": "Online rollability update: a measured speed refines the cut's prediction ahead.",
    "calibration": "Seasonal resistance calibration. Locked by default: anyone on the DDS "
    "domain can call\nset_parameters (docs/security.md). With locked: false, update it at "
    "runtime with\nset_parameters: switch calibration.active_season, replace one season's "
    "values\n(atomically), or set calibration.file to a season YAML written by\n"
    "`hump-predictor calibrate`.",
}

_B, _I, _F, _S = Kind.BOOL, Kind.INT, Kind.FLOAT, Kind.STR
_FA, _SA = Kind.FLOAT_ARRAY, Kind.STR_ARRAY


def _static() -> list[ParameterSpec]:
    p = ParameterSpec
    return [
        # -- the yard (structural) --
        p(
            "yard.file",
            _S,
            "",
            "-",
            "Path of the yard file: the route tree from the release point to every "
            "classification track (see the README's yard file section); empty = the embedded "
            "default yard. Validated as a whole at start-up",
            read_only=True,
        ),
        p(
            "track_bearing_deg",
            _F,
            180.0,
            "deg",
            "Direction of motion down the hump, clockwise from true north; projects the wind "
            "onto the track",
            0.0,
            360.0,
            read_only=True,
        ),
        p(
            "autostart",
            _B,
            True,
            "-",
            "Configure and activate the lifecycle node at start-up, without a lifecycle manager",
            read_only=True,
        ),
        # -- physical constants --
        p(
            "physics.gravity_mps2",
            _F,
            9.81,
            "m/s^2",
            "Gravitational acceleration g",
            MIN_GRAVITY_MPS2,
            MAX_GRAVITY_MPS2,
            read_only=True,
        ),
        p("physics.air_density_kgpm3", _F, 1.225, "kg/m^3", "Air density rho", 0.9, 1.5),
        p(
            "vehicle.kappa",
            _F,
            0.06,
            "-",
            "Rotating-mass coefficient kappa, m_eff = m (1 + kappa)",
            0.0,
            0.5,
        ),
        p(
            "vehicle.frontal_area_m2",
            _F,
            9.5,
            "m^2",
            "Frontal area A of a cut unless the release overrides it",
            1.0,
            30.0,
        ),
        p(
            "vehicle.drag_coefficient",
            _F,
            1.2,
            "-",
            "Drag coefficient C_D of a cut unless the release overrides it",
            0.1,
            5.0,
        ),
        # -- the ensemble --
        p("ensemble.samples", _I, 10_000, "-", "Monte Carlo samples per release", 100, 200_000),
        p(
            "ensemble.seed",
            _I,
            0,
            "-",
            "Base seed; a release's ensemble is seeded with (seed, sequence)",
            0,
            2**31 - 1,
        ),
        p(
            "ensemble.step_m",
            _F,
            20.0,
            "m",
            "Largest integration step of the accurate method",
            0.5,
            50.0,
        ),
        p(
            "ensemble.release_speed_sigma_mps",
            _F,
            0.03,
            "m/s",
            "Standard deviation of the release radar",
            0.0,
            1.0,
        ),
        p(
            "ensemble.mass_sigma_pct",
            _F,
            1.0,
            "%",
            "Standard deviation of the weighed mass",
            0.0,
            20.0,
        ),
        p(
            "ensemble.gradient_sigma_permille",
            _F,
            0.3,
            "permille",
            "Standard deviation of the surveyed gradient, common to all sections",
            0.0,
            5.0,
        ),
        # -- wind handling --
        p(
            "wind.window_s",
            _F,
            60.0,
            "s",
            "Averaging window of the anemometer samples",
            1.0,
            3600.0,
        ),
        p(
            "wind.stale_after_s",
            _F,
            30.0,
            "s",
            "Age of the newest valid wind sample after which it is stale",
            1.0,
            3600.0,
        ),
        p(
            "wind.future_tolerance_s",
            _F,
            2.0,
            "s",
            "A wind sample stamped further than this in the future is rejected",
            0.0,
            60.0,
        ),
        p(
            "wind.sigma_floor_mps",
            _F,
            0.5,
            "m/s",
            "Smallest standard deviation of the sampled track wind",
            0.0,
            10.0,
        ),
        p(
            "wind.gust_factor",
            _F,
            0.5,
            "-",
            "Share of the mean gust excess (gust - mean) added as wind spread",
            0.0,
            2.0,
        ),
        p(
            "wind.fallback_mean_mps",
            _F,
            0.0,
            "m/s",
            "Mean track wind assumed when wind is stale or missing, positive = tailwind",
            -30.0,
            30.0,
        ),
        p(
            "wind.fallback_sigma_mps",
            _F,
            6.0,
            "m/s",
            "Standard deviation of the fallback track wind, wide on purpose",
            0.5,
            30.0,
        ),
        p(
            "wind.fallback_limit_mps",
            _F,
            15.0,
            "m/s",
            "The fallback wind is truncated to +/- this",
            1.0,
            60.0,
        ),
        # -- releases --
        p(
            "release.stale_after_s",
            _F,
            300.0,
            "s",
            "No release for this long turns the release diagnostics STALE",
            1.0,
            86_400.0,
        ),
        p(
            "release.future_tolerance_s",
            _F,
            5.0,
            "s",
            "A release stamped further than this in the future is rejected",
            0.0,
            600.0,
        ),
        p(
            "release.max_age_s",
            _F,
            60.0,
            "s",
            "A release stamped longer than this before it is received is rejected (old_stamp): "
            "its cut is already well down the hump; 0 = no limit, for replaying recorded days "
            "to a live node; otherwise at least 1",
            0.0,
            86_400.0,
        ),
        p(
            "release.history",
            _I,
            256,
            "-",
            "Recent cuts kept for duplicate detection and measurement matching",
            8,
            100_000,
        ),
        # -- decisions --
        p(
            "decision.max_coupling_speed_mps",
            _F,
            1.5,
            "m/s",
            "Largest acceptable coupling speed, 1.5 m/s is about 5 km/h",
            0.1,
            10.0,
        ),
        p(
            "decision.max_overspeed_probability",
            _F,
            0.05,
            "-",
            "OVERSPEED_RISK when P(coupling speed > limit) exceeds this",
            0.0,
            1.0,
        ),
        p(
            "decision.max_stall_probability",
            _F,
            0.01,
            "-",
            "STALL_RISK when P(stopping before the coupling chainage) exceeds this",
            0.0,
            1.0,
        ),
        p(
            "decision.min_arrival_probability",
            _F,
            0.95,
            "-",
            "LOW_ARRIVAL_PROBABILITY when P(reaching the coupling chainage) is below this",
            0.0,
            1.0,
        ),
        p(
            "decision.retarder_exit_speeds_mps",
            _FA,
            [3.5, 3.0, 2.5],
            "m/s",
            "Exit speed of the retarders at each braking position: master, group, track; a "
            "faster cut leaves a retarder at it, and predictions downstream assume it",
            0.3,
            15.0,
        ),
        p(
            "decision.switch_throw_time_s",
            _F,
            1.0,
            "s",
            "Time to throw a switch between two cuts whose routes part there",
            0.0,
            10.0,
        ),
        p(
            "decision.min_headway_s",
            _F,
            2.0,
            "s",
            "CATCH_UP_RISK when the P5 time gap to the preceding cut is below this: at the "
            "parting switch, its arrival less the preceding cut's clearing and the throw time; "
            "on the same track, its arrival at the coupling point less the preceding cut's",
            0.0,
            600.0,
        ),
        # -- track fill --
        p(
            "track.safety_margin_m",
            _F,
            5.0,
            "m",
            "A cut's coupling point lies this far short of the last standing wagon",
            0.0,
            100.0,
        ),
        p(
            "track.wagon_length_m",
            _F,
            14.0,
            "m",
            "Length of one wagon over its couplers: a coupled cut shortens its track's free "
            "length by wagon_count times this",
            5.0,
            40.0,
        ),
        p(
            "track.stale_after_s",
            _F,
            900.0,
            "s",
            "A track whose last occupancy report is older than this is TRACK_FILL_STALE",
            1.0,
            86_400.0,
        ),
        p(
            "track.unknown_free_share",
            _F,
            0.5,
            "-",
            "Share of a track's length from its clearance point to its end assumed free while "
            "no occupancy report was ever received (TRACK_FILL_UNKNOWN)",
            0.0,
            1.0,
        ),
        # -- online rollability update --
        p(
            "update.enabled",
            _B,
            True,
            "-",
            "Publish an updated envelope (UPDATED_FROM_MEASUREMENT) after each measured speed "
            "of a cut, for the chainages ahead of the detector",
        ),
        p(
            "update.detector_sigma_mps",
            _F,
            0.05,
            "m/s",
            "Standard deviation of a detector's speed error, the likelihood of the update",
            0.005,
            2.0,
        ),
        # -- calibration --
        p(
            "calibration.seasons",
            _SA,
            list(DEFAULT_SEASONS),
            "-",
            "Seasons that have a calibration; each gets calibration.<season>.* parameters",
            read_only=True,
        ),
        p(
            "calibration.locked",
            _B,
            True,
            "-",
            "Refuse every runtime change of the calibration.* parameters through set_parameters "
            "(anyone on the DDS domain can call it; see docs/security.md); false is the explicit "
            "unlock that allows runtime season switches and updates",
            read_only=True,
        ),
        p(
            "calibration.active_season",
            _S,
            "summer",
            "-",
            "Season whose calibration is used for the next release",
        ),
        p(
            "calibration.file",
            _S,
            "",
            "-",
            "Path of a season calibration YAML to load now (see config/season_example.yaml); "
            "empty = none",
        ),
        p(
            "calibration.unknown_loaded_share",
            _F,
            0.5,
            "-",
            "LOADING_UNKNOWN cuts draw f_eq from a mixture of the loaded and empty priors "
            "with this loaded share, widened to 10 % above the wider prior",
            0.0,
            1.0,
        ),
    ]


_STATIC = tuple(_static())


def season_parameters(season: str) -> list[ParameterSpec]:
    """The calibration parameters of one season: an id and a gamma prior per loading.

    The ranges start at 0 so that a value such as 0.0013 reaches the per-mille
    check, which names it as a probable ratio; zero itself is refused there too.
    A season without defaults of its own starts from those of ``FALLBACK_SEASON``.
    """
    empty_mean, empty_std, loaded_mean, loaded_std = DEFAULT_CALIBRATION.get(
        season, DEFAULT_CALIBRATION[FALLBACK_SEASON]
    )
    prefix = f"calibration.{season}"
    p = ParameterSpec
    resistance = (0.0, RESISTANCE_LIMIT_PERMILLE)
    spread = (0.0, RESISTANCE_STD_LIMIT_PERMILLE)
    return [
        p(
            f"{prefix}.calibration_id",
            _S,
            f"default-{season}",
            "-",
            f"Identifier of the {season} calibration, stamped on every envelope",
        ),
        p(
            f"{prefix}.empty_resistance_mean_permille",
            _F,
            empty_mean,
            "permille",
            f"Mean equivalent resistance f_eq of empty cuts in {season}",
            *resistance,
        ),
        p(
            f"{prefix}.empty_resistance_std_permille",
            _F,
            empty_std,
            "permille",
            f"Standard deviation of f_eq of empty cuts in {season}",
            *spread,
        ),
        p(
            f"{prefix}.loaded_resistance_mean_permille",
            _F,
            loaded_mean,
            "permille",
            f"Mean equivalent resistance f_eq of loaded cuts in {season}",
            *resistance,
        ),
        p(
            f"{prefix}.loaded_resistance_std_permille",
            _F,
            loaded_std,
            "permille",
            f"Standard deviation of f_eq of loaded cuts in {season}",
            *spread,
        ),
    ]


def parameter_table(seasons: Sequence[str] = DEFAULT_SEASONS) -> dict[str, ParameterSpec]:
    """All parameters, keyed by name, for the given seasons."""
    specs = list(_STATIC)
    for season in seasons:
        specs.extend(season_parameters(season))
    return {s.name: s for s in specs}


def defaults(seasons: Sequence[str] = DEFAULT_SEASONS) -> dict[str, ParameterValue]:
    """Default value of every parameter (a fresh copy: lists may be changed by the caller)."""
    return {name: _copy(spec.default) for name, spec in parameter_table(seasons).items()}


def _copy(value: ParameterValue) -> ParameterValue:
    if isinstance(value, list):
        return value.copy()
    return value
