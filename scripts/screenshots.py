"""Regenerate the dashboard's screenshots under docs/dashboard/ (``make screenshots``).

Runs the browser tests (test/browser: the node, the yard client and the dashboard, driven in
Debian's Chromium) with ``HUMP_DASHBOARD_SCREENSHOTS`` set, so each main state of the page is
saved as a PNG while the tests check it; then checks that every expected PNG was written, at
the size of its viewport.  Exit status 0 only if the tests passed and every PNG is there.

    .venv/bin/python scripts/screenshots.py [OUT_DIR]
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "dashboard"
EXPECTED = {
    "live_1920x1080": (1920, 1080),  # a released cut in focus: envelope, advice, flags
    "cut_with_reading": (1920, 1080),  # a detector reading and the update after it
    "wind_stale": (1920, 1080),  # the wind panel at WARN
    "live_1280x720": (1280, 720),  # the same page on a small screen
    "bag_mode": (1920, 1080),  # a recorded day, paused after a seek
}
"""Screenshot name -> its size [px] (width, height)."""


def png_size(path: Path) -> tuple[int, int]:
    """Width and height of a PNG [px], from its IHDR chunk."""
    head = path.read_bytes()[:24]
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG")
    width, height = struct.unpack(">II", head[16:24])
    return int(width), int(height)


def main(argv: list[str]) -> int:
    out = Path(argv[0]).resolve() if argv else OUT
    out.mkdir(parents=True, exist_ok=True)
    for name in EXPECTED:  # a stale PNG must not pass for a new one
        (out / f"{name}.png").unlink(missing_ok=True)
    env = {
        **os.environ,
        "HUMP_DASHBOARD_SCREENSHOTS": str(out),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    tests = ["test/browser/test_live.py", "test/browser/test_bag_mode.py"]
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests],
        cwd=ROOT,
        env=env,
    )
    problems = [] if run.returncode == 0 else [f"the browser tests failed ({run.returncode})"]
    for name, size in EXPECTED.items():
        path = out / f"{name}.png"
        if not path.is_file():
            problems.append(f"{path} was not written")
        elif png_size(path) != size:
            problems.append(f"{path} is {png_size(path)} px, expected {size}")
        else:
            print(f"screenshots: {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    for problem in problems:
        print(f"screenshots: ERROR: {problem}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
