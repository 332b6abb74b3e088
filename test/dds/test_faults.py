"""Load and faults of hump_predictor_node over real DDS (issue 7).

- Burst: 60 releases paced over 0.9 s (the measured span is printed, not asserted: these
  machines are shared), some invalid. Sustained: 10 releases/s. Every release gets
  exactly one envelope or a counted rejection: no silent loss, no duplicate.
- Restart: ``kill -9`` in the middle of a stream, start again; the first envelope after the
  restart equals the core's, follows within a measured time, and no cut gets two envelopes.
- Sensor dropout: wind silent past ``wind.stale_after_s`` (envelopes flagged, fallback used,
  wind diagnostics WARN), releases silent past ``release.stale_after_s`` (release
  diagnostics STALE), then both back: everything recovers without a restart.

Latencies and memory are printed here and measured properly in benchmarks/node_load.py.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest

from helpers.params import write_params
from helpers.probe import ReleaseProbe
from hump_predictor.interface import envelope_from_msg, to_message
from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import Status
from hump_predictor.service.events import Measurement, WindSample
from hump_predictor.service.predictor import Predictor

pytestmark = pytest.mark.slow
SAMPLES = 2000
LEVEL = {"OK": "0", "WARN": "1", "ERROR": "2", "STALE": "3"}


def start(params: Path) -> tuple[NodeProcess, YardClient, ReleaseProbe]:
    process = NodeProcess(params)
    stream = ReleaseProbe("load_client")
    stream.client.wait_for_node()
    return process, stream.client, stream


@pytest.fixture
def params(tmp_path: Path) -> Path:
    return write_params(tmp_path / "params.yaml", {"ensemble.samples": SAMPLES})


def counters(client: YardClient) -> dict[str, str]:
    return client.diagnostic_values().get("hump_predictor: releases", {})


def test_burst_and_sustained_load_every_release_answered_or_counted(ros, params: Path) -> None:
    process, client, stream = start(params)
    try:
        burst = []
        t0 = time.perf_counter()
        for i in range(60):  # 60 paced over 0.9 s, every tenth one invalid
            burst.append(stream.release(valid=i % 10 != 9))
            stream.spin_to(t0 + (i + 1) * 0.015)
        burst_s = time.perf_counter() - t0
        sustained = []
        t1 = time.perf_counter()
        for i in range(100):  # 10/s for 10 s
            sustained.append(stream.release(valid=i % 25 != 24))
            stream.spin_to(t1 + (i + 1) / 10)
        valid = [c for c in burst + sustained if stream.releases[c].mass_kg > 0]
        assert client.spin_until(lambda: all(c in stream.got for c in valid), 60.0)
        client.spin_for(1.5)
        counts = counters(client)
    finally:
        client.close()
        code, output = process.stop()
    assert sorted(stream.got) == sorted(valid)  # invalid releases: no envelope
    assert all(len(v) == 1 for v in stream.got.values())  # exactly one each
    assert stream.guard_problems == []
    invalid = len(burst) + len(sustained) - len(valid)
    assert counts["releases_received"] == "160"
    assert counts["release_rejected.bad_mass"] == str(invalid)
    assert counts["envelopes"] == str(len(valid))
    lat_b, lat_s = stream.latencies_ms(burst), stream.latencies_ms(sustained)
    print(
        f"\nburst 60 in {burst_s:.2f} s: {len(lat_b)} envelopes, {invalid} rejections counted; "
        f"latency p50 {np.median(lat_b):.0f} ms max {lat_b.max():.0f} ms; sustained 10/s: "
        f"p50 {np.median(lat_s):.0f} ms p99 {np.percentile(lat_s, 99):.0f} ms"
    )
    assert code == 0, output[-2000:]


def test_kill_9_mid_stream_then_restart(ros, params: Path) -> None:
    process, client, stream = start(params)
    try:
        before = [stream.release() for _ in range(10)]
        for _ in range(10):
            client.spin_for(0.2)
        assert client.spin_until(lambda: all(c in stream.got for c in before), 30.0)
        lost = [stream.release() for _ in range(5)]  # in flight when the node dies
        process.proc.send_signal(signal.SIGKILL)
        code, _ = process.stop()
        assert code == -signal.SIGKILL
        spawned = time.perf_counter()
        process = NodeProcess(params)
        # the stream goes on; the new node joins it half-way, with a gap in the sequence
        after, first = [], None
        deadline = time.monotonic() + 60.0
        while first is None and time.monotonic() < deadline:
            after.append(stream.release())
            client.spin_for(0.2)
            first = next((c for c in after if c in stream.got), None)
        assert first is not None, "no envelope within 60 s of the restart"
        recovery_s = stream.got[first][0] - spawned
        tail = [stream.release() for _ in range(5)]
        assert client.spin_until(lambda: all(c in stream.got for c in tail), 30.0)
        # a detector reports a cut released before the crash: the new node never saw it
        client.measure_pub.publish(
            to_message(Measurement(time.time(), before[0], "radar_1", 130.0, 3.0), MESSAGES)
        )
        assert client.spin_until(
            lambda: counters(client).get("measurement_rejected.unknown_cut") == "1", 10.0
        )
    finally:
        client.close()
        code, output = process.stop()
    assert code == 0 and "Traceback" not in output, output[-2000:]
    assert all(len(v) == 1 for v in stream.got.values())  # no cut has two envelopes
    assert stream.guard_problems == []
    assert all(c in stream.got for c in before)
    # the restarted node's first envelope is the core's for the same first release
    core = Predictor(PredictorConfig.from_parameters(parameters_from_file(params)), time.time())
    r = stream.releases[first]
    want = core.on_release(r, r.stamp_s + 0.01).envelope
    got = envelope_from_msg(stream.messages[first])
    np.testing.assert_array_equal(got.speed_mps, want.speed_mps)
    np.testing.assert_array_equal(got.time_s, want.time_s)
    assert int(got.status) == int(want.status)
    answered_after = sum(c in stream.got for c in after)
    print(
        f"\nkill -9 then restart: first envelope {recovery_s:.2f} s after the new process "
        f"was spawned; {sum(c in stream.got for c in lost)}/{len(lost)} in-flight releases "
        f"answered, {answered_after}/{len(after)} published during the restart answered; "
        f"0 duplicates"
    )


def test_sensor_dropout_and_recovery(ros, tmp_path: Path) -> None:
    params = write_params(
        tmp_path / "params.yaml",
        {
            "ensemble.samples": SAMPLES,
            "wind.window_s": 4.0,
            "wind.stale_after_s": 3.0,
            "release.stale_after_s": 4.0,
        },
    )
    process, client, stream = start(params)

    def wind(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            client.wind_pub.publish(
                to_message(WindSample(time.time(), "anemometer_1", 6.0, 0.0), MESSAGES)
            )
            client.spin_for(0.25)

    def diag_level(name: str) -> str:
        return client.diagnostic_values().get(f"hump_predictor: {name}", {}).get("level", "")

    def flags(cut: str) -> Status:
        assert client.spin_until(lambda: cut in stream.got, 15.0), cut
        return Status(stream.messages[cut].status)

    try:
        wind(2.0)
        assert not flags(stream.release()) & (Status.WIND_STALE | Status.WIND_MISSING)
        assert client.spin_until(lambda: diag_level("wind") == LEVEL["OK"], 5.0)
        # the anemometer goes silent
        client.spin_for(3.5)
        cut = stream.release()
        assert flags(cut) & Status.WIND_STALE
        # the fallback's mean, not the last measured tailwind
        assert envelope_from_msg(stream.messages[cut]).wind_along_track_mps == 0.0
        assert client.spin_until(lambda: diag_level("wind") == LEVEL["WARN"], 5.0)
        # then the releases stop: the release diagnostics go STALE
        assert client.spin_until(lambda: diag_level("releases") == LEVEL["STALE"], 10.0)
        # both sensors come back; no restart
        wind(1.5)
        back = flags(stream.release())
        assert not back & (Status.WIND_STALE | Status.WIND_MISSING)
        assert client.spin_until(
            lambda: diag_level("wind") == LEVEL["OK"] and diag_level("releases") == LEVEL["OK"],
            5.0,
        )
    finally:
        client.close()
        code, output = process.stop()
    assert code == 0 and "Traceback" not in output, output[-2000:]
    assert stream.guard_problems == []
