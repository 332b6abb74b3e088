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
    "lifecycle": "Who may drive the lifecycle node's transitions.",
    "security": 'Authenticated messages (EN 50159; README "Security"): key files, the time '
    "window,\nand the explicit mode that accepts unauthenticated messages. All read-only: the "
    "parameter\nservices are open to anyone on the DDS domain.",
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
        p(
            "lifecycle.external_control",
            _B,
            True,
            "-",
            "Accept lifecycle transitions asked for through the node's change_state service "
            "(anyone on the DDS domain can call it); false: every external transition is "
            "refused and counted (lifecycle_refused in the security diagnostics), and only "
            "autostart and SIGINT/SIGTERM drive the node, so it needs autostart: true",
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
            0.0,
            "permille",
            "Standard deviation of the surveyed gradient's error common to all sections that "
            "the calibration leaves: 0 when the season's f_eq was identified on this yard's "
            "own runs (a common gradient error acts as an f_eq offset, so the class means "
            "hold it already); the survey's accuracy when the calibration comes from another "
            "yard",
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
            "wind.process_window_s",
            _F,
            300.0,
            "s",
            "Anemometer samples whose along-track variance and autocorrelation set the wind's "
            "fluctuation during the roll (an Ornstein-Uhlenbeck process per sample); 0 = a "
            "constant wind per sample",
            0.0,
            3600.0,
        ),
        p(
            "wind.process_max_time_s",
            _F,
            120.0,
            "s",
            "Longest correlation time the wind's fluctuation is given (a longer one is the "
            "constant part's)",
            1.0,
            3600.0,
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
        p(
            "decision.retarder_min_exit_speed_mps",
            _FA,
            [1.0, 1.0, 0.5],
            "m/s",
            "Lowest exit speed each braking position (master, group, track) can hold a cut "
            "to without stopping it: the advised exit-speed window starts there at the lowest",
            0.0,
            15.0,
        ),
        p(
            "decision.retarder_max_exit_speed_mps",
            _FA,
            [6.0, 5.0, 4.0],
            "m/s",
            "Highest exit speed each braking position (master, group, track) is advised: the "
            "window ends there at the highest (a retarder never accelerates a cut)",
            0.3,
            15.0,
        ),
        p(
            "decision.retarder_energy_capacity_j",
            _FA,
            [1.5e6, 1.2e6, 0.8e6],
            "J",
            "Energy a retarder of each braking position (master, group, track) can remove "
            "from one cut, rotating share included; a cut it cannot bring down to the advice "
            "leaves faster, and the retarder before it is advised so that this rarely happens",
            0.0,
            1e8,
        ),
        p(
            "decision.retarder_control_sigma_mps",
            _FA,
            [0.2, 0.15, 0.1],
            "m/s",
            "Standard deviation of each braking position's (master, group, track) exit speed "
            "about the advised one: the windows and the downstream predictions include it",
            0.0,
            2.0,
        ),
        p(
            "decision.max_cannot_reach_probability",
            _F,
            0.1,
            "-",
            "RETARDER_CANNOT_REACH when P(entry speed < advised exit speed) exceeds this at a "
            "retarder; also the share of cuts an earlier retarder may leave unable to reach "
            "the later retarder's window, or faster than it can brake to its window",
            0.0,
            1.0,
        ),
        p(
            "decision.advice_policy",
            _S,
            "highest",
            "-",
            "Advised exit speed inside a feasible window: highest (throughput: the highest "
            "speed meeting the overspeed bound that the cut reaches), middle, lowest, or fixed "
            "(decision.retarder_exit_speeds_mps, the baseline without advice)",
        ),
        p(
            "decision.empty_window_policy",
            _S,
            "protect_coupling",
            "-",
            "Advised exit speed where no speed meets both bounds (NO_FEASIBLE_EXIT_SPEED): "
            "protect_coupling (the window's upper end, the overspeed bound) or avoid_stall "
            "(its lower end, the stall bound)",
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
            "track.trim_after_s",
            _F,
            300.0,
            "s",
            "Time after a cut stops short on its track until the yard closes the gap (the "
            "trimmer pushes it onto the standing wagons): a cut behind it couples on its rear "
            "only if it gets there before then; 86400 for a yard that leaves gaps open",
            1.0,
            86_400.0,
        ),
        p(
            "track.closed_below_m",
            _F,
            0.0,
            "m",
            "The yard closes a track to new cuts while its free length is below this (a full "
            "track waits for its pull-out): a cut released to a track whose estimate, less "
            "the cuts on their way ahead of it, leaves less than this or less than the cut's "
            "own length says the track was pulled out since its last report: the envelope "
            "is TRACK_FILL_STALE and its windows must hold with half the samples coupling on "
            "the emptied track; 0 (the default) checks the cut's length only",
            0.0,
            5000.0,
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
        p(
            "track.coupling_sigma_m",
            _F,
            10.0,
            "m",
            "Prior standard deviation of where a cut couples about its predicted coupling "
            "point (the track fill estimate's error): each sample couples at its own offset, "
            "so the coupling-point speeds, times and arrival carry it; the coupling readings "
            "(detector coupling_point, at the chainage where the cut coupled) refine it",
            0.0,
            500.0,
        ),
        p(
            "track.coupling_prior_readings",
            _I,
            10,
            "-",
            "Weight of track.coupling_sigma_m, in coupling readings: a sample draws its "
            "offset from the prior with this weight against the readings kept, else one of "
            "the readings' errors",
            0,
            100_000,
        ),
        p(
            "track.coupling_error_window",
            _I,
            200,
            "-",
            "Latest coupling readings whose errors (the coupling chainage read less the "
            "predicted one) the samples' coupling offsets are drawn from",
            1,
            100_000,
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
        p(
            "update.model_sigma_mps",
            _F,
            0.05,
            "m/s",
            "Standard deviation of the model's own error at a detector, which no sample "
            "represents: added in quadrature to the detector's error in the likelihood, and "
            "kept in the speed the posterior rolls on from",
            0.0,
            2.0,
        ),
        p(
            "update.resistance_jitter",
            _F,
            0.2,
            "-",
            "Kernel share of the posterior f_eq spread by which each resampled f_eq is "
            "jittered (mean and variance kept), so duplicated samples part",
            0.0,
            0.9,
        ),
        # -- security --
        p(
            "security.require_authentication",
            _B,
            True,
            "-",
            "Refuse every input message without an authentication code; false is the explicit "
            "mode that accepts them (the node says so with a WARN diagnostic)",
            read_only=True,
        ),
        p(
            "security.trusted_keys_file",
            _S,
            "",
            "-",
            "Path of the trusted-keys file: the public keys of the sources whose messages the "
            "node accepts (hump-predictor keys); must not be writable by group or others; "
            "empty = none (only with require_authentication false)",
            read_only=True,
        ),
        p(
            "security.signing_key_file",
            _S,
            "",
            "-",
            "Path of the node's own signing key file, which signs every envelope (hump-predictor "
            "keys); must be readable by its owner only (mode 600); empty = envelopes "
            "unauthenticated (only with require_authentication false)",
            read_only=True,
        ),
        p(
            "security.max_age_s",
            _F,
            120.0,
            "s",
            "An authenticated release or speed measurement stamped longer than this before it "
            "is received is refused (stale); occupancy is a state, and old wind is flagged "
            "WIND_STALE; 0 = no limit, for replaying recorded days to a live node",
            0.0,
            86_400.0,
            read_only=True,
        ),
        p(
            "security.future_tolerance_s",
            _F,
            5.0,
            "s",
            "An authenticated message stamped further than this in the future is refused (future)",
            0.0,
            600.0,
            read_only=True,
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
            "Path of a season calibration YAML (see config/season_example.yaml), put in force "
            "for its season at start-up (a bad file: exit 2) and, on an unlocked node, when "
            "set at run time; empty = none",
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
