"""hump_predictor_msgs: the interface contract, and a round trip over real Fast DDS.

The contract tests pin every field name, type and constant of the four message types.
The DDS test starts test/helpers/publish_all.py in its own process, which publishes each
type with every field set to a distinctive value; this process subscribes and checks
every field of what arrives (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and the session's
ROS_DOMAIN_ID come from conftest.py).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
import rclpy
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, WindObservation
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from helpers import msg_samples
from helpers.processes import stop

HELPERS = Path(__file__).parents[1] / "helpers"
DISCOVERY_TIMEOUT_S = 10.0
STARTUP_TIMEOUT_S = 30.0

D = "double"
S = "string"
FIELDS = {
    WindObservation: {
        "header": "std_msgs/Header",
        "speed": D,
        "direction_from": D,
        "gust": D,
    },
    ReleaseEvent: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "sequence": "uint32",
        "speed": D,
        "mass": D,
        "wagon_count": "uint16",
        "loading_state": "uint8",
        "frontal_area": D,
        "drag_coefficient": D,
    },
    SpeedMeasurement: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "detector_id": S,
        "chainage": D,
        "speed": D,
    },
    SpeedEnvelope: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "chainage_name": "sequence<string>",
        **dict.fromkeys(
            (
                "chainage",
                "speed_p05",
                "speed_p50",
                "speed_p95",
                "time_p05",
                "time_p50",
                "time_p95",
                "energy_p05",
                "energy_p50",
                "energy_p95",
                "arrival_probability",
            ),
            "sequence<double>",
        ),
        "wind_along_track": D,
        "coupling_speed_limit": D,
        "coupling_overspeed_probability": D,
        "retarder_energy_p50": D,
        "retarder_energy_p95": D,
        "catch_up_gap_p05": D,
        "season": S,
        "calibration_id": S,
        "samples": "uint32",
        "status": "uint16",
    },
}

CONSTANTS = {
    ReleaseEvent: {"LOADING_UNKNOWN": 0, "LOADING_EMPTY": 1, "LOADING_LOADED": 2},
    SpeedEnvelope: {
        "STATUS_OK": 0,
        "WIND_STALE": 1,
        "WIND_MISSING": 2,
        "UPDATED_FROM_MEASUREMENT": 4,
        "CATCH_UP_RISK": 8,
        "OVERSPEED_RISK": 16,
        "STALL_RISK": 32,
        "LOW_ARRIVAL_PROBABILITY": 64,
        "LOADING_UNKNOWN_PRIOR": 128,
        "OVERRIDE_APPLIED": 256,
    },
}

QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
)


@pytest.mark.parametrize("cls", list(FIELDS), ids=lambda c: c.__name__)
def test_fields_and_types(cls):
    assert dict(cls.get_fields_and_field_types()) == FIELDS[cls]
    # Same order as in the .msg file (the contract lists them in that order too).
    assert list(cls.get_fields_and_field_types()) == list(FIELDS[cls])


@pytest.mark.parametrize("cls", list(CONSTANTS), ids=lambda c: c.__name__)
def test_constants(cls):
    for name, value in CONSTANTS[cls].items():
        assert getattr(cls, name) == value, name
    if cls is SpeedEnvelope:
        flags = [v for k, v in CONSTANTS[cls].items() if k != "STATUS_OK"]
        assert all(v & (v - 1) == 0 for v in flags), "status flags must be single bits"
        assert sum(flags) < 2**16


def test_samples_differ_from_defaults():
    """The DDS test only proves something if no sample value equals the field's default."""
    classes = msg_samples.msg_classes()
    for type_name, fields in msg_samples.EXPECTED.items():
        assert msg_samples.mismatches(type_name, msg_samples.build(type_name)) == []
        problems = msg_samples.mismatches(type_name, classes[type_name]())
        for field in fields:
            assert any(p.startswith(f"{type_name}.{field}:") for p in problems), (
                f"sample value of {type_name}.{field} equals its default"
            )


def test_nan_survives_serialization():
    for type_name in msg_samples.EXPECTED:
        m = msg_samples.build(type_name)
        back = deserialize_message(serialize_message(m), type(m))
        assert msg_samples.mismatches(type_name, back) == []
    back = deserialize_message(serialize_message(msg_samples.build("ReleaseEvent")), ReleaseEvent)
    assert math.isnan(back.frontal_area)


def _output(path: Path) -> str:
    return path.read_text(errors="replace") if path.exists() else "<no output>"


@pytest.mark.dds
def test_all_messages_over_dds(tmp_path):
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
    prefix = f"/hump_msgs_test_{os.getpid()}_{uuid.uuid4().hex[:8]}"
    out, err = tmp_path / "publisher.out", tmp_path / "publisher.err"
    with open(out, "w") as fout, open(err, "w") as ferr:
        proc = subprocess.Popen(
            [sys.executable, str(HELPERS / "publish_all.py"), prefix, "--timeout", "90"],
            stdout=fout,
            stderr=ferr,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    def publisher_log() -> str:
        return f"\n--- publisher stdout:\n{_output(out)}\n--- publisher stderr:\n{_output(err)}"

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    node = None
    received: dict[str, object] = {}
    try:
        node = rclpy.create_node("hump_msgs_test_subscriber", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        classes = msg_samples.msg_classes()
        subs = {}
        for suffix, type_name in msg_samples.TOPICS.items():

            def callback(msg, type_name=type_name):
                received[type_name] = msg

            subs[type_name] = node.create_subscription(
                classes[type_name], f"{prefix}/{suffix}", callback, QOS
            )

        # 1. the publisher process is up
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while "ready" not in _output(out):
            assert proc.poll() is None, f"publisher exited with {proc.returncode}{publisher_log()}"
            assert time.monotonic() < deadline, f"publisher not ready{publisher_log()}"
            time.sleep(0.05)

        # 2. discovery: each subscription matched the publisher
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        while not all(s.get_publisher_count() >= 1 for s in subs.values()):
            missing = [t for t, s in subs.items() if s.get_publisher_count() < 1]
            assert time.monotonic() < deadline, (
                f"no publisher discovered within {DISCOVERY_TIMEOUT_S} s for {missing}"
                f"{publisher_log()}"
            )
            executor.spin_once(timeout_sec=0.05)

        # 3. one message of every type arrives
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        while len(received) < len(subs):
            assert proc.poll() is None, f"publisher exited with {proc.returncode}{publisher_log()}"
            assert time.monotonic() < deadline, (
                f"received only {sorted(received)} within {DISCOVERY_TIMEOUT_S} s{publisher_log()}"
            )
            executor.spin_once(timeout_sec=0.05)
        executor.remove_node(node)
        executor.shutdown()
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        rc = stop(proc)

    for type_name, msg in received.items():
        assert type(msg).__name__ == type_name
        assert msg_samples.mismatches(type_name, msg) == []
    assert math.isnan(received["ReleaseEvent"].frontal_area)
    assert math.isnan(received["SpeedEnvelope"].catch_up_gap_p05)
    assert received["SpeedEnvelope"].chainage_name[2] == "Weiche-Süd 12"
    assert rc == 0, f"publisher did not stop cleanly (exit code {rc}){publisher_log()}"
    assert "published" in _output(out), publisher_log()
