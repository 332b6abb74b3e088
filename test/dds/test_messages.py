"""hump_predictor_msgs: a round trip over real Fast DDS (the contract, every field name, type
and constant: test/unit/test_msg_contract.py).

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

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from helpers import msg_samples
from helpers.processes import stop

HELPERS = Path(__file__).parents[1] / "helpers"
DISCOVERY_TIMEOUT_S = 10.0
STARTUP_TIMEOUT_S = 30.0


QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
)


def _output(path: Path) -> str:
    return path.read_text(errors="replace") if path.exists() else "<no output>"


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
