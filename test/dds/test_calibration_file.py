"""``calibration.file`` in the node's parameter file: loaded at start-up, or the node refuses
to start (exit 2, one line naming the file and its fault); a locked node still refuses every
runtime change of the calibration."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
import yaml

from helpers.params import write_params
from helpers.processes import node_argv
from helpers.releases import release
from hump_predictor.interface import to_message
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES

SAMPLES = 1000


def _season_file(path: Path, season: str = "summer", std: object = 0.55) -> Path:
    path.write_text(
        yaml.safe_dump(
            {
                "season": season,
                "calibration_id": f"yard-2026-{season}-fitted",
                "empty": {"resistance_mean_permille": 2.2, "resistance_std_permille": std},
                "loaded": {"resistance_mean_permille": 1.4, "resistance_std_permille": 0.3},
            }
        )
    )
    return path


def test_a_locked_node_starts_with_the_file_and_refuses_changes(ros, tmp_path: Path) -> None:
    season = _season_file(tmp_path / "summer.yaml")
    other = _season_file(tmp_path / "other.yaml", std=0.8)
    params = write_params(
        tmp_path / "params.yaml",
        {"ensemble.samples": SAMPLES, "calibration.file": str(season)},  # locked by default
    )
    process = NodeProcess(params)
    client = YardClient()
    try:
        client.wait_for_node()
        values = client.parameters(
            [
                "calibration.locked",
                "calibration.summer.calibration_id",
                "calibration.summer.empty_resistance_mean_permille",
            ]
        )
        assert values == {
            "calibration.locked": True,
            "calibration.summer.calibration_id": "yard-2026-summer-fitted",
            "calibration.summer.empty_resistance_mean_permille": 2.2,
        }
        client.release_pub.publish(to_message(release(1, time.time()), MESSAGES))
        assert client.spin_until(lambda: len(client.envelopes) == 1)
        assert client.envelopes[0].calibration_id == "yard-2026-summer-fitted"
        for batch in (
            {"calibration.file": str(other)},
            {"calibration.summer.empty_resistance_std_permille": 0.8},
            {"calibration.active_season": "winter"},
        ):
            result = client.set_parameters(batch)
            assert not result.successful and "locked" in result.reason, batch
        name = "hump_predictor: calibration"
        assert client.spin_until(lambda: name in client.diagnostic_values())
        assert client.diagnostic_values()[name]["calibration_id"] == "yard-2026-summer-fitted"
    finally:
        client.close()
        code, output = process.stop()
    assert code == 0, output


@pytest.mark.parametrize(
    ("make", "fragment"),
    [
        (lambda d: d / "missing.yaml", "[file] rejected: expected a readable YAML file"),
        (
            lambda d: _season_file(d / "neg.yaml", std=-0.5),
            "calibration.summer.empty_resistance_std_permille = -0.5 [permille] rejected",
        ),
        (lambda d: _season_file(d / "odd.yaml", season="monsoon"), "the file is for 'monsoon'"),
    ],
    ids=["missing", "negative_std", "unknown_season"],
)
def test_a_bad_file_stops_the_node_with_exit_2(tmp_path: Path, make, fragment: str) -> None:
    path = make(tmp_path)
    params = write_params(tmp_path / "params.yaml", {"calibration.file": str(path)})
    out = subprocess.run(node_argv(params), capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith("hump_predictor_node: refusing to start: calibration.file")
    assert str(path) in lines[0] and fragment in lines[0]
