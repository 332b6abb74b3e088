"""200 cuts in the table and a steady stream of releases: the page keeps up, and the CPU time
of each update is measured in the browser.

The yard side is this process: it publishes releases and their envelopes (computed once per
track by the predictor, then given new cut ids) straight to the dashboard, which runs
unverified here (``--trusted-keys ""``); no node is needed for a display's load.  Releases come
every 1 s, six times the issue's 10 a minute (the harder case).  The figures are printed, the
10-cut table side by side with the 200-cut one, measured in the same run; the assertions are on
what the page shows, not on times.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
import pytest
from pages import Dashboard, open_page

from helpers.releases import release
from hump_predictor.interface import to_message
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import Envelope
from hump_predictor.service.predictor import Predictor

TABLE = 200  # cuts in the table
UPDATES = 10  # releases measured per phase
PERIOD_S = 1.0  # between measured releases [s]
TRACKS = ("1", "2", "3", "4", "5", "6", "7", "8")


def track_envelopes() -> dict[str, Envelope]:
    """One envelope per track of the default yard (500 samples), from the predictor."""
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 500})
    now = time.time()
    predictor = Predictor(config, now)
    out = {}
    for i, track in enumerate(TRACKS):
        outcome = predictor.on_release(release(i + 1, now, destination_track=track), now)
        assert outcome.envelope is not None, outcome.rejected
        out[track] = outcome.envelope
    return out


class Feeder:
    """Publishes cut L<i>: its release, then its envelope."""

    def __init__(self, client: Any, envelopes: dict[str, Envelope]) -> None:
        self.client, self.envelopes, self.count = client, envelopes, 0
        self.sent_s: dict[str, float] = {}  # cut id -> when its envelope was published
        from hump_predictor_msgs.msg import SpeedEnvelope

        from hump_predictor.ros.qos import PROFILES

        self.env_pub = client.node.create_publisher(
            SpeedEnvelope, "envelope", PROFILES["envelope"]
        )

    def cut(self) -> str:
        self.count += 1
        i, now = self.count, time.time()
        track = TRACKS[i % len(TRACKS)]
        cut_id = f"L{i}"
        r = release(i, now, cut_id=cut_id, destination_track=track, mass_kg=40_000.0 + 100 * i)
        self.client.release_pub.publish(to_message(r, MESSAGES))
        msg = to_message(
            dataclasses.replace(self.envelopes[track], cut_id=cut_id, stamp_s=now), MESSAGES
        )
        self.sent_s[cut_id] = time.time()
        self.env_pub.publish(msg)
        return cut_id


def task_s(cdp: Any) -> float:
    """The renderer main thread's task time so far [s] (Chrome's TaskDuration)."""
    metrics = cdp.send("Performance.getMetrics")["metrics"]
    return float(next(m["value"] for m in metrics if m["name"] == "TaskDuration"))


def measured(page: Any, cdp: Any, feeder: Feeder) -> dict[str, float]:
    """Publish UPDATES cuts, PERIOD_S apart; returns, per release [ms]: the page's own work
    on it (``work``: handling its patches and redrawing the table, the focus panel and the
    chart), the longest single redraw (``max_render``), and the main thread's task time
    (``task``: everything the renderer did meanwhile, the yard drawing's timer included)."""
    start = page.evaluate("() => humpDashboard.state.perf.length")
    before = task_s(cdp)
    cuts = []
    for _ in range(UPDATES):
        cut_id = feeder.cut()
        cuts.append(cut_id)
        page.wait_for_function(
            f"() => {{ const c = humpDashboard.state.cuts.get('{cut_id}');"
            " return c && c.envelope && c.mass_kg !== null; }",
            timeout=10_000,
        )
        time.sleep(PERIOD_S)
    task = (task_s(cdp) - before) / UPDATES * 1000
    perf = page.evaluate(f"() => humpDashboard.state.perf.slice({start})")
    renders = [p["ms"] for p in perf if p["type"] == "render"]
    assert renders, "no redraw was timed"
    seen_ms = page.evaluate("(ids) => ids.map((id) => humpDashboard.state.seen[id])", cuts)
    # envelope published -> in the page's state: DDS, the dashboard, the WebSocket, the page
    push = [seen / 1000.0 - feeder.sent_s[c] for c, seen in zip(cuts, seen_ms, strict=True)]
    return {
        "push_p50": float(np.median(push)) * 1000,
        "push_max": max(push) * 1000,
        "work": sum(p["ms"] for p in perf) / UPDATES,
        "max_render": max(renders),
        "task": task,
    }


@pytest.fixture(scope="module")
def feed(ros: None) -> Any:
    from hump_predictor.ros.client import YardClient

    client = YardClient("browser_load", signing_key="", trusted_keys="")
    dashboard = Dashboard("--trusted-keys", "")
    try:
        assert client.spin_until(lambda: client.release_pub.get_subscription_count() >= 1, 30)
        feeder = Feeder(client, track_envelopes())
        assert client.spin_until(lambda: feeder.env_pub.get_subscription_count() >= 1, 30)
        yield dashboard, feeder
    finally:
        dashboard.stop()
        client.close()


def test_200_cuts_and_a_release_a_second_stay_responsive(feed: Any, browser: Any) -> None:
    dashboard, feeder = feed
    page = open_page(browser, dashboard.url)
    cdp = page.context.new_cdp_session(page)
    cdp.send("Performance.enable")
    small = measured(page, cdp, feeder)  # the reference: up to 10 cuts
    while feeder.count < TABLE:  # fill the table, in bursts the envelope queue holds
        for _ in range(25):
            feeder.cut()
        page.wait_for_function(
            f"() => humpDashboard.state.cuts.size >= {feeder.count}", timeout=20_000
        )
    big = measured(page, cdp, feeder)
    rows = page.locator("#cuts tbody tr").count()
    print(f"\nCPU time per release in the page [ms], {UPDATES} releases {PERIOD_S:g} s apart:")
    for n, m in ((UPDATES, small), (rows, big)):
        print(
            f"  {n:>3} cuts in the table: page work {m['work']:.2f} (longest redraw "
            f"{m['max_render']:.2f}); main-thread task time {m['task']:.2f}; envelope "
            f"published -> in the page {m['push_p50']:.0f} (P50), {m['push_max']:.0f} (max)"
        )
    assert rows == TABLE + 2 * UPDATES
    # still usable: sorting by the coupling P50 and filtering act on all rows
    page.click('#cuts th[data-key="p50"]')
    p50 = [float(t) for t in page.locator('#cuts td[data-col="p50"]').all_inner_texts()]
    assert p50 == sorted(p50) and len(p50) == rows
    page.fill("#filter", "L20")
    shown = page.locator('#cuts td[data-col="cut_id"]').all_inner_texts()
    assert sorted(shown) == sorted(["L20", *(f"L20{k}" for k in range(10))])
    assert page.errors == []
    page.close()
