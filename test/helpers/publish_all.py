"""Publish one sample of each hump_predictor_msgs type, over and over (test helper).

Usage: python publish_all.py TOPIC_PREFIX [--period S] [--timeout S]

Publishes the messages of msg_samples.EXPECTED on TOPIC_PREFIX/<suffix> with reliable QoS
every --period seconds until it receives SIGTERM/SIGINT or --timeout seconds have passed
(so it never outlives a test that forgot it). Prints "ready" once its publishers exist.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from msg_samples import TOPICS, build

QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("prefix")
    parser.add_argument("--period", type=float, default=0.05)
    parser.add_argument("--timeout", type=float, default=60.0)
    args = parser.parse_args()

    stop = False

    def on_signal(signum, frame):
        nonlocal stop
        stop = True

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    node = None
    try:
        node = rclpy.create_node("hump_msgs_test_publisher", context=context)
        pubs = []
        for suffix, type_name in TOPICS.items():
            sample = build(type_name)
            pubs.append(
                (node.create_publisher(type(sample), f"{args.prefix}/{suffix}", QOS), sample)
            )
        print("ready", flush=True)
        deadline = time.monotonic() + args.timeout
        count = 0
        while not stop and time.monotonic() < deadline:
            for pub, sample in pubs:
                pub.publish(sample)
            count += 1
            time.sleep(args.period)
        print(f"published {count} rounds", flush=True)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == "__main__":
    sys.exit(main())
