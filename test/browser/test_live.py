"""The live dashboard in Chromium: the node, the yard client and the dashboard, each in its own
process (the client in this one), over real DDS on loopback.

One node, one dashboard and one page serve the whole module; the tests run in file order and
each uses cuts of its own.
"""

from __future__ import annotations

import time
from decimal import ROUND_HALF_UP, Decimal
from typing import Any

import numpy as np
import pytest
from pages import Dashboard, open_page, screenshot

from helpers.params import write_params
from helpers.releases import release
from hump_predictor.dashboard.state import flag_words
from hump_predictor.interface import envelope_from_msg, to_message
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import Envelope
from hump_predictor.service.events import Measurement, WindSample

SAMPLES = 2000
VALIDATION = "hump_predictor: validation"  # the node's diagnostics status of its scores
TRACKS = "hump_predictor: tracks"
STALE_AFTER_S = 4.0  # the node's wind.stale_after_s here: the stale test waits this long


@pytest.fixture(scope="module")
def yard(ros: None, tmp_path_factory: pytest.TempPathFactory) -> Any:
    from hump_predictor.ros.client import NodeProcess, YardClient

    params = write_params(
        tmp_path_factory.mktemp("live") / "params.yaml",
        {"ensemble.samples": SAMPLES, "wind.stale_after_s": STALE_AFTER_S},
    )
    node = NodeProcess(params)
    client = YardClient("browser_yard")
    dashboard = None
    try:
        client.wait_for_node()
        dashboard = Dashboard()
        wait_for_dashboard(client)
        yield node, client, dashboard
    finally:
        if dashboard is not None:
            dashboard.stop()
        client.close()
        node.stop()


def wait_for_dashboard(client: Any, timeout_s: float = 30.0) -> None:
    """Until the dashboard's subscriptions have matched the client's publishers (the node's
    and the dashboard's: two each), so that no volatile message is sent before it listens."""
    pubs = (client.wind_pub, client.release_pub, client.measure_pub, client.occupancy_pub)
    assert client.spin_until(
        lambda: all(p.get_subscription_count() >= 2 for p in pubs), timeout_s
    ), "the dashboard's subscriptions did not match the yard client's publishers"


@pytest.fixture(scope="module")
def page(yard: Any, browser: Any) -> Any:
    _, _, dashboard = yard
    page = open_page(browser, dashboard.url)
    yield page
    assert page.errors == [], page.errors
    page.close()


def publish_wind(client: Any, count: int = 3) -> None:
    now = time.time()
    for i in range(count):
        sample = WindSample(now - (count - 1 - i) * 0.5, "anemometer_1", 3.0, 200.0, 4.5)
        client.wind_pub.publish(to_message(sample, MESSAGES))


def release_and_wait(client: Any, sequence: int, **fields: object) -> tuple[float, Envelope]:
    """Publish release ``sequence``; returns its publishing time [s since epoch] and the
    envelope the client got for it."""
    r = release(sequence, time.time(), **fields)
    sent = time.time()
    client.release_pub.publish(to_message(r, MESSAGES))
    assert client.spin_until(
        lambda: any(m.cut_id == r.cut_id for m in client.envelopes), timeout_s=30.0
    ), f"no envelope for {r.cut_id}"
    msg = next(m for m in client.envelopes if m.cut_id == r.cut_id)
    return sent, envelope_from_msg(msg)


def shown(value: float, digits: int) -> str:
    """``value`` as the page writes it (JavaScript's toFixed): rounded half away from zero,
    from its exact binary value (712.5 m shows as 713 m; Python's format would give 712)."""
    return str(Decimal(float(value)).quantize(Decimal(1).scaleb(-digits), ROUND_HALF_UP))


def cell(page: Any, cut_id: str, col: str) -> str:
    return page.inner_text(f'#cuts tr[data-cut="{cut_id}"] td[data-col="{col}"]')


def test_a_released_cut_appears_with_its_envelope(yard: Any, page: Any) -> None:
    """The release's envelope reaches the page; the latency is printed, not asserted (a
    shared machine's load decides it; the README gives the figures measured)."""
    _, client, _ = yard
    publish_wind(client)
    client.spin_for(0.3)
    sent, env = release_and_wait(client, 1, destination_track="3")
    page.wait_for_function("() => humpDashboard.state.seen['C1'] !== undefined", timeout=10_000)
    seen_ms = page.evaluate("() => humpDashboard.state.seen['C1']")
    latency_s = seen_ms / 1000.0 - sent
    print(f"\nrelease published -> its envelope shown in the page: {latency_s * 1000:.0f} ms")
    assert latency_s > 0.0  # shown after it was published: the page's clock is the host's
    page.wait_for_selector('#cuts tr[data-cut="C1"]')
    assert page.inner_text("#focus-cut") == "C1"  # the latest cut is in focus
    assert env.destination_track == "3"


