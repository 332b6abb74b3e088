"""The ``hump-predictor`` command line, run as a user runs it (a subprocess)."""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path

import pytest
import yaml

from helpers.command_line import cli
from hump_predictor.paper import published as paper
from hump_predictor.params.config import DEFAULT_YARD_FILE, PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.profile import default_yard
from hump_predictor.physics.yard import Route, Yard

NODE = PredictorConfig.from_parameters(defaults())  # the node's defaults, which the CLI uses


def default_route(track: str) -> Route:
    return Yard.from_file(DEFAULT_YARD_FILE).route(track)


def test_reproduce_json_has_the_published_keys_and_values() -> None:
    out = cli("reproduce", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data["verification"]) >= {"analytic_mps", "numeric_mps", "relative_difference"}
    assert len(data["table2"]) == 6
    row_keys = {
        "loading",
        "mass_kg",
        "wind_mps",
        "ideal_mps",
        "constant_mps",
        "relative_wind_mps",
        "time_s",
        "energy_J",
    }
    for row in data["table2"]:
        assert row_keys <= set(row)
        expected = paper.TABLE2[(row["loading"], row["mass_kg"], row["wind_mps"])][2]
        assert abs(row["relative_wind_mps"] - expected) <= 0.002
    assert set(data["factorial"]) == {
        "wind",
        "grade",
        "resistance",
        "mass",
        "grade:resistance",
        "grade:wind",
        "grade:mass",
        "resistance:wind",
        "resistance:mass",
        "wind:mass",
    }


def test_reproduce_text_shows_ours_paper_and_difference() -> None:
    out = cli("reproduce")
    assert out.returncode == 0, out.stderr
    assert "4.179444  4.179444 +0.000000" in out.stdout
    assert "wind:mass" in out.stdout and "-0.4030" in out.stdout


