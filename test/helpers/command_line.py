"""The command-line tool as a user runs it: ``hump-predictor ARGS`` from the repository root.

By default the command runs in this process (its ``main``, with stdout and stderr captured):
the import of numpy, scipy and the package is paid once per test session instead of once per
call.  ``fresh=True`` runs it as a subprocess of this interpreter, for the tests that need a
new interpreter (what a command imports, ROS commands that initialise rclpy).
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from pathlib import Path

from hump_predictor.cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def cli_argv(*args: str) -> list[str]:
    """The command line of ``hump-predictor ARGS``, run with this interpreter."""
    return [sys.executable, "-m", "hump_predictor.cli.main", *args]


def cli(
    *args: str, timeout_s: float = 300.0, fresh: bool = False
) -> subprocess.CompletedProcess[str]:
    """Run ``hump-predictor ARGS`` from the repository root, its output captured as text."""
    if fresh:
        return subprocess.run(
            cli_argv(*args), capture_output=True, text=True, timeout=timeout_s, cwd=ROOT
        )
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(ROOT), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exit_:  # argparse's usage errors
            code = exit_.code if isinstance(exit_.code, int) else 2
    return subprocess.CompletedProcess(cli_argv(*args), code, out.getvalue(), err.getvalue())
