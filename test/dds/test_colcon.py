"""The README's colcon path, run for real: ``scripts/colcon_check.sh`` builds both packages with
colcon (from PyPI, on top of the Jazzy wheels) in a temporary workspace, starts
``hump_predictor_node`` from the install space and gets one envelope from it.

The commands the script runs between its ``# BEGIN README: <name>`` and ``# END README`` lines
are the README's (test/unit/test_colcon_readme.py checks that the README quotes them verbatim),
so the README cannot drift from what is tested here.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "colcon_check.sh"


def test_colcon_builds_both_packages_and_the_installed_node_answers(tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    run = subprocess.run(
        ["bash", str(SCRIPT), str(ws)],
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
    )
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    # both packages were built by colcon into the workspace's install space
    assert "Summary: 2 packages finished" in out, out
    for package in ("hump_predictor_msgs", "hump_predictor"):
        assert (ws / "install" / package / "share" / package / "package.xml").is_file(), package
    node = ws / "install" / "hump_predictor" / "lib" / "hump_predictor" / "hump_predictor_node"
    assert node.is_file() and os.access(node, os.X_OK)
    # the node that answered ran the install space's code, not the editable install in .venv
    where = re.search(r"hump_predictor from (\S+)", out)
    assert where is not None, out
    assert Path(where.group(1)).is_relative_to(ws / "install"), where.group(1)
    envelope = re.search(r"envelope colcon-1 to track 1: coupling speed P50 (\S+) m/s", out)
    assert envelope is not None, out
    assert float(envelope.group(1)) >= 0.0
