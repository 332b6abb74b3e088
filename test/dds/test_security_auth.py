"""Authenticated messages against a stranger on the node's DDS domain (issue 16, EN 50159).

A running node with the session's keys (helpers/keys.py), an authorised yard client that also
acts as the display (it signs its inputs and verifies every envelope), and a stranger in its
own process (``python test_security_auth.py stranger ...``) with no keys of the yard: it has
keys of its own, and it captures and replays the genuine traffic it sees.  It tries every
EN 50159 threat:

=====================  ==============================================  ===================
threat                 attempt                                         refused as
=====================  ==============================================  ===================
insertion              unsigned release, wind, measurement, occupancy  unauthenticated
masquerade             its own key under the yard's source and key id  bad_signature
masquerade             its own source id                               unknown_source
masquerade             the yard's source id, a key id of its own       unknown_key
corruption             a captured release and wind, one field changed  bad_signature
repetition             a captured release and wind, unchanged          replayed
deletion (suppress)    sequence n sent before the genuine release n    (n is answered)
resequencing           a genuine release held back, sent after n+1     out_of_order
delay                  a genuine release held back 200 s               stale
delay                  a genuine release stamped 60 s ahead            future
forged envelope        unsigned, its own key, tampered, replayed       at the display
=====================  ==============================================  ===================

Required (and asserted): 0 stranger messages used (the node's ``auth_accepted`` is exactly
the authorised count, envelopes only for genuine cuts), every attempt counted by its reason,
and the authorised stream answered with the same envelopes as a node without authentication.
The held-back messages are genuine ones the test signs with the yard's key and hands to the
stranger: that is what a man in the middle who intercepted them would hold.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers.envelopes import assert_same_envelope
from helpers.params import write_params
from helpers.releases import release

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = 400
WIND = ((3.0, 0.0, 4.0), (3.5, 10.0, 5.0), (4.0, 350.0, 5.5))
"""Genuine wind samples: speed [m/s], direction from [deg], gust [m/s] (a headwind)."""
GENUINE = (1, 2, 3, 4, 6)
"""Release sequences the authorised source publishes (5 is held back, as intercepted)."""
NODE_REFUSALS = {
    "unauthenticated": 4,
    "bad_signature": 3,
    "unknown_source": 1,
    "unknown_key": 1,
    "replayed": 2,
    "out_of_order": 1,
    "stale": 1,
    "future": 1,
}
DISPLAY_REFUSALS = {"unauthenticated": 1, "bad_signature": 2, "replayed": 1}
STRANGER_CUTS = ("FAKE_UNSIGNED", "FAKE_SELF", "FAKE_SOURCE", "FAKE_KEY")
KEYLESS = {"HUMP_PREDICTOR_SIGNING_KEY": "", "HUMP_PREDICTOR_TRUSTED_KEYS": ""}


def diag(client, name: str = "security") -> dict[str, str]:
    values = client.diagnostic_values()
    found = [v for k, v in values.items() if k.endswith(f": {name}")]
    return found[0] if found else {}


class Stranger:
    """The stranger process, with no yard keys in its environment."""

    def __init__(self, mode: str, plan: dict) -> None:
        env = {**os.environ, **KEYLESS}
        path = os.pathsep.join(p for p in (str(ROOT / "test"), env.get("PYTHONPATH")) if p)
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "stranger", mode, json.dumps(plan)],
            env={**env, "PYTHONPATH": path},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def wait_line(self, text: str, timeout_s: float = 60.0) -> None:
        """Until the stranger prints ``text`` (it reads nothing from us)."""
        deadline = time.monotonic() + timeout_s
        assert self.proc.stdout is not None
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            if line.strip() == text:
                return
        raise AssertionError(f"the stranger never said {text!r}: {self.proc.stderr.read()}")

    def report(self, timeout_s: float = 90.0) -> dict:
        try:
            out, err = self.proc.communicate(timeout=timeout_s)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.communicate()
        assert self.proc.returncode == 0, err
        return json.loads(out.strip().splitlines()[-1])


def held_back(client, sequence: int, stamp_s: float) -> str:
    """A genuine release, signed by the yard source but not published: base64 CDR."""
    from rclpy.serialization import serialize_message

    from hump_predictor.interface import RELEASE_TYPE, to_message
    from hump_predictor.ros.messages import MESSAGES

    msg = to_message(release(sequence, stamp_s), MESSAGES)
    client.signer.sign(msg, RELEASE_TYPE, MESSAGES)
    return base64.b64encode(serialize_message(msg)).decode()


def run_stream(client, t0: float, on_release=None) -> None:
    """The authorised stream: three wind samples, then each release of GENUINE, each
    waited for until its envelope comes (``on_release(sequence)`` after each)."""
    from hump_predictor.interface import to_message
    from hump_predictor.ros.messages import MESSAGES
    from hump_predictor.service.events import WindSample

    for i, (speed, direction, gust) in enumerate(WIND):
        client.wind_pub.publish(
            to_message(WindSample(t0 + i, "anemometer_1", speed, direction, gust), MESSAGES)
        )
        client.spin_for(0.2)
    for n in GENUINE:
        client.release_pub.publish(to_message(release(n, t0 + 5.0 + n), MESSAGES))
        assert client.spin_until(lambda n=n: any(e.cut_id == f"C{n}" for e in client.envelopes))
        if on_release is not None:
            on_release(n)


@pytest.fixture
def node_and_client(ros, tmp_path: Path):
    from hump_predictor.ros.client import NodeProcess, YardClient

    started = []

    def start(overrides: dict, **client_keys: str):
        params = write_params(
            tmp_path / f"params{len(started)}.yaml",
            {"ensemble.samples": SAMPLES, "release.max_age_s": 0.0, **overrides},
        )
        node = NodeProcess(params)
        client = YardClient(f"yard{len(started)}", **client_keys)
        started.append((node, client))
        client.wait_for_node()
        return node, client

    def stop(node, client) -> None:
        started.remove((node, client))
        client.close()
        code, output = node.stop()
        assert code == 0 and "Traceback" not in output, output

    start.stop = stop  # type: ignore[attr-defined]
    yield start
    for node, client in list(started):
        stop(node, client)


def test_a_stranger_tries_every_threat_and_none_of_its_messages_is_used(node_and_client) -> None:
    from hump_predictor.interface import envelope_from_msg

    node, client = node_and_client({})
    assert client.signer is not None and client.verifier is not None
    t0 = time.time() - 20.0  # every stamp in the past (future: > 5 s ahead)
    stranger = Stranger("attack", {"releases": 3, "envelopes": 3, "winds": len(WIND)})
    stranger.wait_line("listening")
    # the stranger's readers match the yard's writers (the node's did already)
    assert client.spin_until(
        lambda: (
            client.wind_pub.get_subscription_count() >= 2
            and client.release_pub.get_subscription_count() >= 2
        ),
        30.0,
    )
    client.spin_for(0.5)

    held: dict[str, str] = {}

    def between(n: int) -> None:
        if n == 3:  # the stranger has what it waits for: its attacks run now
            report = stranger.report()
            between.report = report  # type: ignore[attr-defined]
            # a stranger that sent sequence 4 first did not take it from the yard
            assert set(report["sent"]) >= {"release 4 unsigned", "release 4 own key"}
        if n == 4:
            held["out_of_order"] = held_back(client, 5, t0 + 5.0 + 5)

    run_stream(client, t0, between)
    report = between.report  # type: ignore[attr-defined]
    assert report["captured"] == {"release": 3, "envelope": 3, "wind": len(WIND)}
    now = time.time()
    held["stale"] = held_back(client, 7, now - 200.0)
    held["future"] = held_back(client, 8, now + 60.0)
    late = Stranger(
        "deliver", {"messages": [held[k] for k in ("out_of_order", "stale", "future")]}
    )
    assert late.report()["delivered"] == 3
    client.spin_until(lambda: diag(client).get("auth_refused.future") == "1", 10.0)
    client.spin_for(1.5)  # one more diagnostics period

    # 0 stranger messages used: only the genuine cuts got envelopes, and the node accepted
    # exactly the authorised messages
    assert sorted({e.cut_id for e in client.envelopes}) == [f"C{n}" for n in GENUINE]
    security = diag(client)
    assert security["level"] == "0", security  # OK: authentication required
    assert security["require_authentication"] == "true"
    assert int(security["auth_accepted"]) == len(WIND) + len(GENUINE)
    assert int(security["unauthenticated_accepted"]) == 0
    # every attempt counted by its reason, and the deletion of 5 as a gap
    got = {
        k.removeprefix("auth_refused."): int(v)
        for k, v in security.items()
        if k.startswith("auth_refused.")
    }
    assert got == {**dict.fromkeys(got, 0), **NODE_REFUSALS}, security
    assert security["auth_sequence_gaps"] == "1" and security["auth_sequence_missing"] == "1"
    # the forged envelopes never reached the display's list
    display = {
        k.removeprefix("auth_refused."): v
        for k, v in client.verifier.counters.items()
        if k.startswith("auth_refused.")
    }
    assert display == DISPLAY_REFUSALS
    assert client.verifier.counters["auth_accepted"] == len(GENUINE)
    assert {m.cut_id for m, _ in client.refused_envelopes} >= {"FORGED_UNSIGNED"}
    assert report["own_envelopes"] == []  # the stranger's releases: no envelope, ever
    signed = {e.cut_id: envelope_from_msg(e) for e in client.envelopes}
    assert all(len(e.auth_code) == 64 for e in client.envelopes)
    node_and_client.stop(node, client)

    # the same authorised stream, same stamps, to a node without authentication
    _, plain = node_and_client(
        {
            "security.require_authentication": False,
            "security.trusted_keys_file": "",
            "security.signing_key_file": "",
        },
        signing_key="",
        trusted_keys="",
    )
    assert plain.signer is None and plain.verifier is None
    run_stream(plain, t0)
    unsigned = {e.cut_id: envelope_from_msg(e) for e in plain.envelopes}
    assert sorted(unsigned) == sorted(signed)
    for cut_id, envelope in signed.items():
        assert_same_envelope(envelope, unsigned[cut_id])
    assert all(len(e.auth_code) == 0 for e in plain.envelopes)
    total = str(len(WIND) + len(GENUINE))
    plain.spin_until(lambda: diag(plain).get("unauthenticated_accepted") == total, 5.0)
    warn = diag(plain)
    assert warn["level"] == "1" and "unauthenticated messages accepted" in warn["message"]
    assert int(warn["unauthenticated_accepted"]) == len(WIND) + len(GENUINE)


def test_external_lifecycle_control_refused(node_and_client) -> None:
    """``lifecycle.external_control: false``: the node came up active by itself (autostart)
    and refuses every change_state request, counting each."""
    _, client = node_and_client({"lifecycle.external_control": False})
    for label in ("deactivate", "shutdown", "deactivate"):
        assert client.transition(label) is False
    assert client.state() == "active"
    client.release_pub.publish(_release_msg(11))
    assert client.spin_until(lambda: any(e.cut_id == "C11" for e in client.envelopes))
    assert client.spin_until(lambda: diag(client).get("lifecycle_refused") == "3", 5.0)


def test_external_lifecycle_control_needs_autostart(tmp_path: Path) -> None:
    from helpers.processes import node_argv

    params = write_params(
        tmp_path / "params.yaml", {"lifecycle.external_control": False, "autostart": False}
    )
    out = subprocess.run(node_argv(params), capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    assert "lifecycle.external_control" in out.stderr and "autostart" in out.stderr


def _release_msg(sequence: int):
    from hump_predictor.interface import to_message
    from hump_predictor.ros.messages import MESSAGES

    return to_message(release(sequence, time.time()), MESSAGES)


# -- the stranger (run as a script) --------------------------------------------------------------
def stranger(mode: str, plan: dict) -> int:
    """``attack``: capture genuine traffic, then every attack; ``deliver``: publish the
    held-back messages.  Prints a JSON report on its last line."""
    import rclpy
    from hump_predictor_msgs.msg import (
        ReleaseEvent,
        SpeedEnvelope,
        SpeedMeasurement,
        TrackOccupancy,
        WindObservation,
    )
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message, serialize_message

    from hump_predictor.interface import ENVELOPE_TYPE, RELEASE_TYPE, TOPICS, to_message
    from hump_predictor.ros.messages import MESSAGES
    from hump_predictor.ros.qos import PROFILES
    from hump_predictor.security.checks import Signer
    from hump_predictor.security.endpoints import tool_signer
    from hump_predictor.security.keys import generate
    from hump_predictor.service.events import Measurement, Occupancy, WindSample

    assert tool_signer() is None  # no yard key in this process
    rclpy.init()
    node = Node("stranger")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    classes = {
        "wind": WindObservation,
        "release": ReleaseEvent,
        "measured_speed": SpeedMeasurement,
        "track_occupancy": TrackOccupancy,
        "envelope": SpeedEnvelope,
    }
    pubs = {r: node.create_publisher(c, TOPICS[r], PROFILES[r]) for r, c in classes.items()}
    captured: dict[str, list[bytes]] = {"release": [], "envelope": [], "wind": []}
    for role in captured:
        node.create_subscription(
            classes[role], TOPICS[role], captured[role].append, PROFILES[role], raw=True
        )

    def spin(seconds: float, until=lambda: False) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not until():
            executor.spin_once(timeout_sec=0.05)
        return until()

    report: dict = {}
    try:
        # the node's readers match ours, and the yard's writers are in the graph (ours too)
        spin(
            30.0,
            lambda: (
                pubs["release"].get_subscription_count() > 0
                and pubs["envelope"].get_subscription_count() > 0
                and all(
                    node.count_publishers(TOPICS[r]) >= 2 for r in ("wind", "release", "envelope")
                )
            ),
        )
        spin(0.5)
        if mode == "deliver":
            for text in plan["messages"]:
                pubs["release"].publish(base64.b64decode(text))
                spin(0.3)
            report["delivered"] = len(plan["messages"])
            return 0
        print("listening", flush=True)
        assert spin(
            60.0,
            lambda: (
                len(captured["release"]) >= plan["releases"]
                and len(captured["envelope"]) >= plan["envelopes"]
                and len(captured["wind"]) >= plan["winds"]
            ),
        ), {k: len(v) for k, v in captured.items()}
        report["captured"] = {k: len(v) for k, v in captured.items()}
        # what it caught of the yard's traffic (its own messages come back to it later)
        genuine = {k: list(v) for k, v in captured.items()}
        now = time.time()
        sent: list[str] = []

        def send(label: str, role: str, msg) -> None:
            pubs[role].publish(msg)
            sent.append(label)
            spin(0.15)

        own_yard = Signer(generate("yard", "test1"))  # the yard's ids, its own key
        own_source = Signer(generate("stranger", "test1"))
        own_key = Signer(generate("yard", "rogue"))
        node_key = Signer(generate("hump_predictor", "test1"))
        wind = to_message(WindSample(now, "anemometer_1", 15.0, 180.0, 20.0), MESSAGES)
        # insertion, and an attempt to take the yard's next sequence number (4)
        send("release 4 unsigned", "release", _stranger_release(4, "FAKE_UNSIGNED", now))
        send("wind unsigned", "wind", wind)
        send(
            "measurement unsigned",
            "measured_speed",
            to_message(Measurement(now, "C1", "radar_1", 60.0, 9.0), MESSAGES),
        )
        send(
            "occupancy unsigned",
            "track_occupancy",
            to_message(Occupancy(now, "3", 10.0, 30), MESSAGES),
        )
        # masquerade with keys of its own
        for label, signer, cut in (
            ("release 4 own key", own_yard, "FAKE_SELF"),
            ("release own source", own_source, "FAKE_SOURCE"),
            ("release own key id", own_key, "FAKE_KEY"),
        ):
            msg = _stranger_release(4, cut, now)
            send(label, "release", signer.sign(msg, RELEASE_TYPE, MESSAGES))
        # corruption: a captured genuine message with one field changed
        tampered = deserialize_message(genuine["release"][1], ReleaseEvent)
        tampered.speed = 2.5
        send("release tampered", "release", tampered)
        tampered_wind = deserialize_message(genuine["wind"][-1], WindObservation)
        tampered_wind.speed = 25.0
        send("wind tampered", "wind", tampered_wind)
        # repetition: captured genuine messages, unchanged
        send("release replayed", "release", genuine["release"][2])
        send("wind replayed", "wind", genuine["wind"][-1])
        # forged envelopes to the displays
        envelope = deserialize_message(genuine["envelope"][0], SpeedEnvelope)
        forged = deserialize_message(serialize_message(envelope), SpeedEnvelope)
        forged.cut_id, forged.source_id, forged.key_id = "FORGED_UNSIGNED", "", ""
        forged.auth_code = []
        send("envelope unsigned", "envelope", forged)
        own = deserialize_message(serialize_message(envelope), SpeedEnvelope)
        own.cut_id, own.sequence = "FORGED_OWN_KEY", 1000
        send("envelope own key", "envelope", node_key.sign(own, ENVELOPE_TYPE, MESSAGES))
        changed = deserialize_message(genuine["envelope"][1], SpeedEnvelope)
        changed.speed_p95 = [v * 0.5 for v in changed.speed_p95]
        send("envelope tampered", "envelope", changed)
        send("envelope replayed", "envelope", genuine["envelope"][2])
        spin(1.0)
        report["sent"] = sent
        own_cuts = set(STRANGER_CUTS)
        report["own_envelopes"] = sorted(
            {
                e.cut_id
                for e in (deserialize_message(d, SpeedEnvelope) for d in captured["envelope"])
                if e.cut_id in own_cuts
            }
        )
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        print(json.dumps(report), flush=True)
    return 0


def _stranger_release(sequence: int, cut_id: str, stamp_s: float):
    from hump_predictor.interface import to_message
    from hump_predictor.ros.messages import MESSAGES

    return to_message(release(sequence, stamp_s, cut_id=cut_id), MESSAGES)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="test_security_auth.py")
    parser.add_argument("role", choices=["stranger"])
    parser.add_argument("mode", choices=["attack", "deliver"])
    parser.add_argument("plan", type=json.loads)
    args = parser.parse_args()
    sys.exit(stranger(args.mode, args.plan))
