"""ruff over the whole repository (settings in ruff.toml: line length 99, py311)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_ruff_check():
    if importlib.util.find_spec("ruff") is None:
        # make setup always installs ruff; only a foreign environment may lack it.
        if Path(sys.prefix).resolve() == (ROOT / ".venv").resolve():
            pytest.fail("ruff is missing from .venv (requirements/dev.txt)")
        pytest.skip("ruff is not installed in this environment")
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise", "."],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, f"ruff check failed:\n{proc.stdout}\n{proc.stderr}"
