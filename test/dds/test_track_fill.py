"""The route tree over DDS, the node in its own process: re-routing a cut, the track fill from
``track_occupancy`` (replaced by each report, shrunk by the cuts that couple), recovery of the
occupancy after a ``kill -9`` (transient local), and the TRACK_FILL_STALE/UNKNOWN flags.

Every expected coupling chainage is computed from the node's own configuration and yard
(clearance point + free length - safety margin - the cuts still on their way).
"""

from __future__ import annotations

import math
import signal
import time
from pathlib import Path

import pytest

from helpers.params import write_params
from helpers.releases import release
from hump_predictor.interface import to_message
from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import Status
from hump_predictor.service.events import Measurement, Occupancy

SAMPLES = 2000
TRACKS = "hump_predictor: tracks"
RELEASES = "hump_predictor: releases"


def _params(tmp_path: Path, **overrides: object) -> Path:
    return write_params(tmp_path / "params.yaml", {"ensemble.samples": SAMPLES, **overrides})


def _config(params: Path) -> PredictorConfig:
    return PredictorConfig.from_parameters(parameters_from_file(params))


@pytest.fixture
def params(tmp_path: Path) -> Path:
    return _params(tmp_path)


@pytest.fixture
def client(ros, params: Path):
    process = NodeProcess(params)
    yard = YardClient()
    try:
        yard.wait_for_node()
        yield yard
    finally:
        yard.close()
        process.stop()


def at_release(client: YardClient, cut_id: str) -> list:
    """The envelopes of ``cut_id`` predicted at release or re-route (not updates)."""
    return [
        e
        for e in client.envelopes
        if e.cut_id == cut_id and not Status(e.status) & Status.UPDATED_FROM_MEASUREMENT
    ]


def publish_release(client: YardClient, sequence: int, track: str, **fields: object):
    """Publish a release to ``track`` stamped now (unless ``stamp_s`` is given); return its
    envelope (the next one of its cut)."""
    cut_id = str(fields.pop("cut_id", f"C{sequence}"))
    before = len(at_release(client, cut_id))
    stamp = float(fields.pop("stamp_s", time.time()))  # type: ignore[arg-type]
    r = release(sequence, stamp, cut_id=cut_id, destination_track=track, **fields)
    client.release_pub.publish(to_message(r, MESSAGES))
    assert client.spin_until(lambda: len(at_release(client, cut_id)) > before), cut_id
    return at_release(client, cut_id)[-1]


def publish_occupancy(
    client: YardClient, track: str, free_m: float, wagons: int, stamp_s: float | None = None
) -> Occupancy:
    report = Occupancy(time.time() if stamp_s is None else stamp_s, track, free_m, wagons)
    client.occupancy_pub.publish(to_message(report, MESSAGES))
    return report


def diagnostics_show(client: YardClient, status: str, expected: dict[str, str]) -> bool:
    """Spin until the newest diagnostics' ``status`` holds every key: value of ``expected``."""

    def shown() -> bool:
        values = client.diagnostic_values().get(status, {})
        return all(values.get(k) == v for k, v in expected.items())

    ok = client.spin_until(shown, 15.0)
    assert ok, (expected, client.diagnostic_values().get(status))
    return ok


def unknown_coupling_m(config: PredictorConfig, track: str) -> float:
    """The coupling chainage of a cut to a track without report (and no cut on its way)."""
    route = config.yard.route(track)
    free = config.track.unknown_free_share * (route.length_m - route.clearance_m)
    return route.coupling_chainage_m(free, config.track.safety_margin_m)


