"""The yard as a route tree: validation of a yard file as a whole, routes, curves, parting."""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Any

import pytest
import yaml

from hump_predictor.checks import InputError
from hump_predictor.physics.profile import default_yard
from hump_predictor.physics.yard import (
    BrakingPosition,
    PointKind,
    Yard,
    curve_resistance_permille,
)

YARDS = resources.files("hump_predictor.physics") / "yards"


def _raw(name: str = "default") -> dict[str, Any]:
    data = yaml.safe_load((YARDS / f"{name}.yaml").read_text())
    assert isinstance(data, dict)
    return data["yard"]


def _section(data: dict[str, Any], name: str) -> dict[str, Any]:
    return next(s for s in data["sections"] if s["name"] == name)


def test_the_default_yard_is_a_medium_1520_mm_hump() -> None:
    yard = Yard.from_file(str(YARDS / "default.yaml"))
    assert len(yard.tracks) >= 8
    for track in yard.tracks:
        route = yard.route(track)
        assert len(route.switches) == 3  # three levels of switches
        positions = [r.position for r in route.retarders]
        assert positions == [BrakingPosition.MASTER, BrakingPosition.GROUP, BrakingPosition.TRACK]
        assert 400.0 <= route.length_m - route.clearance_m <= 1100.0  # several hundred metres
        # a speed detector ahead of every retarder, within 20 m
        for retarder in route.retarders:
            ahead = [
                p
                for p in route.points
                if p.kind is PointKind.DETECTOR and 0 < retarder.chainage_m - p.chainage_m <= 20.0
            ]
            assert ahead, f"no detector ahead of {retarder.name} on track {track}"
        # a rollability measurement section: two detectors between master and group retarders
        master, group = route.retarders[0].chainage_m, route.retarders[1].chainage_m
        between = [
            p
            for p in route.points
            if p.kind is PointKind.DETECTOR and master < p.chainage_m < group - 20.0
        ]
        assert len(between) >= 2
        assert between[-1].chainage_m - between[0].chainage_m >= 40.0


def test_the_single_route_is_a_one_track_yard() -> None:
    yard = Yard.from_file(str(YARDS / "single_route.yaml"))
    route = yard.route("1")
    assert route.profile(route.coupling_chainage_m(100.0, 0.0)) == default_yard()


def test_routes_share_their_common_sections_and_part_at_a_switch() -> None:
    yard = Yard.from_file(str(YARDS / "default.yaml"))
    one, two, eight = yard.route("1"), yard.route("2"), yard.route("8")
    assert one.sections[:4] == two.sections[:4] and one.sections[4] != two.sections[4]
    assert yard.parting_switch("1", "2") == one.switches[2] == two.switches[2]
    assert yard.parting_switch("1", "8") == one.switches[0]
    assert yard.parting_switch("1", "1") is None
    shared = one.point("switch_1").chainage_m
    assert shared == eight.point("switch_1").chainage_m


def test_curves_add_700_over_r_over_their_length() -> None:
    assert curve_resistance_permille(350.0) == pytest.approx(2.0)
    data = _raw()
    yard = Yard.from_mapping(data)
    route = yard.route("1")
    # the resistance integrated along the route, [permille m], from the file by hand
    expected = 0.0
    for name in route.sections:
        s = _section(data, name)
        expected += s.get("extra_resistance_permille", 0.0) * s["length_m"]
        expected += sum(700.0 / c["radius_m"] * c["length_m"] for c in s.get("curves", []))
    got = sum(p.extra_resistance_permille * p.length_m for p in route.pieces)
    assert got == pytest.approx(expected, rel=1e-12)
    assert sum(p.length_m for p in route.pieces) == pytest.approx(route.length_m)


def test_coupling_point_follows_the_free_length_within_the_track() -> None:
    route = Yard.from_mapping(_raw()).route("4")
    assert route.coupling_chainage_m(300.0, 10.0) == pytest.approx(route.clearance_m + 290.0)
    assert route.coupling_chainage_m(1e6, 10.0) == route.length_m  # an empty track
    last_fixed = route.points[-1].chainage_m
    assert route.coupling_chainage_m(0.0, 10.0) > last_fixed  # a full track
    profile = route.profile(route.coupling_chainage_m(300.0, 10.0))
    assert profile.chainage_names[-1] == "coupling_point"


def _broken(edit: Any) -> dict[str, Any]:
    data = copy.deepcopy(_raw())
    edit(data)
    return data


@pytest.mark.parametrize(
    ("edit", "field", "value", "unit"),
    [
        # a cycle: two sections that are each other's parent, hanging off nothing
        (
            lambda d: _section(d, "fan_a1").update(parent="entry_1"),
            "yard.sections",
            None,
            "-",
        ),
        (lambda d: _section(d, "bundle_b").update(parent="nowhere"), "parent", "nowhere", "-"),
        (lambda d: _section(d, "track_5").pop("track"), "track_5.track", None, "-"),
        (lambda d: _section(d, "fan_b2").update(length_m=-70.0), "length_m", -70.0, "m"),
        (
            lambda d: _section(d, "hump").update(gradient_permille=0.018),
            "gradient_permille",
            0.018,
            "permille",
        ),
        (lambda d: _section(d, "master_zone").pop("switch"), "master_zone.switch", None, "-"),
        (
            lambda d: _section(d, "track_2")["points"][0].update(at_m=5000.0),
            "track_radar_2.at_m",
            5000.0,
            "m",
        ),
        (
            lambda d: _section(d, "track_3")["points"][0].update(name="track_radar_2"),
            "track_radar_2",
            "track_radar_2",
            "-",
        ),
        (
            lambda d: _section(d, "bundle_a")["curves"][0].update(radius_m=20.0),
            "radius_m",
            20.0,
            "m",
        ),
    ],
)
def test_a_bad_yard_names_the_element_the_value_and_the_unit(
    edit: Any, field: str, value: object, unit: str
) -> None:
    with pytest.raises(InputError) as err:
        Yard.from_mapping(_broken(edit))
    assert field in err.value.field
    if value is not None:
        assert err.value.value == value
    assert err.value.unit == unit
    assert f"[{unit}]" in str(err.value)


def test_a_cycle_is_named_as_one() -> None:
    def cycle(d: dict[str, Any]) -> None:
        _section(d, "fan_a1").update(parent="entry_1")

    with pytest.raises(InputError, match="cycle") as err:
        Yard.from_mapping(_broken(cycle))
    assert set(err.value.value) >= {"fan_a1", "entry_1"}


def test_from_file_refuses_a_file_without_a_yard(tmp_path: Path) -> None:
    path = tmp_path / "y.yaml"
    path.write_text("sections: []\n")
    with pytest.raises(InputError, match="yard"):
        Yard.from_file(path)
    with pytest.raises(InputError, match="destination_track"):
        Yard.from_mapping(_raw()).route("99")


def test_a_route_is_compiled_once_and_is_the_yards_value() -> None:
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.physics.yard import Yard

    yard = PredictorConfig.from_parameters(defaults()).yard
    again = Yard(yard.name, yard.sections)  # the same yard, nothing compiled yet
    for track in yard.tracks:
        route = yard.route(track)
        assert yard.route(track) is route  # compiled once
        assert again.route(track) == route
    assert again == yard and hash(again) == hash(yard)  # the cache is no part of the value
    with pytest.raises(InputError, match="destination_track"):
        yard.route("no such track")
