"""The predictor's configuration: typed, frozen, built and validated as a whole.

:meth:`PredictorConfig.from_parameters` checks every value against the
declaration table (type, range, per-mille plausibility) and across parameters
(the yard file is a valid route tree, the active season has a calibration), then builds one
frozen dataclass per parameter group.  The core reads these by attribute, in
the units their field names carry.  A batch of updates is accepted only if the
configuration it produces is valid, so a rejected batch leaves the
configuration in force untouched.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from hump_predictor.checks import InputError, finite, in_range, permille, read_yaml
from hump_predictor.params.declarations import (
    DEFAULT_SEASONS,
    Kind,
    ParameterSpec,
    ParameterValue,
    defaults,
    parameter_table,
)
from hump_predictor.params.season import (
    SeasonCalibration,
    check_season_name,
    load_season_file,
    season_from_parameters,
)
from hump_predictor.physics.profile import Profile
from hump_predictor.physics.yard import BrakingPosition, Yard
from hump_predictor.uncertainty.distributions import TruncatedNormal

MAX_STRING_LENGTH = 4096
#: The embedded default yard, used when ``yard.file`` is empty.
DEFAULT_YARD_FILE = Path(__file__).resolve().parents[1] / "physics" / "yards" / "default.yaml"


@dataclass(frozen=True)
class PhysicsConfig:
    """Physical constants (``physics.*``).

    Attributes
    ----------
    gravity_mps2 : float
        Gravitational acceleration g [m/s^2].
    air_density_kgpm3 : float
        Air density rho [kg/m^3].
    """

    gravity_mps2: float
    air_density_kgpm3: float


@dataclass(frozen=True)
class VehicleConfig:
    """Cut properties used unless a release overrides them (``vehicle.*``).

    Attributes
    ----------
    kappa : float
        Rotating-mass coefficient, m_eff = m (1 + kappa) [-].
    frontal_area_m2 : float
        Frontal area A [m^2].
    drag_coefficient : float
        Drag coefficient C_D [-].
    """

    kappa: float
    frontal_area_m2: float
    drag_coefficient: float


@dataclass(frozen=True)
class EnsembleConfig:
    """The Monte Carlo ensemble of every release (``ensemble.*``).

    Attributes
    ----------
    samples : int
        Samples per release [-].
    seed : int
        Base seed; a release's ensemble is seeded with (seed, sequence) [-].
    step_m : float
        Largest integration step [m].
    release_speed_sigma_mps : float
        Standard deviation of the release radar [m/s].
    mass_sigma_pct : float
        Standard deviation of the weighed mass [% of the mass].
    gradient_sigma_permille : float
        Standard deviation of the surveyed gradient [permille].
    """

    samples: int
    seed: int
    step_m: float
    release_speed_sigma_mps: float
    mass_sigma_pct: float
    gradient_sigma_permille: float


@dataclass(frozen=True)
class WindConfig:
    """Wind handling (``wind.*``).

    Attributes
    ----------
    window_s : float
        Averaging window of the anemometer samples [s].
    stale_after_s : float
        Age of the newest valid sample after which the wind is stale [s].
    future_tolerance_s : float
        A sample stamped further than this in the future is rejected [s].
    sigma_floor_mps : float
        Smallest standard deviation of the sampled track wind [m/s].
    gust_factor : float
        Share of the mean gust excess added as wind spread [-].
    process_window_s : float
        Samples that set the wind's fluctuation during the roll [s]; 0 = constant wind.
    process_max_time_s : float
        Longest correlation time of that fluctuation [s].
    fallback : TruncatedNormal
        Track wind [m/s] assumed when wind is stale or missing: ``wind.fallback_mean_mps``,
        ``wind.fallback_sigma_mps``, truncated to +/- ``wind.fallback_limit_mps``.
    """

    window_s: float
    stale_after_s: float
    future_tolerance_s: float
    sigma_floor_mps: float
    gust_factor: float
    process_window_s: float
    process_max_time_s: float
    fallback: TruncatedNormal


@dataclass(frozen=True)
class ReleaseConfig:
    """Release validation and the release STALE timer (``release.*``).

    Attributes
    ----------
    stale_after_s : float
        No release for this long turns the release diagnostics STALE [s].
    future_tolerance_s : float
        A release stamped further than this in the future is rejected [s].
    max_age_s : float
        A release older than this when received is rejected; 0 = no limit [s].
    history : int
        Recent cuts kept for duplicate detection and measurement matching [-].
    """

    stale_after_s: float
    future_tolerance_s: float
    max_age_s: float
    history: int


@dataclass(frozen=True)
class DecisionConfig:
    """Decision limits (``decision.*``).

    Attributes
    ----------
    max_coupling_speed_mps : float
        Largest acceptable coupling speed [m/s].
    max_overspeed_probability, max_stall_probability, min_arrival_probability : float
        Flag thresholds [-].
    retarder_exit_speeds_mps : dict of BrakingPosition to float
        Exit speed of the retarders at each braking position [m/s].
    switch_throw_time_s : float
        Time to throw a parting switch between two cuts [s].
    min_headway_s : float
        CATCH_UP_RISK below this P5 time gap [s].
    retarder_min_exit_speed_mps, retarder_max_exit_speed_mps : dict of BrakingPosition to float
        The range of exit speeds each braking position is advised [m/s].
    retarder_energy_capacity_j : dict of BrakingPosition to float
        Energy a retarder can remove from one cut [J].
    retarder_control_sigma_mps : dict of BrakingPosition to float
        Standard deviation of the exit speed about the advice [m/s].
    max_cannot_reach_probability : float
        RETARDER_CANNOT_REACH threshold [-].
    advice_policy : str
        ``highest``, ``middle``, ``lowest`` or ``fixed``.
    empty_window_policy : str
        ``protect_coupling`` or ``avoid_stall``.
    """

    max_coupling_speed_mps: float
    max_overspeed_probability: float
    max_stall_probability: float
    min_arrival_probability: float
    retarder_exit_speeds_mps: dict[BrakingPosition, float]
    switch_throw_time_s: float
    min_headway_s: float
    retarder_min_exit_speed_mps: dict[BrakingPosition, float]
    retarder_max_exit_speed_mps: dict[BrakingPosition, float]
    retarder_energy_capacity_j: dict[BrakingPosition, float]
    retarder_control_sigma_mps: dict[BrakingPosition, float]
    max_cannot_reach_probability: float
    advice_policy: str
    empty_window_policy: str


@dataclass(frozen=True)
class TrackConfig:
    """Track fill (``track.*``).

    Attributes
    ----------
    safety_margin_m : float
        A cut couples this far short of the last standing wagon [m].
    wagon_length_m : float
        One wagon over its couplers [m].
    stale_after_s : float
        Age of an occupancy report after which the track's fill is stale [s].
    trim_after_s : float
        Time after a cut stops short until its gap is closed [s].
    closed_below_m : float
        Free length below which the yard sends no cut to a track [m].
    unknown_free_share : float
        Share of a track assumed free before any report [-].
    coupling_sigma_m : float
        Prior standard deviation of the coupling chainage about the predicted one [m].
    coupling_prior_readings : int
        Weight of that prior, in coupling readings [-].
    coupling_error_window : int
        Coupling readings whose errors are kept [-].
    """

    safety_margin_m: float
    wagon_length_m: float
    stale_after_s: float
    trim_after_s: float
    closed_below_m: float
    unknown_free_share: float
    coupling_sigma_m: float
    coupling_prior_readings: int
    coupling_error_window: int


@dataclass(frozen=True)
class UpdateConfig:
    """The online rollability update (``update.*``).

    Attributes
    ----------
    enabled : bool
        Publish an updated envelope after each measured speed.
    detector_sigma_mps : float
        Standard deviation of a detector's speed error [m/s].
    model_sigma_mps : float
        Standard deviation of the model's own error at a detector [m/s].
    resistance_jitter : float
        Kernel share of the posterior f_eq spread that jitters each resampled f_eq [-].
    """

    enabled: bool
    detector_sigma_mps: float
    model_sigma_mps: float
    resistance_jitter: float


@dataclass(frozen=True)
class CalibrationConfig:
    """Seasonal resistance calibrations (``calibration.*``).

    Attributes
    ----------
    seasons : dict of str to SeasonCalibration
        Every calibrated season, in the order of ``calibration.seasons``.
    active_season : str
        The season in force.
    locked : bool
        Runtime changes of ``calibration.*`` are refused.
    file : str
        Path of the season file last loaded, or empty.
    unknown_loaded_share : float
        Loaded share of the f_eq mixture of LOADING_UNKNOWN cuts [-].
    """

    seasons: dict[str, SeasonCalibration]
    active_season: str
    locked: bool
    file: str
    unknown_loaded_share: float

    @property
    def active(self) -> SeasonCalibration:
        """The calibration in force."""
        return self.seasons[self.active_season]


@dataclass(frozen=True)
class SecurityConfig:
    """Authenticated messages (``security.*``).

    Attributes
    ----------
    require_authentication : bool
        Refuse input messages without an authentication code.
    trusted_keys_file : str
        Path of the trusted-keys file; empty = none.
    signing_key_file : str
        Path of the node's signing key file; empty = envelopes unauthenticated.
    max_age_s : float
        Refuse event messages stamped longer ago than this [s]; 0 = no limit.
    future_tolerance_s : float
        Refuse messages stamped further ahead than this [s].
    """

    require_authentication: bool
    trusted_keys_file: str
    signing_key_file: str
    max_age_s: float
    future_tolerance_s: float


@dataclass(frozen=True)
class LifecycleConfig:
    """Who drives the lifecycle node (``lifecycle.*``).

    Attributes
    ----------
    external_control : bool
        Accept transitions asked for through the change_state service; False: only
        autostart and SIGINT/SIGTERM drive the node (it then needs ``autostart``).
    """

    external_control: bool


@dataclass(frozen=True)
class PredictorConfig:
    """Everything the predictor needs, validated.

    Attributes
    ----------
    yard : Yard
        The route tree of ``yard.file``.
    track_bearing_deg : float
        Direction of motion, clockwise from true north [deg].
    autostart : bool
        The node configures and activates itself at start-up.
    physics, vehicle, ensemble, wind, release, decision, track, update, calibration, security,
    lifecycle
        One typed group per parameter group.
    values : mapping of str to value
        The dotted parameter values it was built from, for the node's parameter services
        and :meth:`updated`; the core reads the typed fields.
    """

    yard: Yard
    track_bearing_deg: float
    autostart: bool
    physics: PhysicsConfig
    vehicle: VehicleConfig
    ensemble: EnsembleConfig
    wind: WindConfig
    release: ReleaseConfig
    decision: DecisionConfig
    track: TrackConfig
    update: UpdateConfig
    calibration: CalibrationConfig
    security: SecurityConfig
    lifecycle: LifecycleConfig
    values: Mapping[str, ParameterValue]

    @classmethod
    def from_parameters(
        cls, values: Mapping[str, object], yard: Yard | None = None
    ) -> PredictorConfig:
        """Validate a complete set of parameter values and build the configuration.

        ``calibration.seasons`` must be given; any other name left out takes its
        default.  ``yard``, when given, is the already validated yard of ``yard.file``
        (the file is read otherwise).  Raises InputError naming the parameter, the value,
        its unit and what was expected.
        """
        seasons = _seasons(values.get("calibration.seasons"))
        table = parameter_table(seasons)
        unknown = sorted(set(values) - set(table))
        if unknown:
            raise InputError("parameters", unknown, "-", "only declared parameter names")
        merged = {**{name: spec.default for name, spec in table.items()}, **values}
        v = _Checked({name: check_value(spec, merged[name]) for name, spec in table.items()})
        if yard is None:
            yard = load_yard(v.text("yard.file"))
        calibration = CalibrationConfig(
            seasons={s: season_from_parameters(s, v.values) for s in seasons},
            active_season=v.text("calibration.active_season"),
            locked=v.flag("calibration.locked"),
            file=v.text("calibration.file"),
            unknown_loaded_share=v.number("calibration.unknown_loaded_share"),
        )
        if calibration.active_season not in calibration.seasons:
            raise InputError(
                "calibration.active_season",
                calibration.active_season,
                "-",
                f"one of the calibrated seasons {seasons}",
            )
        release = ReleaseConfig(
            stale_after_s=v.number("release.stale_after_s"),
            future_tolerance_s=v.number("release.future_tolerance_s"),
            max_age_s=v.number("release.max_age_s"),
            history=v.integer("release.history"),
        )
        if 0.0 < release.max_age_s < 1.0:  # shorter than transport jitter
            raise InputError(
                "release.max_age_s", release.max_age_s, "s", "0 (no age limit) or at least 1 s"
            )
        if not v.flag("lifecycle.external_control") and not v.flag("autostart"):
            # nothing could ever configure the node
            raise InputError(
                "lifecycle.external_control",
                False,
                "-",
                "true, or autostart true (without external control only autostart starts it)",
            )
        return cls(
            yard=yard,
            track_bearing_deg=v.number("track_bearing_deg"),
            autostart=v.flag("autostart"),
            physics=PhysicsConfig(
                gravity_mps2=v.number("physics.gravity_mps2"),
                air_density_kgpm3=v.number("physics.air_density_kgpm3"),
            ),
            vehicle=VehicleConfig(
                kappa=v.number("vehicle.kappa"),
                frontal_area_m2=v.number("vehicle.frontal_area_m2"),
                drag_coefficient=v.number("vehicle.drag_coefficient"),
            ),
            ensemble=EnsembleConfig(
                samples=v.integer("ensemble.samples"),
                seed=v.integer("ensemble.seed"),
                step_m=v.number("ensemble.step_m"),
                release_speed_sigma_mps=v.number("ensemble.release_speed_sigma_mps"),
                mass_sigma_pct=v.number("ensemble.mass_sigma_pct"),
                gradient_sigma_permille=v.number("ensemble.gradient_sigma_permille"),
            ),
            wind=_wind(v),
            release=release,
            decision=_decision(v),
            track=TrackConfig(
                safety_margin_m=v.number("track.safety_margin_m"),
                wagon_length_m=v.number("track.wagon_length_m"),
                stale_after_s=v.number("track.stale_after_s"),
                trim_after_s=v.number("track.trim_after_s"),
                closed_below_m=v.number("track.closed_below_m"),
                unknown_free_share=v.number("track.unknown_free_share"),
                coupling_sigma_m=v.number("track.coupling_sigma_m"),
                coupling_prior_readings=v.integer("track.coupling_prior_readings"),
                coupling_error_window=v.integer("track.coupling_error_window"),
            ),
            update=UpdateConfig(
                enabled=v.flag("update.enabled"),
                detector_sigma_mps=v.number("update.detector_sigma_mps"),
                model_sigma_mps=v.number("update.model_sigma_mps"),
                resistance_jitter=v.number("update.resistance_jitter"),
            ),
            calibration=calibration,
            security=_security(v),
            lifecycle=LifecycleConfig(external_control=v.flag("lifecycle.external_control")),
            values=MappingProxyType(v.values),
        )

    def updated(self, changes: Mapping[str, object]) -> PredictorConfig:
        """A new configuration with ``changes`` applied, validated as a whole.

        Raises InputError (and changes nothing) if any change, or the result, is invalid,
        if a read-only parameter would change, or if a calibration.* parameter would change
        while calibration.locked is true.
        """
        table = parameter_table(tuple(self.calibration.seasons))
        for name, value in changes.items():
            spec = table.get(name)
            if spec is None:
                raise InputError(name, value, "-", "a declared parameter name")
            if spec.read_only and check_value(spec, value) != self.values[name]:
                raise InputError(
                    name,
                    value,
                    "-",
                    "no change: the parameter is read-only "
                    "(structural); restart the node with a new parameter file",
                )
            if (
                self.calibration.locked
                and name.startswith("calibration.")
                and value != self.values[name]
            ):
                raise InputError(
                    name,
                    value,
                    "-",
                    "no change: calibration is locked "
                    "(calibration.locked: true); restart the node with a new "
                    "parameter file",
                )
        return PredictorConfig.from_parameters({**self.values, **changes}, self.yard)


class _Checked:
    """Parameter values that passed :func:`check_value`, read with their types."""

    def __init__(self, values: dict[str, ParameterValue]) -> None:
        self.values = values

    def flag(self, name: str) -> bool:
        value = self.values[name]
        assert isinstance(value, bool), name
        return value

    def integer(self, name: str) -> int:
        value = self.values[name]
        assert isinstance(value, int) and not isinstance(value, bool), name
        return value

    def number(self, name: str) -> float:
        value = self.values[name]
        assert isinstance(value, float), name
        return value

    def text(self, name: str) -> str:
        value = self.values[name]
        assert isinstance(value, str), name
        return value

    def numbers(self, name: str) -> tuple[float, ...]:
        value = self.values[name]
        assert isinstance(value, list), name
        return tuple(float(x) for x in value)

    def texts(self, name: str) -> tuple[str, ...]:
        value = self.values[name]
        assert isinstance(value, list), name
        return tuple(str(x) for x in value)


def _seasons(seasons: object) -> list[str]:
    if not isinstance(seasons, list | tuple) or not seasons:
        raise InputError("calibration.seasons", seasons, "-", "a non-empty list of seasons")
    names = [check_season_name("calibration.seasons", s) for s in seasons]
    if len(set(names)) != len(names):
        raise InputError("calibration.seasons", names, "-", "unique season names")
    return names


def check_value(spec: ParameterSpec, value: object) -> ParameterValue:
    """Type, range and unit plausibility of one value; the value in its declared type."""
    name, kind, unit = spec.name, spec.kind, spec.unit
    if kind is Kind.BOOL:
        if not isinstance(value, bool):
            raise InputError(name, value, unit, "true or false")
        return value
    if kind is Kind.STR:
        # a NUL ends a string in ROS (C): the node would hold less than it was given
        if not isinstance(value, str) or len(value) > MAX_STRING_LENGTH or "\x00" in value:
            raise InputError(name, value, unit, "a string without NUL characters")
        return value
    if kind is Kind.STR_ARRAY:
        if not isinstance(value, list | tuple) or not all(
            isinstance(v, str) and "\x00" not in v for v in value
        ):
            raise InputError(name, value, unit, "a list of strings without NUL characters")
        return [str(v) for v in value]
    if kind is Kind.INT:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(name, value, unit, f"an integer in [{spec.low:g}, {spec.high:g}]")
        in_range(name, value, unit, spec.low, spec.high)
        return int(value)
    if kind is Kind.FLOAT:
        return _number(spec, name, value)
    if not isinstance(value, list | tuple) or not value:
        raise InputError(name, value, unit, "a non-empty list of numbers")
    return [_number(spec, f"{name}[{i}]", v) for i, v in enumerate(value)]


def _number(spec: ParameterSpec, field: str, value: object) -> float:
    # an integer is accepted where a double is declared: 18 and 18.0 mean the same
    number = finite(field, value, spec.unit)
    if spec.unit == "permille":
        assert spec.low is not None and spec.high is not None
        return permille(field, number, spec.low, spec.high)
    return in_range(field, number, spec.unit, spec.low, spec.high)


def with_calibration_file(values: Mapping[str, object]) -> dict[str, object]:
    """Start-up parameter values with the season file named by ``calibration.file`` in force.

    The file (as ``hump-predictor calibrate`` writes it) is read and validated; its season
    must be one of ``calibration.seasons``, and its values replace that season's
    ``calibration.<season>.*`` values (the active season stays the one configured).  An
    empty ``calibration.file`` changes nothing.  The node and ``replay --offline --params``
    call this once, at start-up; at run time an unlocked node loads a file through
    ``set_parameters``.  Raises InputError naming ``calibration.file`` (and the file's
    field that is wrong).
    """
    out = dict(values)
    path = out.get("calibration.file", "")
    if path == "":
        return out
    if not isinstance(path, str):
        raise InputError("calibration.file", path, "-", "the path of a season calibration YAML")
    try:
        calibration = load_season_file(path)
    except InputError as err:
        if err.field == "calibration.file":
            raise
        where = f"calibration.file {path!r}: {err.field}"
        raise InputError(where, err.value, err.unit, err.expected) from None
    seasons = _seasons(out.get("calibration.seasons", list(DEFAULT_SEASONS)))
    if calibration.season not in seasons:
        raise InputError(
            "calibration.file",
            path,
            "file",
            f"a season file of one of the calibrated seasons {seasons} "
            f"(the file is for {calibration.season!r})",
        )
    out.update(calibration.as_parameters())
    return out


def load_yard(path: str) -> Yard:
    """The yard of ``yard.file``: the embedded default yard when ``path`` is empty.

    Raises InputError naming ``yard.file`` and the element of the file that is wrong.
    """
    try:
        return Yard.from_file(path or DEFAULT_YARD_FILE)
    except InputError as err:
        where = "yard.file" if err.field == "yard.file" else f"yard.file {path!r}: {err.field}"
        raise InputError(where, err.value, err.unit, err.expected) from None


def _wind(v: _Checked) -> WindConfig:
    limit = v.number("wind.fallback_limit_mps")
    mean = v.number("wind.fallback_mean_mps")
    fallback = TruncatedNormal(mean, v.number("wind.fallback_sigma_mps"), -limit, limit)
    in_range("wind.fallback_mean_mps", mean, "m/s", -limit, limit)
    return WindConfig(
        window_s=v.number("wind.window_s"),
        stale_after_s=v.number("wind.stale_after_s"),
        future_tolerance_s=v.number("wind.future_tolerance_s"),
        sigma_floor_mps=v.number("wind.sigma_floor_mps"),
        gust_factor=v.number("wind.gust_factor"),
        process_window_s=v.number("wind.process_window_s"),
        process_max_time_s=v.number("wind.process_max_time_s"),
        fallback=fallback,
    )


def _security(v: _Checked) -> SecurityConfig:
    # the key files are read (and their modes checked) where they are used: the node at
    # start-up (hump_predictor.ros.node), the tools from their options
    return SecurityConfig(
        require_authentication=v.flag("security.require_authentication"),
        trusted_keys_file=v.text("security.trusted_keys_file"),
        signing_key_file=v.text("security.signing_key_file"),
        max_age_s=v.number("security.max_age_s"),
        future_tolerance_s=v.number("security.future_tolerance_s"),
    )


ADVICE_POLICIES = ("highest", "middle", "lowest", "fixed")
EMPTY_WINDOW_POLICIES = ("protect_coupling", "avoid_stall")


def _decision(v: _Checked) -> DecisionConfig:
    positions = list(BrakingPosition)

    def per_position(name: str, unit: str, what: str) -> dict[BrakingPosition, float]:
        values = v.numbers(name)
        if len(values) != len(positions):
            raise InputError(
                name,
                list(values),
                unit,
                f"one {what} per braking position {[p.value for p in positions]}",
            )
        return dict(zip(positions, values, strict=True))

    low = per_position("decision.retarder_min_exit_speed_mps", "m/s", "exit speed")
    high = per_position("decision.retarder_max_exit_speed_mps", "m/s", "exit speed")
    for position in positions:
        if low[position] > high[position]:
            raise InputError(
                "decision.retarder_min_exit_speed_mps",
                list(low.values()),
                "m/s",
                f"at most decision.retarder_max_exit_speed_mps {list(high.values())}",
            )
    for name, allowed in (
        ("decision.advice_policy", ADVICE_POLICIES),
        ("decision.empty_window_policy", EMPTY_WINDOW_POLICIES),
    ):
        if v.text(name) not in allowed:
            raise InputError(name, v.text(name), "-", f"one of {list(allowed)}")
    return DecisionConfig(
        max_coupling_speed_mps=v.number("decision.max_coupling_speed_mps"),
        max_overspeed_probability=v.number("decision.max_overspeed_probability"),
        max_stall_probability=v.number("decision.max_stall_probability"),
        min_arrival_probability=v.number("decision.min_arrival_probability"),
        retarder_exit_speeds_mps=per_position(
            "decision.retarder_exit_speeds_mps", "m/s", "exit speed"
        ),
        switch_throw_time_s=v.number("decision.switch_throw_time_s"),
        min_headway_s=v.number("decision.min_headway_s"),
        retarder_min_exit_speed_mps=low,
        retarder_max_exit_speed_mps=high,
        retarder_energy_capacity_j=per_position(
            "decision.retarder_energy_capacity_j", "J", "energy capacity"
        ),
        retarder_control_sigma_mps=per_position(
            "decision.retarder_control_sigma_mps", "m/s", "control error"
        ),
        max_cannot_reach_probability=v.number("decision.max_cannot_reach_probability"),
        advice_policy=v.text("decision.advice_policy"),
        empty_window_policy=v.text("decision.empty_window_policy"),
    )


def parameters_from_file(path: str | Path, node_name: str = "hump_predictor") -> dict[str, object]:
    """The dotted parameter values of ``node_name`` in a ROS 2 parameter YAML file, over the
    defaults.

    Nested mappings under ``ros__parameters`` become dotted names, as ROS 2
    reads them; a ``/**`` section applies too.  As for the node, which declares every
    parameter with its default, a file need only hold the parameters it changes.
    """
    data = read_yaml("params-file", path)
    if not isinstance(data, dict):
        raise InputError("params-file", str(path), "file", "a mapping of node names")
    values: dict[str, object] = {}
    for key in ("/**", node_name, f"/{node_name}"):
        section = data.get(key)
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            values.update(_flatten(section["ros__parameters"]))
    if not values:
        raise InputError(
            "params-file", str(path), "file", f"a '{node_name}: ros__parameters:' section"
        )
    return {**defaults(), **values}


def profile_from_file(path: str | Path, field: str = "--profile") -> Profile:
    """A profile YAML file (the keys of :meth:`Profile.from_mapping`); errors name ``field``."""
    data = read_yaml(field, path)
    if not isinstance(data, dict):
        raise InputError(field, path, "file", "a YAML mapping of profile keys")
    return Profile.from_mapping(data)


def _flatten(tree: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out
