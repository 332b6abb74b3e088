"""``hump-predictor dashboard --bag DAY`` in Chromium: a recorded day plays, pauses and seeks.

The day is a synthetic bag of the yard's inputs (``hump-predictor synth``, fixed seed); the
dashboard replays it offline through the predictor first.  What the page shows after a seek
is checked against the bag itself: the cuts released up to that time.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from pages import Dashboard, open_page, screenshot

from helpers.params import write_params
from hump_predictor.bags.reader import read_bag
from hump_predictor.service.events import Release


@pytest.fixture(scope="module")
def day(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("bag")
    bag = folder / "day"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "hump_predictor.cli.main",
            "synth",
            str(bag),
            "--duration-s",
            "300",
            "--release-interval-s",
            "30",
            "--seed",
            "3",
        ],
        check=True,
        capture_output=True,
    )
    # the synthetic day is unsigned: its replay takes it in the explicit unauthenticated mode
    params = write_params(
        folder / "params.yaml",
        {"ensemble.samples": 2000, "security.require_authentication": False},
    )
    return bag, params


def released_by(bag: Path, position_s: float) -> set[str]:
    """The cuts of the bag released up to ``position_s`` [s after its first message]."""
    records = read_bag(bag)
    t0 = records[0][1]
    return {
        v.cut_id for _, t, v in records if isinstance(v, Release) and (t - t0) * 1e-9 <= position_s
    }


def player(page: Any) -> dict[str, Any]:
    return page.evaluate("() => humpDashboard.state.player")


def cut_ids(page: Any) -> set[str]:
    return set(page.evaluate("() => [...humpDashboard.state.cuts.keys()]"))


def seek(page: Any, position_s: int) -> None:
    snapshots = page.evaluate("() => humpDashboard.state.snapshots")
    page.evaluate(
        "(v) => { const s = document.getElementById('seek'); s.value = String(v);"
        " s.dispatchEvent(new Event('change')); }",
        position_s,
    )
    page.wait_for_function(f"() => humpDashboard.state.snapshots > {snapshots}")


def test_the_bag_mode_plays_pauses_and_seeks(day: tuple[Path, Path], browser: Any) -> None:
    bag, params = day
    dashboard = Dashboard("--bag", str(bag), "--params", str(params), "--rate", "10")
    try:
        page = open_page(browser, dashboard.url)
        assert page.inner_text("#mode") == "recorded day"
        assert "unsigned ones accepted" in page.inner_text("#verification")
        assert page.is_visible("#player")
        start = player(page)
        assert (start["playing"], start["position_s"]) == (False, 0.0)
        assert cut_ids(page) == released_by(bag, 0.0)
        # play: the clock runs at 10x and the cuts of the day come in
        page.click("#play")
        page.wait_for_function("() => humpDashboard.state.player.position_s >= 40", timeout=30_000)
        # pause: the clock stops, and stays stopped
        page.click("#play")
        page.wait_for_function("() => humpDashboard.state.player.playing === false")
        paused = player(page)["position_s"]
        time.sleep(1.0)
        assert player(page)["position_s"] == paused
        assert page.inner_text("#play") == "play"
        assert cut_ids(page) == released_by(bag, paused)
        # seek forward, then back: the page shows the day as it was at that time
        seek(page, 200)
        assert player(page)["position_s"] == 200.0
        assert cut_ids(page) == released_by(bag, 200.0)
        assert len(released_by(bag, 200.0)) > len(released_by(bag, paused))
        screenshot(page, "bag_mode")
        seek(page, 30)
        assert player(page)["position_s"] == 30.0
        assert cut_ids(page) == released_by(bag, 30.0)
        # the rate control
        page.select_option("#rate", "30")
        page.wait_for_function("() => humpDashboard.state.player.rate === 30")
        assert page.errors == []
        page.close()
    finally:
        assert dashboard.stop() == 0, dashboard.output()