def test_a_later_release_of_a_cut_re_routes_it(client: YardClient, params: Path) -> None:
    config = _config(params)
    first = publish_release(client, 1, "3")
    assert first.destination_track == "3" and "track_retarder_3" in first.chainage_name
    # the sorting plan sends the cut to track 7 before it reaches the parting switch
    second = publish_release(client, 2, "7", cut_id="C1", stamp_s=time.time())
    assert second.destination_track == "7"
    route = config.yard.route("7")
    assert list(second.chainage_name) == [p.name for p in route.points] + ["coupling_point"]
    assert "group_retarder_b" in second.chainage_name
    assert "group_retarder_a" not in second.chainage_name
    # the cut is the one already rolling: its release stamp is the first event's
    assert (second.header.stamp.sec, second.header.stamp.nanosec) == (
        first.header.stamp.sec,
        first.header.stamp.nanosec,
    )
    assert second.coupling_chainage == pytest.approx(unknown_coupling_m(config, "7"))
    # the same track again, with a higher sequence: a duplicate, no envelope
    client.release_pub.publish(
        to_message(release(3, time.time(), cut_id="C1", destination_track="7"), MESSAGES)
    )
    diagnostics_show(client, RELEASES, {"release_rejected.duplicate": "1", "reroutes": "1"})
    assert len(at_release(client, "C1")) == 2
    # a cut 55 s on its way: it still has the track-1/track-2 switch (290 m) ahead of it, but
    # has passed switch_1 (140 m), where the routes to tracks 2 and 8 part
    stamp = time.time() - 55.0
    old = publish_release(client, 4, "1", stamp_s=stamp)
    names = list(old.chainage_name)
    assert old.time_p50[names.index("switch_1")] < 55.0 < old.time_p50[names.index("switch_3a1")]
    to_2 = publish_release(client, 5, "2", cut_id="C4")
    assert to_2.destination_track == "2"
    client.release_pub.publish(
        to_message(release(6, time.time(), cut_id="C4", destination_track="8"), MESSAGES)
    )
    diagnostics_show(client, RELEASES, {"release_rejected.reroute_too_late": "1", "reroutes": "2"})
    assert [e.destination_track for e in at_release(client, "C4")] == ["1", "2"]


def test_occupancy_reports_set_the_coupling_point_and_cuts_fill_the_track(
    client: YardClient, params: Path
) -> None:
    config = _config(params)
    margin, wagon = config.track.safety_margin_m, config.track.wagon_length_m
    clearance = config.yard.route("2").clearance_m
    publish_occupancy(client, "2", 300.0, 20)
    diagnostics_show(client, TRACKS, {"2.status": "ok", "2.free_length_m": "300.0"})
    c1 = publish_release(client, 1, "2")
    assert c1.coupling_chainage == clearance + 300.0 - margin
    assert c1.chainage[-1] == c1.coupling_chainage and c1.chainage_name[-1] == "coupling_point"
    assert not Status(c1.status) & (Status.TRACK_FILL_UNKNOWN | Status.TRACK_FILL_STALE)
    # the next cuts couple on the ones still on their way: a wagon's length each
    c2 = publish_release(client, 2, "2", wagon_count=3)
    assert c2.coupling_chainage == clearance + 300.0 - margin - 1 * wagon
    c3 = publish_release(client, 3, "2")
    assert c3.coupling_chainage == clearance + 300.0 - margin - 4 * wagon
    diagnostics_show(client, TRACKS, {"2.free_length_m": "300.0", "2.pending_cuts": "3"})
    # a detector at C1's coupling point: it stands now, the free length shrinks by its length
    client.measure_pub.publish(
        to_message(
            Measurement(time.time(), "C1", "track_end_2", c1.coupling_chainage, 0.7), MESSAGES
        )
    )
    diagnostics_show(
        client, TRACKS, {"2.free_length_m": f"{300.0 - wagon:.1f}", "2.pending_cuts": "2"}
    )
    # a new report replaces the estimate (C1 is in it); C2 and C3 are still on their way
    publish_occupancy(client, "2", 250.0, 22)
    diagnostics_show(client, TRACKS, {"2.free_length_m": "250.0", "2.pending_cuts": "2"})
    c4 = publish_release(client, 4, "2")
    assert c4.coupling_chainage == clearance + 250.0 - margin - 4 * wagon
    # other tracks are untouched, and bad reports are counted, never taken
    publish_occupancy(client, "99", 100.0, 1)
    publish_occupancy(client, "2", -3.0, 1)
    publish_occupancy(client, "2", float("nan"), 1)
    diagnostics_show(
        client,
        TRACKS,
        {
            "occupancy_rejected.unknown_track": "1",
            "occupancy_rejected.bad_free_length": "1",
            "occupancy_rejected.non_finite": "1",
            "2.free_length_m": "250.0",
            "3.status": "unknown",
        },
    )


def test_cuts_predicted_to_have_coupled_shrink_the_free_length(ros, tmp_path: Path) -> None:
    """Without a detector: once a cut's P50 coupling time has passed it stands on its track.
    The releases are stamped minutes ago (release.max_age_s and security.max_age_s 0: no age
    limit)."""
    params = _params(tmp_path, **{"release.max_age_s": 0.0, "security.max_age_s": 0.0})
    config = _config(params)
    margin, wagon = config.track.safety_margin_m, config.track.wagon_length_m
    clearance = config.yard.route("6").clearance_m
    process = NodeProcess(params)
    client = YardClient()
    try:
        client.wait_for_node()
        now = time.time()
        publish_occupancy(client, "6", 400.0, 10, stamp_s=now - 700.0)
        diagnostics_show(client, TRACKS, {"6.status": "ok", "6.free_length_m": "400.0"})
        c1 = publish_release(client, 1, "6", wagon_count=2, stamp_s=now - 600.0)
        assert c1.coupling_chainage == clearance + 400.0 - margin
        # its P50 coupling time (or, stopping short, its last P50 time) lies before now
        assert max(t for t in c1.time_p50 if math.isfinite(t)) < 600.0
        diagnostics_show(
            client, TRACKS, {"6.free_length_m": f"{400.0 - 2 * wagon:.1f}", "6.pending_cuts": "0"}
        )
        c2 = publish_release(client, 2, "6", stamp_s=now - 590.0)
        assert c2.coupling_chainage == clearance + 400.0 - 2 * wagon - margin
    finally:
        client.close()
        process.stop()