def test_the_values_shown_equal_the_envelopes_to_the_digits_displayed(
    yard: Any, page: Any
) -> None:
    _, client, _ = yard
    _, env = release_and_wait(client, 2, destination_track="6", mass_kg=41_330.0)
    page.wait_for_selector('#cuts tr[data-cut="C2"]')
    page.wait_for_function("() => document.getElementById('focus-cut').textContent === 'C2'")
    j = len(env.chainage_name) - 1
    p05, p50, p95 = env.speed_mps[:, j]
    assert cell(page, "C2", "track") == "6"
    assert cell(page, "C2", "mass_t") == shown(41.33, 1)
    assert cell(page, "C2", "release_speed_mps") == shown(0.8, 2)
    assert cell(page, "C2", "p05") == shown(p05, 2)
    assert cell(page, "C2", "p50") == shown(p50, 2)
    assert cell(page, "C2", "p95") == shown(p95, 2)
    band = f"{shown(p05, 2)} / {shown(p50, 2)} / {shown(p95, 2)} m/s"
    assert page.inner_text("#f-coupling") == band
    assert page.inner_text("#f-coupling-m") == f"{shown(env.coupling_chainage_m, 0)} m"
    assert page.inner_text("#f-arrival") == shown(env.arrival_probability[j], 2)
    assert page.inner_text("#f-overspeed") == shown(env.coupling_overspeed_probability, 2)
    advice = env.advice
    for i, name in enumerate(advice.name):
        row = page.locator(f'#advice tr[data-retarder="{name}"] td')
        texts = row.all_inner_texts()
        assert texts[1] == shown(advice.chainage_m[i], 0)
        assert texts[3] == shown(advice.advice_mps[i], 2)
        if np.isfinite(advice.low_mps[i]):
            assert texts[2] == f"{shown(advice.low_mps[i], 2)} - {shown(advice.high_mps[i], 2)}"
        else:
            assert texts[2] == "none feasible"
    # the chart draws exactly the envelope's band and median along the route
    data = page.evaluate("() => humpDashboard.chartData()")
    assert data[0] == sorted(env.chainage_m.tolist())
    np.testing.assert_array_equal(data[1], env.speed_mps[0])
    np.testing.assert_array_equal(data[2], env.speed_mps[2])
    np.testing.assert_array_equal(data[3], env.speed_mps[1])
    # its flags in words, the season and calibration it was predicted with
    words = page.locator("#flags li").all_inner_texts()
    assert words == (flag_words(int(env.status)) or ["OK: no flag"])
    assert page.inner_text("#season") == env.season
    assert page.inner_text("#calibration-id") == env.calibration_id
    screenshot(page, "live_1920x1080")


def test_a_detector_reading_appears_on_the_cuts_chart(yard: Any, page: Any) -> None:
    _, client, _ = yard
    _, env = release_and_wait(client, 3, destination_track="2")
    k = env.chainage_name.index("group_radar_a")
    chainage, speed = float(env.chainage_m[k]), round(float(env.speed_mps[1, k]) + 0.12, 3)
    m = Measurement(time.time(), "C3", "group_radar_a", chainage, speed)
    client.measure_pub.publish(to_message(m, MESSAGES))
    page.wait_for_function(
        "() => { const c = humpDashboard.state.cuts.get('C3');"
        " return c && c.readings.length === 1 && c.update !== null; }",
        timeout=15_000,
    )
    page.wait_for_function("() => document.getElementById('focus-cut').textContent === 'C3'")
    data = page.evaluate("() => humpDashboard.chartData()")
    x = data[0].index(chainage)
    assert data[5][x] == speed  # the reading, as a point at its detector's chainage
    assert sum(v is not None for v in data[5]) == 1
    assert any(v is not None for v in data[4])  # the update after it, as a line
    assert page.inner_text("#f-updated").endswith(" m/s")
    screenshot(page, "cut_with_reading")
    # the reading is scored: the node's running metrics of its class, as the page shows them
    assert client.spin_until(
        lambda: any(
            k.endswith(".n") and v == "1"
            for k, v in client.diagnostic_values().get(VALIDATION, {}).items()
        ),
        timeout_s=15.0,
    ), "the node did not score the reading"
    values = client.diagnostic_values()[VALIDATION]
    scored = next(k.removesuffix(".n") for k, v in values.items() if k.endswith(".n") and v == "1")
    row = f'#metrics tr[data-class="{scored}"] td'
    page.wait_for_selector(row, timeout=10_000)
    texts = page.locator(row).all_inner_texts()
    assert texts[:2] == [scored, "1"]
    for text, key in zip(texts[2:], ("coverage_p05_p95", "bias_mps", "mae_mps"), strict=True):
        assert text == shown(float(values[f"{scored}.{key}"]), 3), key


