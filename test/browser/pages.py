"""The dashboard as a subprocess of the tests, and pages on it in Chromium.

``HUMP_DASHBOARD_SCREENSHOTS=DIR`` makes :func:`screenshot` save a PNG of each main state into
DIR (``make screenshots``: docs/dashboard).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

from helpers.processes import stop

CHROMIUM = os.environ.get("HUMP_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--no-sandbox",  # root in a container: Chromium's sandbox needs user namespaces
    "--disable-gpu",
    "--disable-background-networking",  # nothing leaves the machine
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
"""Chromium's flags for the tests: headless, offline, no GPU."""
SCREENSHOTS = os.environ.get("HUMP_DASHBOARD_SCREENSHOTS", "")
VIEWPORT = {"width": 1920, "height": 1080}


def free_port() -> int:
    """A TCP port free on loopback now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Dashboard:
    """``hump-predictor dashboard ARGS`` as a subprocess, on a port of its own."""

    def __init__(self, *args: str, port: int | None = None) -> None:
        self.args = args
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.proc: subprocess.Popen[str] | None = None
        self._log = tempfile.TemporaryFile(mode="w+")
        self.start()

    def start(self, timeout_s: float = 120.0) -> None:
        """Start the process and wait until it serves its snapshot."""
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hump_predictor.cli.main",
                "dashboard",
                "--port",
                str(self.port),
                *self.args,
            ],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            text=True,
        )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"dashboard exited {self.proc.returncode}:\n{self.output()}")
            try:
                with urllib.request.urlopen(self.url + "api/snapshot", timeout=1.0) as r:
                    if r.status == 200:
                        return
            except OSError:
                time.sleep(0.1)
        raise AssertionError(f"dashboard did not serve within {timeout_s} s:\n{self.output()}")

    def stop(self) -> int:
        """Stop it with SIGTERM; returns its exit code."""
        assert self.proc is not None
        return stop(self.proc)

    def output(self) -> str:
        self._log.seek(0)
        return self._log.read()


def open_page(browser: Any, url: str, viewport: dict[str, int] | None = None) -> Any:
    """A new page on ``url``, once its first snapshot has been drawn."""
    page = browser.new_page(viewport=viewport or VIEWPORT)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.errors = errors
    page.goto(url)
    page.wait_for_function("() => window.humpDashboard && humpDashboard.state.snapshots > 0")
    return page


def screenshot(page: Any, name: str) -> None:
    """Save ``name``.png into $HUMP_DASHBOARD_SCREENSHOTS (when set)."""
    if SCREENSHOTS:
        Path(SCREENSHOTS).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(SCREENSHOTS) / f"{name}.png"), full_page=False)