def test_occupancy_is_recovered_after_kill_9(ros, tmp_path: Path) -> None:
    params = _params(tmp_path)
    config = _config(params)
    margin = config.track.safety_margin_m
    clearance = config.yard.route("4").clearance_m
    first = NodeProcess(params)
    client = YardClient("occupancy_source")  # the yard's track circuits: they stay up
    second = None
    killed = False
    try:
        client.wait_for_node()
        publish_occupancy(client, "4", 300.0, 12)
        publish_occupancy(client, "4", 200.0, 19)  # the last report of track 4
        publish_occupancy(client, "5", 150.0, 30)
        diagnostics_show(client, TRACKS, {"4.free_length_m": "200.0", "5.free_length_m": "150.0"})
        code, _ = first.stop(signal.SIGKILL)
        killed = True
        assert code == -signal.SIGKILL
        client.diagnostics.clear()
        second = NodeProcess(params)
        client.wait_for_node()
        diagnostics_show(
            client,
            TRACKS,
            {"4.status": "ok", "4.free_length_m": "200.0", "5.free_length_m": "150.0"},
        )
        env = publish_release(client, 1, "4")
        assert env.coupling_chainage == clearance + 200.0 - margin
        assert env.coupling_chainage != pytest.approx(unknown_coupling_m(config, "4"))
        assert not Status(env.status) & Status.TRACK_FILL_UNKNOWN
        assert second.alive()
    finally:
        client.close()
        if second is not None:
            second.stop()
        if not killed:
            first.stop()


def test_stale_and_unknown_track_fill_are_flagged(ros, tmp_path: Path) -> None:
    params = _params(tmp_path, **{"track.stale_after_s": 30.0})
    config = _config(params)
    margin = config.track.safety_margin_m
    process = NodeProcess(params)
    client = YardClient()
    try:
        client.wait_for_node()
        never = publish_release(client, 1, "5")
        assert Status(never.status) & Status.TRACK_FILL_UNKNOWN
        assert not Status(never.status) & Status.TRACK_FILL_STALE
        assert never.coupling_chainage == pytest.approx(unknown_coupling_m(config, "5"))
        publish_occupancy(client, "6", 300.0, 10, stamp_s=time.time() - 60.0)
        publish_occupancy(client, "1", 280.0, 10)
        diagnostics_show(client, TRACKS, {"6.status": "stale", "1.status": "ok"})
        stale = publish_release(client, 2, "6")
        assert Status(stale.status) & Status.TRACK_FILL_STALE
        assert not Status(stale.status) & Status.TRACK_FILL_UNKNOWN
        # a stale report is still the best estimate there is: it sets the coupling point
        assert stale.coupling_chainage == config.yard.route("6").clearance_m + 300.0 - margin
        fresh = publish_release(client, 3, "1")
        assert not Status(fresh.status) & (Status.TRACK_FILL_STALE | Status.TRACK_FILL_UNKNOWN)
        tracks = client.diagnostic_values()[TRACKS]
        assert tracks["level"] == "1"  # WARN: some tracks are stale or unknown
        assert tracks["5.status"] == "unknown" and tracks["5.age_s"] == "inf"
    finally:
        client.close()
        process.stop()


def test_a_report_received_while_inactive_is_kept(client: YardClient, params: Path) -> None:
    """A report is a track's state, not an event: the inactive node keeps it (and publishes
    nothing), so a node activated later predicts with it."""
    config = _config(params)
    assert client.transition("deactivate")
    publish_occupancy(client, "8", 222.0, 7)
    client.spin_for(1.0)
    assert client.envelopes == []
    assert client.transition("activate")
    diagnostics_show(client, TRACKS, {"8.status": "ok", "8.free_length_m": "222.0"})
    env = publish_release(client, 1, "8")
    route = config.yard.route("8")
    assert env.coupling_chainage == route.clearance_m + 222.0 - config.track.safety_margin_m
