"""Record yard topics to a rosbag2 bag: ``hump-predictor record OUT --topics ...``.

Each topic is subscribed RAW (``create_subscription(..., raw=True)`` hands over the
serialised CDR bytes), and the bytes are written unchanged with rosbags' writer, each at its
receive time (this node's clock, ns since epoch), as ``ros2 bag record`` does.  The type of
a topic follows from its last name component: ``wind`` (WindObservation), ``release``
(ReleaseEvent), ``measured_speed`` (SpeedMeasurement), ``track_occupancy``
(TrackOccupancy), ``envelope`` (SpeedEnvelope); all five are recorded by default.  The QoS
is the node's (:data:`hump_predictor.interface.QOS`) and is stored as the offered QoS of the
topic.  ``track_occupancy`` and ``envelope`` are TRANSIENT_LOCAL: a recorder that joins late
also gets the last report of every track and the node's last 50 envelopes, stamped with the
time they reached it.

Verification: the bytes are recorded as received, authentication fields included, so a
recorded day stays verifiable (``hump-predictor keys verify BAG --trusted FILE``).  With a
trusted-keys file (``--trusted-keys``, default ``$HUMP_PREDICTOR_TRUSTED_KEYS``) the recorder
also checks every envelope as it arrives, as a display does, and reports the counts by
reason when it stops; a refused envelope is still recorded (the bag is the evidence).

Names are relative, so ``--ros-args -r __ns:=/yard`` records ``/yard/wind`` etc.; the bag
stores the fully qualified names.  Recording stops on Ctrl-C, SIGTERM or after
``--duration-s``, with exit status 0 and a closed bag; the bag appears at OUT only then
(:class:`hump_predictor.bags.writer.BagWriter` writes atomically).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from hump_predictor.bags.records import STORAGES
from hump_predictor.bags.writer import BagWriter, check_new_path, role_qos
from hump_predictor.checks import EXIT_INPUT_ERROR, InputError, in_range
from hump_predictor.interface import ENVELOPE_TYPE, ROLE_TYPES, ROLES
from hump_predictor.security.checks import Verifier
from hump_predictor.security.endpoints import TRUSTED_KEYS_ENV, tool_verifier

NODE_NAME = "hump_predictor_recorder"
_SPIN_S = 0.1


def role_of(topic: str) -> str:
    """The role (and so the type and QoS) of a topic name: its last name component."""
    role = topic.rstrip("/").rsplit("/", 1)[-1]
    if role not in ROLES:
        raise InputError(
            "--topics", topic, "-", f"a topic whose last name component is one of {list(ROLES)}"
        )
    return role


class Recorder:
    """Raw subscriptions of ``topics`` on ``node`` that write into ``writer``.

    Parameters
    ----------
    node : rclpy.node.Node
    writer : BagWriter
        Open; every topic is registered with its type, definition, hash and QoS.
    topics : sequence of str
    verifier : Verifier, optional
        Checks every envelope as it is recorded (counts in ``verifier.counters``); None:
        envelopes are recorded unchecked.
    """

    def __init__(
        self,
        node: Any,
        writer: BagWriter,
        topics: Sequence[str],
        verifier: Verifier | None = None,
    ) -> None:
        from hump_predictor.ros.messages import MESSAGE_CLASSES
        from hump_predictor.ros.qos import PROFILES

        self.node = node
        self.writer = writer
        self.verifier = verifier
        self.counts: dict[str, int] = {}
        self.subscriptions: list[Any] = []
        for topic in topics:
            role = role_of(topic)
            name = node.resolve_topic_name(topic)  # fully qualified, after remapping
            if name in self.counts:
                raise InputError("--topics", topic, "-", "each topic once")
            # stored as the node offers it: both come from interface.QOS
            writer.add_topic(name, ROLE_TYPES[role], [role_qos(role)])
            self.counts[name] = 0
            self.subscriptions.append(
                node.create_subscription(
                    MESSAGE_CLASSES[role],
                    topic,
                    self._callback(name, MESSAGE_CLASSES[role] if role == "envelope" else None),
                    PROFILES[role],
                    raw=True,
                )
            )

    def _callback(self, topic_name: str, envelope_class: Any = None) -> Callable[[bytes], None]:
        from rclpy.serialization import deserialize_message

        clock = self.node.get_clock()
        verifier = self.verifier if envelope_class is not None else None

        def write(data: bytes) -> None:
            now_ns = clock.now().nanoseconds
            self.writer.write_raw(topic_name, now_ns, data)
            self.counts[topic_name] += 1
            if verifier is not None:
                msg = deserialize_message(data, envelope_class)
                verifier.check(msg, ENVELOPE_TYPE, now_ns * 1e-9)

        return write

    @property
    def topic_names(self) -> list[str]:
        """The fully qualified names being recorded."""
        return list(self.counts)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``record``."""
    parser.add_argument("out", help="bag directory to create (must not exist)")
    parser.add_argument(
        "--topics",
        nargs="+",
        default=list(ROLES),
        help=f"topics to record (default: {' '.join(ROLES)})",
    )
    parser.add_argument(
        "--storage", choices=STORAGES, default="mcap", help="rosbag2 storage (default mcap)"
    )
    parser.add_argument(
        "--duration-s",
        type=float,
        default=None,
        help="stop after this many seconds (default: until Ctrl-C/SIGTERM)",
    )
    parser.add_argument(
        "--trusted-keys",
        default=None,
        help=f"trusted-keys file to check every envelope with as it is recorded (default "
        f"${TRUSTED_KEYS_ENV}; empty: envelopes recorded unchecked)",
    )
    parser.add_argument(
        "--ros-args",
        dest="ros_args",
        nargs=argparse.REMAINDER,
        default=None,
        help="ROS arguments to the end of the line, e.g. -r __ns:=/yard",
    )


