"""The predictor's configuration, built and validated as a whole from parameter values.

:func:`PredictorConfig.from_parameters` checks every value against the
declaration table (type, range, per-mille plausibility) and across parameters
(chainage names exist, the active season has a calibration).  A batch of
updates is accepted only if the configuration it produces is valid, so a
rejected batch leaves the configuration in force untouched.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from hump_predictor.checks import InputError, finite, in_range, permille, read_yaml
from hump_predictor.params.declarations import ParameterSpec, parameter_table
from hump_predictor.params.season import (
    SeasonCalibration,
    check_season_name,
    season_from_parameters,
)
from hump_predictor.physics.profile import Profile
from hump_predictor.uncertainty.distributions import Distribution, TruncatedNormal


@dataclass(frozen=True)
class WindConfig:
    """Wind handling; see the ``wind.*`` parameters for meanings and units."""

    window_s: float
    stale_after_s: float
    future_tolerance_s: float
    sigma_floor_mps: float
    gust_factor: float
    fallback: Distribution


@dataclass(frozen=True)
class DecisionConfig:
    """Decision limits; see the ``decision.*`` parameters."""

    coupling_index: int
    max_coupling_speed_mps: float
    max_overspeed_probability: float
    max_stall_probability: float
    min_arrival_probability: float
    retarder_indices: tuple[int, ...]
    retarder_exit_speeds_mps: tuple[float, ...]
    switch_indices: tuple[int, ...]
    min_headway_s: float

    @property
    def speed_caps_mps(self) -> dict[int, float]:
        """Retarder exit speeds by report chainage index [m/s]."""
        return dict(zip(self.retarder_indices, self.retarder_exit_speeds_mps, strict=True))


@dataclass(frozen=True)
class PredictorConfig:
    """Everything the predictor needs, validated.

    Attributes
    ----------
    values : dict
        The parameter values it was built from (name -> value).
    profile : Profile
    wind : WindConfig
    decision : DecisionConfig
    calibrations : dict of str to SeasonCalibration
    """

    values: dict[str, object]
    profile: Profile
    wind: WindConfig
    decision: DecisionConfig
    calibrations: dict[str, SeasonCalibration]

    def __getitem__(self, name: str) -> object:
        return self.values[name]

    @property
    def active(self) -> SeasonCalibration:
        """The calibration in force."""
        return self.calibrations[str(self.values["calibration.active_season"])]

    @classmethod
    def from_parameters(cls, values: Mapping[str, object]) -> PredictorConfig:
        """Validate a complete set of parameter values and build the configuration."""
        seasons = values.get("calibration.seasons")
        if not isinstance(seasons, list | tuple) or not seasons:
            raise InputError("calibration.seasons", seasons, "-", "a non-empty list of seasons")
        seasons = [check_season_name("calibration.seasons", s) for s in seasons]
        if len(set(seasons)) != len(seasons):
            raise InputError("calibration.seasons", seasons, "-", "unique season names")
        table = parameter_table(seasons)
        unknown = sorted(set(values) - set(table))
        if unknown:
            raise InputError("parameters", unknown, "-", "only declared parameter names")
        merged = {name: spec.default for name, spec in table.items()}
        merged.update(values)
        checked = {name: check_value(spec, merged[name]) for name, spec in table.items()}
        profile = _profile(checked)
        names = list(profile.chainage_names)
        calibrations = {s: season_from_parameters(s, checked) for s in seasons}
        active = checked["calibration.active_season"]
        if active not in calibrations:
            raise InputError(
                "calibration.active_season",
                active,
                "-",
                f"one of the calibrated seasons {seasons}",
            )
        if 0.0 < checked["release.max_age_s"] < 1.0:  # shorter than transport jitter
            raise InputError(
                "release.max_age_s",
                checked["release.max_age_s"],
                "s",
                "0 (no age limit) or at least 1 s",
            )
        limit = checked["wind.fallback_limit_mps"]
        fallback = TruncatedNormal(
            checked["wind.fallback_mean_mps"], checked["wind.fallback_sigma_mps"], -limit, limit
        )
        in_range("wind.fallback_mean_mps", checked["wind.fallback_mean_mps"], "m/s", -limit, limit)
        wind = WindConfig(
            window_s=checked["wind.window_s"],
            stale_after_s=checked["wind.stale_after_s"],
            future_tolerance_s=checked["wind.future_tolerance_s"],
            sigma_floor_mps=checked["wind.sigma_floor_mps"],
            gust_factor=checked["wind.gust_factor"],
            fallback=fallback,
        )
        retarders = tuple(
            _index("decision.retarder_chainage_names", names, n)
            for n in checked["decision.retarder_chainage_names"]
        )
        exits = checked["decision.retarder_exit_speeds_mps"]
        if not retarders or len(exits) != len(retarders):
            raise InputError(
                "decision.retarder_exit_speeds_mps",
                exits,
                "m/s",
                f"one exit speed per retarder ({len(retarders)})",
            )
        decision = DecisionConfig(
            coupling_index=_index(
                "decision.coupling_chainage_name",
                names,
                checked["decision.coupling_chainage_name"],
            ),
            max_coupling_speed_mps=checked["decision.max_coupling_speed_mps"],
            max_overspeed_probability=checked["decision.max_overspeed_probability"],
            max_stall_probability=checked["decision.max_stall_probability"],
            min_arrival_probability=checked["decision.min_arrival_probability"],
            retarder_indices=retarders,
            retarder_exit_speeds_mps=tuple(exits),
            switch_indices=tuple(
                _index("decision.switch_chainage_names", names, n)
                for n in checked["decision.switch_chainage_names"]
            ),
            min_headway_s=checked["decision.min_headway_s"],
        )
        return cls(dict(checked), profile, wind, decision, calibrations)

    def updated(self, changes: Mapping[str, object]) -> PredictorConfig:
        """A new configuration with ``changes`` applied, validated as a whole.

        Raises InputError (and changes nothing) if any change, or the result, is invalid,
        if a read-only parameter would change, or if a calibration.* parameter would change
        while calibration.locked is true.
        """
        table = parameter_table(self.values["calibration.seasons"])
        locked = self.values["calibration.locked"]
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
            if locked and name.startswith("calibration.") and value != self.values[name]:
                raise InputError(
                    name,
                    value,
                    "-",
                    "no change: calibration is locked "
                    "(calibration.locked: true); restart the node with a new "
                    "parameter file",
                )
        return PredictorConfig.from_parameters({**self.values, **changes})


def check_value(spec: ParameterSpec, value: object) -> object:
    """Type, range and unit plausibility of one value."""
    name, kind = spec.name, spec.kind
    unit = spec.unit
    if kind == "bool":
        if not isinstance(value, bool):
            raise InputError(name, value, unit, "true or false")
        return value
    if kind == "str":
        if not isinstance(value, str) or len(value) > 4096:
            raise InputError(name, value, unit, "a string")
        return value
    if kind == "str[]":
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise InputError(name, value, unit, "a list of strings")
        return list(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(name, value, unit, f"an integer in [{spec.low:g}, {spec.high:g}]")
        in_range(name, value, unit, spec.low, spec.high)
        return int(value)
    if kind == "float":
        return _number(spec, name, value, unit)
    if not isinstance(value, list | tuple) or not value:
        raise InputError(name, value, unit, "a non-empty list of numbers")
    return [_number(spec, f"{name}[{i}]", v, unit) for i, v in enumerate(value)]


def _number(spec: ParameterSpec, field: str, value: object, unit: str) -> float:
    # an integer is accepted where a double is declared: 18 and 18.0 mean the same
    number = finite(field, value, unit)
    if spec.name.endswith("_permille"):
        return permille(field, number, spec.low, spec.high)
    return in_range(field, number, unit, spec.low, spec.high)


def _profile(values: Mapping[str, object]) -> Profile:
    try:
        return Profile.from_arrays(
            section_length_m=values["profile.section_length_m"],
            section_gradient_permille=values["profile.section_gradient_permille"],
            chainage_name=values["profile.chainage_name"],
            chainage_m=values["profile.chainage_m"],
            section_extra_resistance_permille=values["profile.section_extra_resistance_permille"],
        )
    except InputError as err:
        raise InputError(f"profile.* ({err.field})", err.value, err.unit, err.expected) from None


def _index(name: str, names: list[str], target: object) -> int:
    if target not in names:
        raise InputError(name, target, "-", f"one of the report chainages {names}")
    return names.index(target)


def parameters_from_file(path: str | Path, node_name: str = "hump_predictor") -> dict[str, object]:
    """The dotted parameter values of ``node_name`` in a ROS 2 parameter YAML file.

    Nested mappings under ``ros__parameters`` become dotted names, as ROS 2
    reads them; a ``/**`` section applies too.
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
    return values


def _flatten(tree: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out
