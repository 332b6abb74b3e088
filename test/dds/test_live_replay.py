"""Live replay of a stored bag into hump_predictor_node over DDS, recorded on the way.

One session (module fixture): the node in its own process, a recorder subprocess
(``hump-predictor record``) on all five topics, then ``hump-predictor replay BAG --fast`` as
a third process; a YardClient collects the node's envelopes.  The tests compare what came
out with the offline replay of the same bag and parameter file.
"""

from __future__ import annotations

import math
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest
import rclpy

from helpers.command_line import cli_argv
from helpers.envelopes import assert_same_envelope
from helpers.params import write_params
from hump_predictor.bags.reader import bag_info, read_bag
from hump_predictor.bags.records import DEFAULT_TOPICS
from hump_predictor.bags.replay import replay_offline
from hump_predictor.bags.typestore import message_factory, typestore
from hump_predictor.bags.writer import role_qos
from hump_predictor.interface import (
    envelope_from_msg,
    from_message,
    s_to_sec_nanosec,
    stamp_message,
    to_message,
)
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.service.envelope import Envelope

DATA = Path(__file__).resolve().parents[1] / "data"
BAG = DATA / "yard_sqlite3"
SAMPLES = 2000


def wait_for_line(log, text: str, proc: subprocess.Popen, timeout_s: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        log.seek(0)
        if text in log.read():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("live")
    # the recorded day lies in the past: a live node replaying it takes old release stamps;
    # the synthetic bag is unauthenticated (test/data/README.md): the explicit mode for it
    params = write_params(
        tmp / "params.yaml",
        {
            "ensemble.samples": SAMPLES,
            "release.max_age_s": 0.0,
            "security.max_age_s": 0.0,
            "security.require_authentication": False,
        },
    )
    offline = replay_offline(BAG, params)
    rclpy.init()
    node = NodeProcess(params)
    client = YardClient("replay_probe")
    recorder = replay = None
    record_log = tempfile.TemporaryFile(mode="w+")
    try:
        client.wait_for_node()
        recorder = subprocess.Popen(
            cli_argv(
                "record",
                str(tmp / "recorded"),
                "--topics",
                "wind",
                "release",
                "measured_speed",
                "track_occupancy",
                "envelope",
            ),
            stdout=record_log,
            stderr=subprocess.STDOUT,
            text=True,
        )
        assert wait_for_line(record_log, "recording", recorder), "recorder did not start"
        client.spin_for(1.0)  # discovery between the recorder and the node
        replay = subprocess.Popen(
            cli_argv("replay", str(BAG), "--fast", "--subscribers", "2"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        done = client.spin_until(
            lambda: replay.poll() is not None and len(client.envelopes) >= len(offline.envelopes),
            240.0,
        )
        replay_out, replay_err = replay.communicate(timeout=30)
        client.spin_for(1.5)  # anything late, and one more diagnostics message
        recorder.send_signal(signal.SIGINT)
        recorder.wait(timeout=30)
        record_log.seek(0)
        yield {
            "offline": offline,
            "done": done,
            "client": client,
            "envelopes": [envelope_from_msg(m) for m in client.envelopes],
            "diagnostics": client.diagnostic_values(),
            "replay": (replay.returncode, replay_out, replay_err),
            "record": (recorder.returncode, record_log.read()),
            "recorded": tmp / "recorded",
        }
    finally:
        for proc in (replay, recorder):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        record_log.close()
        client.close()
        node.stop()
        rclpy.try_shutdown()


def as_recorded(env: Envelope) -> Envelope:
    """The envelope as it travels in a SpeedEnvelope (stamp in sec/nanosec)."""
    return from_message(to_message(env, message_factory()))


def test_live_replay_gives_the_offline_envelopes(session) -> None:
    code, out, err = session["replay"]
    assert code == 0, err
    counts = dict.fromkeys(DEFAULT_TOPICS.values(), 0)
    for topic, _, _ in read_bag(BAG):
        counts[topic] += 1
    assert counts["/track_occupancy"] > 0 and counts["/release"] >= 9  # a multi-track day
    assert (
        f"published {counts['/wind']} wind, {counts['/release']} release, "
        f"{counts['/measured_speed']} measured_speed, "
        f"{counts['/track_occupancy']} track_occupancy messages"
    ) in out
    assert "paced on the node" in out
    assert session["done"]
    offline = session["offline"]
    live = session["envelopes"]
    assert len(live) == len(offline.envelopes) >= 9
    for got, (_, want) in zip(live, offline.envelopes, strict=True):
        assert_same_envelope(got, as_recorded(want))
    # nothing was lost or reordered on the way: the node's own counters agree
    releases = session["diagnostics"]["hump_predictor: releases"]
    wind = session["diagnostics"]["hump_predictor: wind"]
    assert wind["wind_received"] == str(offline.counters["wind_received"])
    assert not any(k.startswith("wind_rejected") for k in wind)
    for key in ("envelopes", "releases_received", "measurements_scored"):
        assert releases[key] == str(offline.counters[key]), key
    tracks = session["diagnostics"]["hump_predictor: tracks"]
    assert tracks["occupancy_received"] == str(offline.counters["occupancy_received"])
    assert not any(k.startswith("occupancy_rejected") for k in tracks)
    assert len({e.destination_track for e in live}) > 1


def test_recorded_bag_holds_the_envelopes_and_the_inputs(session) -> None:
    code, output = session["record"]
    assert code == 0, output
    assert "Traceback" not in output
    recorded = session["recorded"]
    info = bag_info(recorded)
    store = typestore()
    assert set(info.topics) == set(DEFAULT_TOPICS.values())
    for topic in info.topics.values():
        assert topic.digest == store.hash_rihs01(topic.msgtype) and topic.definition
    envelopes = [v for _, _, v in read_bag(recorded, topics=["envelope"], required=("envelope",))]
    offline = session["offline"].envelopes
    assert len(envelopes) == len(offline)
    for got, (_, want) in zip(envelopes, offline, strict=True):
        assert_same_envelope(got, as_recorded(want))
    # the raw CDR from rclpy, written as-is, reads back as the replayed messages, per topic
    source = read_bag(BAG)
    inputs = ("/wind", "/release", "/measured_speed", "/track_occupancy")
    back = read_bag(recorded, topics=list(inputs))
    for topic in inputs:
        sent = [v for t, _, v in source if t == topic]
        got = [v for t, _, v in back if t == topic]
        assert len(got) == len(sent), topic
        for a, b in zip(got, sent, strict=True):
            assert repr(a) == repr(b)  # every field, floats exactly (NaN as nan)


def test_bag_qos_is_the_nodes_and_stamps_convert_alike() -> None:
    from hump_predictor.ros.messages import MESSAGES
    from hump_predictor.ros.qos import PROFILES

    for role, qos in (
        ("wind", PROFILES["wind"]),
        ("release", PROFILES["release"]),
        ("measured_speed", PROFILES["measured_speed"]),
        ("track_occupancy", PROFILES["track_occupancy"]),
        ("envelope", PROFILES["envelope"]),
    ):
        stored = role_qos(role)
        assert stored.depth == qos.depth, role
        assert stored.reliability.name == qos.reliability.name, role
        assert stored.durability.name == qos.durability.name, role
        assert stored.history.name == qos.history.name, role
    for seconds in (0.0, 1_767_592_822.300149918, 1.9999999999, 1e9 + 0.5, -1.0, math.nan):
        stamp = stamp_message(seconds, MESSAGES)
        assert s_to_sec_nanosec(seconds) == (stamp.sec, stamp.nanosec)
