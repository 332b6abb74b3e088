"""``replay --offline --params`` reads ``calibration.file`` as the node does at start-up."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from helpers.command_line import cli
from helpers.params import DEFAULT_PARAMS
from hump_predictor.bags.replay import replay_offline

SAMPLES = 1000


def write_params(path: Path, overrides: dict[str, object]) -> Path:
    """The shipped parameter file with dotted ``overrides``: the bag is not signed."""
    data = yaml.safe_load(DEFAULT_PARAMS.read_text())
    for name, value in overrides.items():
        node = data["hump_predictor"]["ros__parameters"]
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short recorded summer day, written by this build."""
    out = tmp_path_factory.mktemp("day") / "bag"
    made = cli("synth", str(out), "--duration-s", "300", "--seasons", "summer", "--seed", "3")
    assert made.returncode == 0, made.stderr
    return out


def _season_file(path: Path, std: object) -> Path:
    path.write_text(
        yaml.safe_dump(
            {
                "season": "summer",
                "calibration_id": "fitted-summer-replay",
                "empty": {"resistance_mean_permille": 2.2, "resistance_std_permille": std},
                "loaded": {"resistance_mean_permille": 1.5, "resistance_std_permille": 0.3},
            }
        )
    )
    return path


def test_envelopes_carry_the_files_calibration_id(bag: Path, tmp_path: Path) -> None:
    plain = write_params(tmp_path / "plain.yaml", {"ensemble.samples": SAMPLES})
    season = _season_file(tmp_path / "season.yaml", 0.4)
    params = write_params(
        tmp_path / "params.yaml",
        {"ensemble.samples": SAMPLES, "calibration.file": str(season)},
    )
    before = replay_offline(bag, plain)
    after = replay_offline(bag, params)
    assert {e.calibration_id for _, e in before.envelopes} == {"default-summer"}
    assert {e.calibration_id for _, e in after.envelopes} == {"fitted-summer-replay"}
    assert len(after.release_envelopes) == len(before.release_envelopes) > 0
    # the file's priors are the ones predicted with: another resistance, other speeds
    assert any(
        (a.speed_mps != b.speed_mps).any()
        for a, b in zip(after.release_envelopes, before.release_envelopes, strict=True)
    )


def test_a_bad_file_ends_the_command_with_exit_2(bag: Path, tmp_path: Path) -> None:
    season = _season_file(tmp_path / "season.yaml", -1.0)
    params = write_params(tmp_path / "params.yaml", {"calibration.file": str(season)})
    result = cli("replay", str(bag), "--offline", "--params", str(params))
    assert result.returncode == 2
    assert "calibration.file" in result.stderr and "empty_resistance_std" in result.stderr
    assert "Traceback" not in result.stderr