def run(args: argparse.Namespace) -> int:
    """Record until Ctrl-C, SIGTERM or ``--duration-s``; returns the exit status (0)."""
    check_new_path(args.out)
    for topic in args.topics:
        role_of(topic)
    duration = (
        None
        if args.duration_s is None
        else in_range("--duration-s", args.duration_s, "s", 0.0, 30 * 86_400.0, low_open=True)
    )
    from hump_predictor.ros.session import ros_session

    stop = threading.Event()  # a flag, not an exception: a write is never cut in half
    verifier = tool_verifier(args.trusted_keys)  # a bad key file fails before recording
    with ros_session(NODE_NAME, args.ros_args or [], on_signal=stop.set) as (node, executor):
        with BagWriter(args.out, args.storage) as writer:
            recorder = Recorder(node, writer, args.topics, verifier)
            print(f"recording {' '.join(recorder.topic_names)} to {args.out}", flush=True)
            deadline = None if duration is None else time.monotonic() + duration
            while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
                executor.spin_once(timeout_sec=_SPIN_S)
            for subscription in recorder.subscriptions:
                node.destroy_subscription(subscription)
        counts = ", ".join(f"{n} {c}" for n, c in recorder.counts.items())
        print(
            f"recorded {sum(recorder.counts.values())} messages ({counts}) to {args.out}",
            flush=True,
        )
        if verifier is None:
            print("envelopes not checked (no trusted-keys file)", flush=True)
        else:
            checked = ", ".join(f"{k} {v}" for k, v in verifier.summary().items()) or "none"
            print(f"envelopes checked: {checked}", flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``hump-predictor record``; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="hump-predictor record", description=__doc__.splitlines()[0]
    )
    add_arguments(parser)
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        return run(args)
    except (InputError, OSError) as err:
        print(f"record: error: {err}", file=sys.stderr)
        return EXIT_INPUT_ERROR


if __name__ == "__main__":
    sys.exit(main())
