"""The ``hump-predictor`` command line, run as a user runs it (a subprocess)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from helpers.command_line import cli
from hump_predictor.paper import published as paper
from hump_predictor.physics.profile import default_yard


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
    season = load_season_file(result / "season_summer.yaml")
    assert season.calibration_id == "calibrated-summer"
    assert abs(season.loaded.mean - 1.3) < 0.2 and abs(season.empty.mean - 1.9) < 0.2
    config = PredictorConfig.from_parameters({**defaults(), "calibration.locked": False})
    assert config.updated(season.as_parameters()).calibration.seasons["summer"] == season
    rows = list(csv.DictReader((result / "validation.csv").open()))
    assert rows and {"measured_mps", "predicted_p50_mps", "wind_class"} <= set(rows[0])
    for name in ("validation_measured_vs_predicted.png", "validation_residuals.png"):
        assert (result / name).read_bytes()[:4] == b"\x89PNG"


def test_calibrate_rejects_a_bag_without_measurements(tmp_path: Path) -> None:
    out = cli("calibrate", str(tmp_path / "missing"), "--out", str(tmp_path / "o"))
    assert out.returncode == 2 and "Traceback" not in out.stderr
