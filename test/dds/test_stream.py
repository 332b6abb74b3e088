"""``synth-stream`` over real Fast DDS: every release, measurement and occupancy report
arrives exactly once.

The publisher runs in its own process (``python -m hump_predictor.ros.stream``) under a
per-run namespace; this process subscribes, regenerates the same stream from the same
flags and compares field by field (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and the
session's ROS_DOMAIN_ID come from conftest.py).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
import uuid
from collections import Counter
from pathlib import Path

import pytest
import rclpy
from hump_predictor_msgs.msg import ReleaseEvent, SpeedMeasurement, TrackOccupancy, WindObservation
from rclpy.executors import SingleThreadedExecutor

from helpers.processes import stop
from hump_predictor.interface import stamp_to_s
from hump_predictor.ros import stream as synth
from hump_predictor.ros.qos import PROFILES
from hump_predictor.service.events import Occupancy

ROOT = Path(__file__).resolve().parents[2]
DEADLINE_S = 40.0  # a safety net against a hung publisher, not a timing assertion
RATE = 50.0
FLAGS = [
    "--duration-s",
    "40",
    "--rate",
    str(RATE),
    "--seed",
    "7",
    "--season",
    "summer",
    "--release-interval-s",
    "8",
    "--track-bearing-deg",
    "200",
    "--start-s",
    "1700000000",
    "--wait-for-subscribers-s",
    "20",
]


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    synth.add_arguments(parser)
    return parser.parse_args(argv)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_stream_over_dds(tmp_path):
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
    namespace = f"/synth_test_{os.getpid()}_{uuid.uuid4().hex[:8]}"
    expected = synth.stream_from_args(_parse(FLAGS))
    assert len(expected.releases) >= 3 and len(expected.measurements) >= 8
    reports = [e for e in expected.events if isinstance(e, Occupancy)]
    assert reports and len(expected.releases) > len(expected.truth)  # reports and a re-route
    truth_out = tmp_path / "truth.jsonl"
    out, err = tmp_path / "stream.out", tmp_path / "stream.err"

    def log() -> str:
        text = [p.read_text(errors="replace") if p.exists() else "<none>" for p in (out, err)]
        return f"\n--- stdout:\n{text[0]}\n--- stderr:\n{text[1]}"

    received: dict[str, list] = {
        "wind": [],
        "release": [],
        "measured_speed": [],
        "track_occupancy": [],
    }
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    node = proc = None
    started = time.time()
    try:
        node = rclpy.create_node("synth_stream_test", context=context)
        for topic, cls, qos in (
            ("wind", WindObservation, PROFILES["wind"]),
            ("release", ReleaseEvent, PROFILES["release"]),
            ("measured_speed", SpeedMeasurement, PROFILES["measured_speed"]),
            ("track_occupancy", TrackOccupancy, PROFILES["track_occupancy"]),
        ):
            node.create_subscription(
                cls,
                f"{namespace}/{topic}",
                lambda msg, topic=topic: received[topic].append(msg),
                qos,
            )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        with open(out, "w") as fout, open(err, "w") as ferr:
            proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "hump_predictor.ros.stream",
                    *FLAGS,
                    "--truth-out",
                    str(truth_out),
                    "--ros-args",
                    "-r",
                    f"__ns:={namespace}",
                ],
                cwd=ROOT,
                stdout=fout,
                stderr=ferr,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        deadline = time.monotonic() + DEADLINE_S
        complete = False
        while not complete:
            assert time.monotonic() < deadline, (
                f"received {[(k, len(v)) for k, v in received.items()]}{log()}"
            )
            executor.spin_once(timeout_sec=0.05)
            complete = proc.poll() is not None and (
                len(received["release"]) >= len(expected.releases)
                and len(received["measured_speed"]) >= len(expected.measurements)
                and len(received["track_occupancy"]) >= len(reports)
            )
        # drain what is still queued (best-effort wind), then stop spinning
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        executor.remove_node(node)
        executor.shutdown()
        rc = proc.wait(timeout=10)
    finally:
        if proc is not None:
            stop(proc)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)

    assert rc == 0, f"publisher exit code {rc}{log()}"
    assert (
        f"published {len(expected.releases)} releases, {len(expected.measurements)} "
        f"measurements, {len(reports)} occupancy reports, {len(expected.wind)} wind samples"
    ) in out.read_text(), log()

    # stamps follow wall time: stamp - (t_event - start) / rate is one constant, t0_wall
    def offsets(msgs: list, events: list) -> list[float]:
        return [
            stamp_to_s(m.header.stamp) - (e.stamp_s - expected.start_s) / RATE
            for m, e in zip(msgs, events, strict=True)
        ]

    # releases: each exactly once, in order, fields as generated
    releases = received["release"]
    assert Counter(m.cut_id for m in releases) == Counter(r.cut_id for r in expected.releases)
    assert [m.cut_id for m in releases] == [r.cut_id for r in expected.releases]
    for msg, want in zip(releases, expected.releases, strict=True):
        assert msg.sequence == want.sequence
        assert msg.speed == want.speed_mps
        assert msg.mass == want.mass_kg
        assert msg.wagon_count == want.wagon_count
        assert msg.loading_state == int(want.loading)
        assert _same(msg.frontal_area, want.frontal_area_m2)
        assert _same(msg.drag_coefficient, want.drag_coefficient)
        assert msg.destination_track == want.destination_track != ""
    stamp_offsets = offsets(releases, expected.releases)

    # occupancy reports: reliable, each once and in order
    got_reports = received["track_occupancy"]
    assert [(m.track, m.free_length, m.wagons_standing) for m in got_reports] == [
        (r.track, r.free_length_m, r.wagons_standing) for r in reports
    ]
    stamp_offsets += offsets(got_reports, reports)

    # measurements: each (cut, detector) exactly once, fields as generated
    got = Counter((m.cut_id, m.detector_id) for m in received["measured_speed"])
    assert got == Counter((m.cut_id, m.detector_id) for m in expected.measurements)
    assert set(got.values()) == {1}
    by_key = {(m.cut_id, m.detector_id): m for m in received["measured_speed"]}
    wanted = [by_key[m.cut_id, m.detector_id] for m in expected.measurements]
    for msg, want in zip(wanted, expected.measurements, strict=True):
        assert msg.chainage == want.chainage_m
        assert msg.speed == want.speed_mps
        assert msg.header.frame_id == want.detector_id
    stamp_offsets += offsets(wanted, expected.measurements)

    # wind: best effort, so mostly; what arrives matches the generated sample
    wind = received["wind"]
    assert len(wind) >= 0.9 * len(expected.wind), (len(wind), len(expected.wind))
    t0_wall = stamp_offsets[0]
    samples = {round(w.stamp_s - expected.start_s): w for w in expected.wind}
    for msg in wind:
        key = round((stamp_to_s(msg.header.stamp) - t0_wall) * RATE)
        want = samples[key]
        assert (msg.speed, msg.direction_from, msg.gust) == (
            want.speed_mps,
            want.direction_from_deg,
            want.gust_mps,
        )
        assert msg.header.frame_id == want.anemometer_id
    stamp_offsets += offsets(
        wind, [samples[round((stamp_to_s(m.header.stamp) - t0_wall) * RATE)] for m in wind]
    )
    assert max(stamp_offsets) - min(stamp_offsets) < 1e-5
    assert started - 1.0 <= t0_wall <= time.time()

    # the truth sidecar joins the published stamps
    records = [json.loads(line) for line in truth_out.read_text().splitlines()]
    assert [r["cut_id"] for r in records] == [t.cut_id for t in expected.truth]
    first = {}  # each cut's release; a re-route of it is a later ReleaseEvent
    for msg in releases:
        first.setdefault(msg.cut_id, msg)
    assert list(first) == [r["cut_id"] for r in records]
    for record, msg in zip(records, first.values(), strict=True):
        assert record["rate"] == RATE
        assert abs(record["published_release_stamp_s"] - stamp_to_s(msg.header.stamp)) < 1e-5
        assert record["resistance_permille"] == pytest.approx(
            next(t for t in expected.truth if t.cut_id == msg.cut_id).resistance_permille
        )