def test_stale_wind_turns_the_wind_panel_to_warn(yard: Any, page: Any) -> None:
    _, client, _ = yard
    publish_wind(client)
    page.wait_for_function(
        "() => document.getElementById('wind-level').dataset.level === 'OK'", timeout=10_000
    )
    assert page.inner_text("#wind-status") == "ok"
    # no more samples: after wind.stale_after_s the node's wind diagnostics turn WARN
    page.wait_for_function(
        "() => document.getElementById('wind-level').dataset.level === 'WARN'",
        timeout=(STALE_AFTER_S + 10.0) * 1000,
    )
    assert page.inner_text("#wind-level") == "WARN"
    assert page.inner_text("#wind-status") == "stale"
    screenshot(page, "wind_stale")


def test_an_envelope_that_fails_verification_is_not_shown(yard: Any, page: Any) -> None:
    from rclpy.node import Node

    from hump_predictor.ros.qos import PROFILES

    _, client, _ = yard
    forged = to_message(
        next(envelope_from_msg(m) for m in client.envelopes if m.cut_id == "C1"), MESSAGES
    )
    forged.cut_id = "FORGED-1"  # unsigned: no source, no code
    intruder = Node("intruder")
    try:
        from hump_predictor_msgs.msg import SpeedEnvelope

        pub = intruder.create_publisher(SpeedEnvelope, "envelope", PROFILES["envelope"])
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
            time.sleep(0.05)  # the dashboard and the client
        pub.publish(forged)
        page.wait_for_function(
            "() => document.getElementById('refused').textContent.includes('unauthenticated')",
            timeout=10_000,
        )
    finally:
        intruder.destroy_node()
    assert page.locator('#cuts tr[data-cut="FORGED-1"]').count() == 0


def test_the_page_reconnects_after_the_dashboard_restarts(yard: Any, page: Any) -> None:
    _, client, dashboard = yard
    before = page.evaluate("() => humpDashboard.state.snapshots")
    assert dashboard.stop() == 0
    page.wait_for_function("() => document.getElementById('conn').textContent === 'reconnecting'")
    dashboard.start()
    wait_for_dashboard(client)
    page.wait_for_function(
        f"() => humpDashboard.state.snapshots > {before} && humpDashboard.state.connected",
        timeout=15_000,
    )
    assert page.inner_text("#conn") == "connected"
    # the new process has the latest envelopes again (the topic is transient local)
    page.wait_for_selector('#cuts tr[data-cut="C3"]', timeout=10_000)


def test_readable_at_1280x720(yard: Any, browser: Any) -> None:
    _, _, dashboard = yard
    small = open_page(browser, dashboard.url, {"width": 1280, "height": 720})
    try:
        small.wait_for_selector('#cuts tr[data-cut="C3"]', timeout=10_000)
        # no panel wider than the window: nothing to scroll sideways
        assert small.evaluate("() => document.documentElement.scrollWidth") <= 1280
        # every chart axis is labelled with its unit (uPlot draws them on its canvas)
        labels = small.evaluate("() => humpDashboard.chart.axes.map(a => a.label)")
        assert labels == ["chainage [m from the release point]", "speed [m/s]"]
        screenshot(small, "live_1280x720")
    finally:
        small.close()


def test_the_yard_shows_cuts_in_motion(yard: Any, page: Any) -> None:
    _, client, _ = yard
    release_and_wait(client, 4, destination_track="8")
    page.wait_for_selector('#yard g[data-moving="C4"]', timeout=5_000)
    # each track's fill, as the node estimates it (its tracks diagnostics)
    assert client.spin_until(lambda: TRACKS in client.diagnostic_values(), timeout_s=10.0)
    values = client.diagnostic_values()[TRACKS]
    for track in ("1", "2", "3", "4", "5", "6", "7", "8"):
        free = shown(float(values[f"{track}.free_length_m"]), 0)
        label = page.locator(f'#yard text[data-track="{track}"]')
        text = label.text_content() or ""
        assert text.startswith(f"{free} m free"), (track, text)
