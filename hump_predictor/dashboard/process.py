"""``hump-predictor dashboard`` as a child process, for ``make demo`` and the tests.

:class:`DashboardProcess` starts the live dashboard with this interpreter, waits until it
serves its page, and stops it with SIGTERM (the dashboard exits 0 on it).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Sequence

from hump_predictor.dashboard.server import check_bind


class DashboardProcess:
    """The dashboard in its own process.

    Parameters
    ----------
    port : int
        TCP port of the page [-].
    bind : str
        Bind address (default loopback).
    args : sequence of str
        Further ``hump-predictor dashboard`` arguments (``--trusted-keys FILE``,
        ``--bag DAY``, ...).
    timeout_s : float
        How long to wait for the page [s].

    Raises
    ------
    InputError
        A port outside 1..65535 or an empty bind address.
    RuntimeError
        The process exited, or did not serve its page within ``timeout_s``; the message
        holds its output.
    """

    def __init__(
        self,
        port: int,
        bind: str = "127.0.0.1",
        args: Sequence[str] = (),
        timeout_s: float = 60.0,
    ) -> None:
        check_bind(bind, port)
        shown = f"[{bind}]" if ":" in bind else bind
        self.url = f"http://{'127.0.0.1' if bind == '0.0.0.0' else shown}:{port}/"
        self._log = tempfile.TemporaryFile(mode="w+")
        command = [sys.executable, "-m", "hump_predictor.cli.main", "dashboard"]
        self.proc = subprocess.Popen(
            [*command, "--bind", bind, "--port", str(port), *args],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            text=True,
        )
        deadline = time.monotonic() + timeout_s
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f"dashboard exited {self.proc.returncode}:\n{self.output()}")
            try:
                with urllib.request.urlopen(self.url + "api/snapshot", timeout=1.0) as reply:
                    if reply.status == 200:
                        return
            except (OSError, urllib.error.URLError):
                pass
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"dashboard did not serve {self.url} within {timeout_s} s")
            time.sleep(0.1)

    def output(self) -> str:
        """What the process printed so far."""
        self._log.seek(0)
        return self._log.read()

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM, then SIGKILL after ``timeout_s`` [s]; returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=timeout_s)
        return self.proc.returncode