def test_simulate_json_baseline() -> None:
    out = cli("simulate", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {
        "end_speed_mps",
        "time_s",
        "energy_J",
        "arrived",
        "stop_chainage_m",
        "chainages",
    }
    assert data["end_speed_mps"] == pytest.approx(4.1667, abs=1e-4)
    assert data["arrived"] is True and data["stop_chainage_m"] is None
    assert data["chainages"][0]["name"] == "end"


def test_simulate_flags_convert_units_once() -> None:
    out = cli("simulate", "--json", "--mass-t", "24", "--wind-mps", "-12", "--model", "wind")
    assert json.loads(out.stdout)["end_speed_mps"] == pytest.approx(3.277, abs=0.002)
    ideal = cli("simulate", "--json", "--model", "ideal", "--method", "paper")
    assert json.loads(ideal.stdout)["end_speed_mps"] == pytest.approx(4.630, abs=0.002)


def test_simulate_profile_file_and_history(tmp_path: Path) -> None:
    profile = tmp_path / "yard.yaml"
    profile.write_text(yaml.safe_dump(default_yard().to_mapping()))
    history = tmp_path / "h.csv"
    out = cli("simulate", "--json", "--profile", str(profile), "--history", str(history))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert [c["name"] for c in data["chainages"]] == list(default_yard().chainage_names)
    rows = list(csv.DictReader(history.open()))
    last = default_yard().chainage_m[-1]
    assert rows[0]["chainage_m"] == "0" and float(rows[-1]["chainage_m"]) == pytest.approx(last)
    speeds = [float(r["speed_mps"]) for r in rows]
    assert speeds[0] == pytest.approx(0.5) and max(speeds) > 4.0


def test_simulate_stall_is_reported_not_raised(tmp_path: Path) -> None:
    profile = tmp_path / "counter.yaml"
    profile.write_text(
        yaml.safe_dump(
            {
                "section_length_m": [60, 200],
                "section_gradient_permille": [18, -10],
                "chainage_name": ["a", "b"],
                "chainage_m": [60, 260],
            }
        )
    )
    out = cli("simulate", "--profile", str(profile))
    assert out.returncode == 0, out.stderr
    assert "STALL: the cut stops at" in out.stdout and "not reached" in out.stdout


def test_simulate_on_a_yard_route_reports_its_points_coupling_point_and_caps() -> None:
    route = default_route("4")
    margin_m = NODE.track.safety_margin_m
    out = cli(
        "simulate",
        "--json",
        "--track",
        "4",
        "--free-length-m",
        "100",
        "--resistance-permille",
        "1.3",
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    coupling_m = route.clearance_m + 100.0 - margin_m
    assert data["route"]["coupling_chainage_m"] == pytest.approx(coupling_m)
    assert data["route"]["track"] == "4" and data["route"]["free_length_m"] == 100.0
    exits = NODE.decision.retarder_exit_speeds_mps
    assert data["route"]["retarder_exit_speeds_mps"] == {
        r.name: exits[r.position] for r in route.retarders if r.position is not None
    }
    names = [c["name"] for c in data["chainages"]]
    assert names == [p.name for p in route.points] + ["coupling_point"]
    assert data["chainages"][-1]["chainage_m"] == pytest.approx(coupling_m)
    assert data["arrived"] is True
    # after the track retarder the track only slows the cut (f_eq above the gradient)
    last = route.retarders[-1]
    assert last.position is not None
    assert data["end_speed_mps"] < exits[last.position]


def test_simulate_on_a_yard_equals_its_plain_profile_until_a_retarder_brakes(
    tmp_path: Path,
) -> None:
    route = default_route("4")
    plain = tmp_path / "route_4.yaml"
    coupling_m = route.coupling_chainage_m(100.0, NODE.track.safety_margin_m)
    plain.write_text(yaml.safe_dump(route.profile(coupling_m).to_mapping()))
    common = ("simulate", "--json", "--resistance-permille", "1.3")
    on_yard = json.loads(cli(*common, "--track", "4", "--free-length-m", "100").stdout)
    free = json.loads(cli(*common, "--profile", str(plain)).stdout)
    yard_mps = {c["name"]: c["speed_mps"] for c in on_yard["chainages"]}
    free_mps = {c["name"]: c["speed_mps"] for c in free["chainages"]}
    assert list(yard_mps) == list(free_mps)
    names = list(yard_mps)
    master = route.retarders[0]
    first = names.index(master.name)
    for name in names[: first + 1]:  # the same pieces: the same run until a retarder acts
        assert yard_mps[name] == free_mps[name]
    assert master.position is not None
    assert yard_mps[master.name] > NODE.decision.retarder_exit_speeds_mps[master.position]
    after = names[first + 1]  # so the master retarder brakes this cut
    assert yard_mps[after] < free_mps[after]
    assert on_yard["end_speed_mps"] < free["end_speed_mps"]


def test_simulate_yard_defaults_to_its_first_track_and_the_unknown_fill_share() -> None:
    route = default_route(Yard.from_file(DEFAULT_YARD_FILE).tracks[0])
    out = cli("simulate", "--json", "--yard", str(DEFAULT_YARD_FILE))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)["route"]
    free_m = NODE.track.unknown_free_share * (route.length_m - route.clearance_m)
    assert data["track"] == route.track
    assert data["free_length_m"] == pytest.approx(free_m)
    assert data["coupling_chainage_m"] == pytest.approx(
        route.coupling_chainage_m(free_m, NODE.track.safety_margin_m)
    )


def test_mc_on_a_yard_route_gives_the_route_envelope() -> None:
    route = default_route("6")
    out = cli("mc", "--json", "--track", "6", "--free-length-m", "200", "--samples", "400")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["route"]["track"] == "6"
    names = [c["name"] for c in data["chainages"]]
    assert names == [p.name for p in route.points] + ["coupling_point"]
    arrive = [c["arrival_probability"] for c in data["chainages"]]
    assert all(a >= b for a, b in itertools.pairwise(arrive))
    plain = json.loads(cli("mc", "--json", "--samples", "400").stdout)
    assert "route" not in plain and [c["name"] for c in plain["chainages"]] == ["end"]


def test_bench_quick_times_the_longest_route_both_ways() -> None:
    out = cli("bench", "--quick", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"cases", "envelope_10000_single_route_ms", "peak_rss_mb_100000_samples"} <= set(data)
    route = data["route_envelope_10000"]
    yard = Yard.from_file(DEFAULT_YARD_FILE)
    assert route["route_length_m"] == max(yard.route(t).length_m for t in yard.tracks)
    assert route["chainages"] == len(yard.route(route["track"]).points) + 1
    assert route["max_p50_speed_difference_mps"] == 0.0  # the service adds no error
    assert route["service_ms"]["median"] > 0 and route["direct_ms"]["median"] > 0
    alone = route["envelope_alone_ms"]["median"]  # with advice beside the envelope alone
    assert alone > 0
    assert route["advice_ratio"] == pytest.approx(route["service_ms"]["median"] / alone)


@pytest.mark.parametrize("command", ["simulate", "mc"])
def test_a_bad_yard_file_exits_2_naming_the_element(command: str, tmp_path: Path) -> None:
    data = yaml.safe_load(DEFAULT_YARD_FILE.read_text())
    data["yard"]["sections"][1]["length_m"] = -80.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    out = cli(command, "--yard", str(bad))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    name = data["yard"]["sections"][1]["name"]
    assert f"--yard {str(bad)!r}: section {name}.length_m = -80.0 [m]" in out.stderr


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--mass-t", "0.068"), "--mass-t = 0.068 [t]"),
        (("--gradient-permille", "0.018"), "looks like 18 permille"),
        (("--resistance-permille", "-1"), "resistance_permille = -1.0 [permille]"),
        (("--dt-s", "0", "--method", "paper"), "dt_s = 0.0 [s]"),
        (("--area-m2", "-2"), "frontal_area_m2 = -2.0 [m^2]"),
        (("--v0-mps", "nan"), "release_speed_mps = nan [m/s]"),
        (("--profile", "/nonexistent.yaml"), "--profile = '/nonexistent.yaml'"),
        (("--profile", "x.yaml", "--length-m", "50"), "either --profile"),
        (("--track", "9"), "--track = '9' [-] rejected: expected a track of yard default: ['1'"),
        (("--track", "1", "--free-length-m", "-1"), "--free-length-m = -1.0 [m]"),
        (("--track", "1", "--free-length-m", "inf"), "--free-length-m = inf [m]"),
        (("--track", "1", "--method", "paper"), "--method = 'paper' [-]"),
        (("--track", "1", "--profile", "x.yaml"), "either --profile or --yard/--track"),
        (("--track", "1", "--gradient-permille", "18"), "--gradient-permille = 18.0 [permille]"),
        (("--yard", "/nonexistent.yaml"), "--yard = '/nonexistent.yaml' [file]"),
    ],
)
def test_bad_input_exits_2_with_a_clear_message(args: tuple, fragment: str) -> None:
    out = cli("simulate", *args)
    assert out.returncode == 2
    assert fragment in out.stderr
    assert "Traceback" not in out.stderr


