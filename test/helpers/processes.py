"""The node as a subprocess of the tests: its command line, and stopping it (or any
subprocess a test started), whatever state it is in."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM, timeout_s: float = 10.0) -> int:
    """Signal ``proc`` if it still runs, wait ``timeout_s`` [s], then kill it (its whole
    process group if it leads one); returns its exit code."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        if os.getpgid(proc.pid) == proc.pid:
            os.killpg(proc.pid, signal.SIGKILL)
        else:
            proc.kill()
        proc.wait(timeout=timeout_s)
    return proc.returncode


def node_argv(params: Path, *ros_args: str) -> list[str]:
    """The command line of hump_predictor_node with this interpreter, on a parameter file,
    with further ``--ros-args`` arguments (``--enclave /yard/node``, ...)."""
    return [
        sys.executable,
        "-m",
        "hump_predictor.ros.node",
        "--ros-args",
        "--params-file",
        str(params),
        *ros_args,
    ]
