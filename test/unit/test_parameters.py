"""Parameters declared once: the table, the YAML, the descriptors and the messages agree."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hump_predictor_msgs.msg import SpeedEnvelope

from hump_predictor.checks import InputError
from hump_predictor.params.config import (
    DEFAULT_YARD_FILE,
    PredictorConfig,
    check_value,
    parameters_from_file,
)
from hump_predictor.params.declarations import Kind, ParameterSpec, defaults, parameter_table
from hump_predictor.physics.yard import Yard
from hump_predictor.ros.node import descriptor
from hump_predictor.service.envelope import Status

CONFIG = Path(__file__).resolve().parents[2] / "config" / "hump_predictor.yaml"


def _file_keys(tree: dict, prefix: str = "") -> dict[str, object]:
    """The dotted keys the file itself holds (not the defaults parameters_from_file adds)."""
    out: dict[str, object] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_file_keys(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def test_yaml_has_exactly_the_declared_keys_with_their_defaults() -> None:
    values = _file_keys(yaml.safe_load(CONFIG.read_text())["hump_predictor"]["ros__parameters"])
    table = parameter_table(values["calibration.seasons"])
    assert set(values) == set(table)
    for name, spec in table.items():
        assert values[name] == spec.default, name


def test_yaml_documents_every_key_with_its_unit_and_default() -> None:
    lines = CONFIG.read_text().splitlines()
    table = parameter_table()
    for name, spec in table.items():
        leaf = name.rsplit(".", 1)[-1]
        index = next(
            i
            for i, line in enumerate(lines)
            if line.strip().startswith(f"{leaf}:") and _path_of(lines, i) == name
        )
        comment = lines[index - 1].strip()
        assert comment.startswith("#"), name
        assert f"{spec.description} [{spec.unit}]." in comment, name
        assert "Default" in comment, name
        assert ("Read-only" in comment) == spec.read_only, name


def _path_of(lines: list[str], index: int) -> str:
    """Dotted key of YAML line ``index`` from the indentation of the lines above it."""
    indent = len(lines[index]) - len(lines[index].lstrip())
    parts = [lines[index].strip().split(":")[0]]
    for line in reversed(lines[:index]):
        if not line.strip() or line.strip().startswith("#"):
            continue
        level = len(line) - len(line.lstrip())
        if level < indent:
            key = line.strip().split(":")[0]
            if key in ("ros__parameters", "hump_predictor"):
                break
            parts.insert(0, key)
            indent = level
    return ".".join(parts)


def test_every_parameter_has_a_unit_and_numbers_a_range() -> None:
    for name, spec in parameter_table().items():
        assert spec.unit and not spec.description.endswith("]"), name
        assert (spec.low is not None) == spec.kind.numeric, name
        assert check_value(spec, spec.default) == spec.default, name
        desc = descriptor(spec)
        assert desc.description == f"{spec.description} [{spec.unit}]", name
        assert desc.read_only == spec.read_only, name
        if spec.kind is Kind.FLOAT:
            assert desc.floating_point_range[0].from_value == spec.low
        if spec.kind is Kind.INT:
            assert desc.integer_range[0].to_value == spec.high


@pytest.mark.parametrize(
    ("kind", "default", "low", "high"),
    [
        (Kind.FLOAT, 1, 0.0, 2.0),  # an int default for a double
        (Kind.INT, 1.0, 0, 2),
        (Kind.FLOAT_ARRAY, ["a"], 0.0, 1.0),
        (Kind.BOOL, 1, None, None),
        (Kind.FLOAT, 1.0, None, None),  # a number without a range
        (Kind.STR, "x", 0.0, 1.0),  # a range for a string
    ],
)
def test_a_wrong_declaration_fails_at_import(
    kind: Kind, default: object, low: float | None, high: float | None
) -> None:
    with pytest.raises(TypeError, match=r"^x_y: "):
        ParameterSpec("x_y", kind, default, "-", "Meaning", low, high)  # type: ignore[arg-type]


def test_structural_parameters_are_read_only() -> None:
    table = parameter_table()
    for name in (
        "yard.file",
        "track_bearing_deg",
        "physics.gravity_mps2",
        "calibration.seasons",
    ):
        assert table[name].read_only, name
    assert not table["calibration.active_season"].read_only


def test_the_default_yard_is_the_embedded_one() -> None:
    config = PredictorConfig.from_parameters(parameters_from_file(CONFIG))
    assert config.yard == Yard.from_file(DEFAULT_YARD_FILE)
    assert len(config.yard.tracks) >= 8
    route = config.yard.route(config.yard.tracks[0])
    assert route.pieces[0].length_m == 60.0 and route.pieces[0].gradient_permille == 18.0


def test_a_bad_yard_file_names_the_file_and_the_element(tmp_path: Path) -> None:
    bad = tmp_path / "yard.yaml"
    bad.write_text(
        DEFAULT_YARD_FILE.read_text().replace(
            "gradient_permille: 18.0", "gradient_permille: 0.018"
        )
    )
    with pytest.raises(InputError) as err:
        PredictorConfig.from_parameters({**defaults(), "yard.file": str(bad)})
    assert "yard.file" in err.value.field and "hump.gradient_permille" in err.value.field
    assert err.value.value == 0.018 and err.value.unit == "permille"
    with pytest.raises(InputError, match=r"yard\.file"):
        PredictorConfig.from_parameters({**defaults(), "yard.file": str(tmp_path / "none.yaml")})


def test_status_bits_equal_the_message_constants() -> None:
    for flag in Status:
        name = "STATUS_OK" if flag is Status.OK else flag.name
        assert getattr(SpeedEnvelope, name) == flag.value, name


@pytest.mark.parametrize(
    ("name", "value", "fragment"),
    [
        ("ensemble.samples", 10.5, "an integer"),
        ("ensemble.samples", True, "an integer"),
        ("wind.window_s", "60", "finite number"),
        ("wind.window_s", -1.0, "[1, 3600] s"),
        ("calibration.summer.empty_resistance_mean_permille", 0.0019, "given as a ratio"),
        ("calibration.seasons", "winter", "a list of strings"),
        ("calibration.seasons", ["sum\x00mer"], "without NUL characters"),
        ("calibration.summer.calibration_id", "cal\x00b", "without NUL characters"),
        ("autostart", 1, "true or false"),
    ],
)
def test_check_value_names_field_value_and_unit(name: str, value: object, fragment: str) -> None:
    with pytest.raises(InputError) as info:
        spec = parameter_table()[name]
        check_value(spec, value)
        PredictorConfig.from_parameters({**parameters_from_file(CONFIG), name: value})
    assert name in str(info.value) and fragment in str(info.value)


def test_updates_are_validated_as_a_whole() -> None:
    config = PredictorConfig.from_parameters(
        {**parameters_from_file(CONFIG), "calibration.locked": False}
    )
    with pytest.raises(InputError, match="monsoon"):
        config.updated({"ensemble.samples": 500, "calibration.active_season": "monsoon"})
    assert config.ensemble.samples == 10_000  # unchanged
    with pytest.raises(InputError, match="read-only"):
        config.updated({"yard.file": "other.yaml"})
    with pytest.raises(InputError, match="declared parameter"):
        config.updated({"no.such.parameter": 1})
    with pytest.raises(InputError, match="one exit speed per braking position"):
        config.updated({"decision.retarder_exit_speeds_mps": [3.0, 2.0]})
    new = config.updated({"calibration.active_season": "winter", "ensemble.samples": 500})
    assert new.calibration.active.season == "winter" and new.ensemble.samples == 500


def test_the_example_season_file_loads() -> None:
    from hump_predictor.params.season import load_season_file

    season = load_season_file(CONFIG.parent / "season_example.yaml")
    assert season.season == "winter" and season.calibration_id == "example-winter"
    assert (season.empty.mean, season.loaded.std) == (2.6, 0.5)


def _distinct_values() -> dict[str, object]:
    """Every scalar parameter away from its default, each to a value of its own."""
    values: dict[str, object] = {
        "autostart": False,
        "update.enabled": False,
        "calibration.locked": False,
        "calibration.active_season": "winter",
        "calibration.file": "",
    }
    scalars = [
        s
        for s in parameter_table(()).values()
        if s.kind in (Kind.FLOAT, Kind.INT) and s.low is not None and s.high is not None
    ]
    for i, spec in enumerate(scalars):
        value = spec.low + (0.3 + 0.01 * i) * (spec.high - spec.low)
        values[spec.name] = round(value) if spec.kind is Kind.INT else value
    return values


def _derived(config: PredictorConfig) -> dict[str, object]:
    """The parameters the typed configuration holds in another form, read back from it."""
    dec, wind = config.decision, config.wind
    out: dict[str, object] = {
        "yard.file": "" if config.yard == Yard.from_file(DEFAULT_YARD_FILE) else "?",
        "wind.fallback_mean_mps": wind.fallback.mu,
        "wind.fallback_sigma_mps": wind.fallback.sigma,
        "wind.fallback_limit_mps": wind.fallback.high,
        "decision.retarder_exit_speeds_mps": list(dec.retarder_exit_speeds_mps.values()),
        "decision.retarder_min_exit_speed_mps": list(dec.retarder_min_exit_speed_mps.values()),
        "decision.retarder_max_exit_speed_mps": list(dec.retarder_max_exit_speed_mps.values()),
        "decision.retarder_energy_capacity_j": list(dec.retarder_energy_capacity_j.values()),
        "decision.retarder_control_sigma_mps": list(dec.retarder_control_sigma_mps.values()),
        "calibration.seasons": list(config.calibration.seasons),
    }
    for calibration in config.calibration.seasons.values():
        out.update(calibration.as_parameters())
    return out


def test_the_typed_configuration_holds_every_parameter_by_attribute() -> None:
    config = PredictorConfig.from_parameters({**defaults(), **_distinct_values()})
    derived = _derived(config)
    for name, value in config.values.items():
        *group, leaf = name.split(".")
        holder = getattr(config, group[0]) if group else config
        if name in derived:
            assert derived[name] == pytest.approx(value), name
        else:
            assert getattr(holder, leaf) == value, name  # the field is named after the key
    assert config.calibration.active.season == "winter" and not config.update.enabled


def test_lifecycle_without_external_control_needs_autostart() -> None:
    """lifecycle.external_control false refuses every change_state call: without autostart
    nothing could configure the node, so the configuration is refused, naming the field."""
    config = PredictorConfig.from_parameters({**defaults(), "lifecycle.external_control": False})
    assert config.lifecycle.external_control is False and config.autostart
    with pytest.raises(InputError) as err:
        PredictorConfig.from_parameters(
            {**defaults(), "lifecycle.external_control": False, "autostart": False}
        )
    assert err.value.field == "lifecycle.external_control"


def test_a_parameter_file_need_only_hold_what_it_changes(tmp_path: Path) -> None:
    """As for the node, which declares every parameter with its default: a file of one key
    gives the defaults and that key."""
    path = tmp_path / "one.yaml"
    path.write_text("hump_predictor:\n  ros__parameters:\n    ensemble:\n      samples: 123\n")
    values = parameters_from_file(path)
    assert values == {**defaults(), "ensemble.samples": 123}
    assert PredictorConfig.from_parameters(values).ensemble.samples == 123