def test_figures_are_written_as_png(tmp_path: Path) -> None:
    out = cli("figures", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    paths = [Path(p) for p in out.stdout.split()]
    assert {p.name for p in paths} >= {
        "fig4_model_levels.png",
        "fig5_speed_distance.png",
        "fig6_speed_time.png",
        "fig7_factorial_effects.png",
        "fig8_response_surface.png",
        "fig9_monte_carlo_histogram.png",
        "fig9b_rank_correlations.png",
    }
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


def test_calibrate_writes_a_season_file_the_node_accepts(tmp_path: Path) -> None:
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.params.season import load_season_file

    bag = tmp_path / "days"
    out = cli(
        "synth",
        str(bag),
        "--days",
        "2",
        "--seasons",
        "summer",
        "--duration-s",
        "2400",
        "--seed",
        "4",
        "--release-interval-s",
        "45",
    )
    assert out.returncode == 0, out.stderr
    assert "occupancy reports" in out.stdout
    result = tmp_path / "calibration"
    out = cli(
        "calibrate",
        str(bag),
        "--season",
        "summer",
        "--seed",
        "1",
        "--out",
        str(result),
        "--champion",
        str(Path(__file__).parents[2] / "config" / "season_example.yaml"),
    )
    assert out.returncode == 0, out.stderr
    assert "kept blind" in out.stdout and "champion/challenger:" in out.stdout
    assert " by route group" in out.stdout and "group_retarder_b" in out.stdout
    assert "Survey check per route" in out.stdout and "track 8" in out.stdout
    season = load_season_file(result / "season_summer.yaml")
    assert season.calibration_id == "calibrated-summer"
    assert abs(season.loaded.mean - 1.3) < 0.2 and abs(season.empty.mean - 1.9) < 0.2
    config = PredictorConfig.from_parameters({**defaults(), "calibration.locked": False})
    assert config.updated(season.as_parameters()).calibration.seasons["summer"] == season
    rows = list(csv.DictReader((result / "validation.csv").open()))
    assert rows and {"measured_mps", "predicted_p50_mps", "wind_class"} <= set(rows[0])
    assert {r["route_group"] for r in rows} == {"group_retarder_a", "group_retarder_b"}
    for name in ("validation_measured_vs_predicted.png", "validation_residuals.png"):
        assert (result / name).read_bytes()[:4] == b"\x89PNG"


def test_calibrate_rejects_a_bag_without_measurements(tmp_path: Path) -> None:
    out = cli("calibrate", str(tmp_path / "missing"), "--out", str(tmp_path / "o"))
    assert out.returncode == 2 and "Traceback" not in out.stderr


def test_synth_refuses_a_bad_yard_file_naming_the_flag(tmp_path: Path) -> None:
    bad = tmp_path / "yard.yaml"
    bad.write_text(
        "yard:\n  sections:\n  - {name: a, parent: null, length_m: 60, gradient_permille: 0.018,"
        " track: '1'}\n"
    )
    out = cli("synth", str(tmp_path / "bag"), "--yard", str(bad))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "--yard" in out.stderr and "gradient_permille" in out.stderr
    assert not (tmp_path / "bag").exists()
