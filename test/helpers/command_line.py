"""The command-line tool as a user runs it: a subprocess of this interpreter."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def cli_argv(*args: str) -> list[str]:
    """The command line of ``hump-predictor ARGS``, run with this interpreter."""
    return [sys.executable, "-m", "hump_predictor.cli.main", *args]


def cli(*args: str, timeout_s: float = 300.0) -> subprocess.CompletedProcess[str]:
    """Run ``hump-predictor ARGS`` from the repository root, its output captured as text."""
    return subprocess.run(
        cli_argv(*args), capture_output=True, text=True, timeout=timeout_s, cwd=ROOT
    )
