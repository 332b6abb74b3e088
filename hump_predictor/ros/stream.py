"""Publish a synthetic yard stream over DDS: ``hump-predictor synth-stream``.

The events of a :class:`hump_predictor.synthetic.generator.SyntheticStream` are published
with their original relative timing divided by ``rate`` (1 = real time, 10 = ten times faster), on
these topics (relative names, so ``--ros-args -r __ns:=/yard`` or ``-r wind:=...`` remap
them):

- ``wind``: hump_predictor_msgs/WindObservation, BEST_EFFORT, KEEP_LAST 200, VOLATILE;
- ``release``: hump_predictor_msgs/ReleaseEvent, RELIABLE, KEEP_LAST 1000, VOLATILE;
- ``measured_speed``: hump_predictor_msgs/SpeedMeasurement, RELIABLE, KEEP_LAST 1000,
  VOLATILE;
- ``track_occupancy``: hump_predictor_msgs/TrackOccupancy, RELIABLE, KEEP_LAST 100,
  TRANSIENT_LOCAL (a node started after a report still gets the last one of every track).

These are the node's profiles (:data:`hump_predictor.interface.QOS`).  The deep reliable
queues mean a burst of releases, measurements or reports is never dropped; a subscriber
should use the same profiles (:data:`hump_predictor.ros.qos.PROFILES`).

Every event is re-stamped so that stamps follow the wall clock:
``stamp = t0_wall + (t_event - t0_stream) / rate``, where ``t0_wall`` is the wall time
[s since epoch] when publishing starts and ``t0_stream`` is the stream's ``start_s``.  At
``rate`` != 1 the stamp differences are therefore compressed too: a measurement arrives
``travel time / rate`` after its release.  The truth sidecar (``--truth-out``) keeps the
stream's own (physical) times and adds, per cut, the ``published_release_stamp_s`` and the
``rate`` so that predictions can be joined to it.

rclpy and the message packages are imported only when a stream is published, so that the
flags are checked (and a bad one refused) without loading ROS.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hump_predictor.checks import EXIT_INPUT_ERROR, InputError, in_range
from hump_predictor.interface import TOPICS, msgtype_of, to_message
from hump_predictor.params.config import PredictorConfig, load_yard
from hump_predictor.params.declarations import defaults
from hump_predictor.security.checks import Signer
from hump_predictor.security.endpoints import SIGNING_KEY_ENV, tool_signer
from hump_predictor.synthetic.generator import (
    SEASONS,
    SyntheticStream,
    generate_stream,
    write_jsonl,
)

if TYPE_CHECKING:
    from rclpy.node import Node

NODE_NAME = "synthetic_stream"
MAX_RATE = 10_000.0
MAX_JITTER_S = 4.0
JITTER_SHARE = 0.2
_POLL_S = 0.05


def wall_stamp_s(t_event_s: float, t0_stream_s: float, t0_wall_s: float, rate: float) -> float:
    """The published stamp of an event [s since epoch].

    Parameters
    ----------
    t_event_s : float
        The event's stamp in the stream [s since epoch].
    t0_stream_s : float
        Start of the stream [s since epoch].
    t0_wall_s : float
        Wall time at which publishing started [s since epoch].
    rate : float
        Speed-up factor [-], > 0.

    Returns
    -------
    float
        ``t0_wall_s + (t_event_s - t0_stream_s) / rate``.
    """
    return t0_wall_s + (t_event_s - t0_stream_s) / rate


@dataclass(frozen=True)
class PublishResult:
    """What :func:`publish_stream` sent.

    Attributes
    ----------
    wind, releases, measurements, occupancy : int
        Number of messages published on ``wind``, ``release``, ``measured_speed`` and
        ``track_occupancy``.
    t0_wall_s : float
        Wall time of the stream's start [s since epoch] (see :func:`wall_stamp_s`).
    subscriber_found : bool
        Whether ``release`` had a subscriber before the first event was published.
    acknowledged : bool
        Whether every reliable message was acknowledged by the subscribers in time.
    """

    wind: int
    releases: int
    measurements: int
    occupancy: int
    t0_wall_s: float
    subscriber_found: bool
    acknowledged: bool


def wait_until(condition: Callable[[], bool], timeout_s: float, node: Node) -> bool:
    """Poll ``condition`` (discovery runs in the middleware's threads) until it holds, at
    most ``timeout_s`` [s] or until rclpy shuts down; returns whether it held."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() >= deadline or not node.context.ok():
            return False
        time.sleep(_POLL_S)
    return True


def publish_stream(
    node: Node,
    stream: SyntheticStream,
    rate: float = 1.0,
    wait_for_subscribers_s: float = 5.0,
    ack_timeout_s: float = 5.0,
    on_start: Callable[[float], None] | None = None,
    signer: Signer | None = None,
) -> PublishResult:
    """Publish ``stream`` on ``node`` with its relative timing scaled by ``rate``.

    Parameters
    ----------
    node : rclpy.node.Node
        Creates the four publishers (see the module docstring); they are destroyed again
        before returning.
    stream : SyntheticStream
    rate : float
        Speed-up [-], in (0, 10000]: an event ``dt`` seconds into the stream is published
        ``dt / rate`` seconds after the start and stamped accordingly (:func:`wall_stamp_s`).
    wait_for_subscribers_s : float
        Longest wait for a subscriber of ``release`` before publishing [s], >= 0; after it,
        publishing goes ahead with a warning.
    ack_timeout_s : float
        Longest wait at the end for the reliable messages to be acknowledged [s], >= 0.
    on_start : callable, optional
        Called with ``t0_wall_s`` [s since epoch] just before the first event is published.
    signer : Signer, optional
        Signs every message (:mod:`hump_predictor.security`); None: unauthenticated.

    Returns
    -------
    PublishResult
    """
    from rclpy.duration import Duration

    from hump_predictor.interface import TYPE_ROLES
    from hump_predictor.ros.messages import MESSAGE_CLASSES, MESSAGES
    from hump_predictor.ros.qos import PROFILES

    rate = in_range("rate", rate, "-", 0.0, MAX_RATE, low_open=True)
    wait_s = in_range("wait_for_subscribers_s", wait_for_subscribers_s, "s", 0.0, 3600.0)
    ack_s = in_range("ack_timeout_s", ack_timeout_s, "s", 0.0, 3600.0)
    log = node.get_logger()
    roles = ("wind", "release", "measured_speed", "track_occupancy")
    publishers = {
        role: node.create_publisher(MESSAGE_CLASSES[role], TOPICS[role], PROFILES[role])
        for role in roles
    }
    release_pub = publishers["release"]
    counts = dict.fromkeys(roles, 0)
    try:
        found = wait_until(lambda: release_pub.get_subscription_count() >= 1, wait_s, node)
        if not found:
            log.warning(
                f"no subscriber on {release_pub.topic_name} after {wait_s:g} s; publishing anyway"
            )
        t0_mono, t0_wall = time.monotonic(), time.time()
        if on_start is not None:
            on_start(t0_wall)
        for event in stream.events:
            if not node.context.ok():
                log.warning("context shut down; stopping the stream")
                break
            offset_s = (event.stamp_s - stream.start_s) / rate
            delay_s = t0_mono + offset_s - time.monotonic()
            if delay_s > 0:
                time.sleep(delay_s)
            stamped = dataclasses.replace(
                event, stamp_s=wall_stamp_s(event.stamp_s, stream.start_s, t0_wall, rate)
            )
            msgtype = msgtype_of(stamped)
            role = TYPE_ROLES[msgtype]  # an event of no input role raises
            msg = to_message(stamped, MESSAGES)
            publishers[role].publish(
                msg if signer is None else signer.sign(msg, msgtype, MESSAGES)
            )
            counts[role] += 1
        timeout = Duration(nanoseconds=int(ack_s * 1e9))
        acked = True
        for role in roles[1:]:  # every reliable one waits, even after a failed one
            acked = publishers[role].wait_for_all_acked(timeout) and acked
        if not acked:
            log.warning(
                f"not every release/measurement/occupancy was acknowledged within {ack_s:g} s"
            )
    finally:
        for pub in publishers.values():
            node.destroy_publisher(pub)
    return PublishResult(
        wind=counts["wind"],
        releases=counts["release"],
        measurements=counts["measured_speed"],
        occupancy=counts["track_occupancy"],
        t0_wall_s=t0_wall,
        subscriber_found=found,
        acknowledged=acked,
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``synth-stream``, read by :func:`main` (the CLI forwards to it)."""
    parser.add_argument(
        "--duration-s",
        type=float,
        default=60.0,
        help="span of the releases [s of stream time] (default 60)",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help="speed-up: 1 = real time, 10 = ten times faster (default 1)",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--release-interval-s",
        type=float,
        default=20.0,
        help="mean time between releases [s of stream time] (default 20)",
    )
    parser.add_argument(
        "--season",
        choices=SEASONS,
        default="summer",
        help="season of the hidden truth (default summer)",
    )
    parser.add_argument(
        "--track-bearing-deg",
        type=float,
        default=180.0,
        help="direction of motion, clockwise from north [deg] (default 180, "
        "as config/hump_predictor.yaml)",
    )
    parser.add_argument(
        "--start-s", type=float, default=None, help="stream start [s since epoch] (default: now)"
    )
    parser.add_argument("--yard", help="yard file; the embedded default yard otherwise")
    parser.add_argument("--truth-out", help="write the per-cut truth to this JSON-lines file")
    parser.add_argument(
        "--signing-key",
        help=f"signing key file of this source (hump-predictor keys new); default "
        f"${SIGNING_KEY_ENV}; empty = unauthenticated messages",
    )
    parser.add_argument(
        "--wait-for-subscribers-s",
        type=float,
        default=5.0,
        help="longest wait for a release subscriber [s] (default 5)",
    )
    parser.add_argument(
        "--ros-args",
        dest="ros_args",
        nargs=argparse.REMAINDER,
        default=None,
        help="ROS arguments to the end of the line, e.g. -r __ns:=/yard",
    )


def stream_from_args(
    args: argparse.Namespace, config: PredictorConfig | None = None
) -> SyntheticStream:
    """The stream that the ``synth-stream`` flags describe.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`add_arguments` flags; ``start_s`` None means the current time.
    config : PredictorConfig, optional
        The yard (already loaded from ``--yard``) and its retarders; the defaults otherwise.

    Returns
    -------
    SyntheticStream
        Release jitter is a fifth of the interval, at most 4 s.
    """
    start_s = time.time() if args.start_s is None else args.start_s
    try:
        return generate_stream(
            start_s,
            args.duration_s,
            seed=args.seed,
            season=args.season,
            track_bearing_deg=args.track_bearing_deg,
            release_interval_s=args.release_interval_s,
            release_jitter_s=min(MAX_JITTER_S, JITTER_SHARE * args.release_interval_s),
            config=config,
        )
    except InputError as err:
        if err.field not in vars(args):
            raise
        flag = "--" + err.field.replace("_", "-")  # name the flag the user typed
        raise InputError(flag, err.value, err.unit, err.expected) from None


def run(args: argparse.Namespace) -> int:
    """Generate the stream the flags describe and publish it; returns the exit status.

    Raises :class:`~hump_predictor.checks.InputError` for a bad flag (the CLI turns it
    into exit status 2); Ctrl-C (or SIGTERM) ends the publishing cleanly with status 0.
    """
    try:
        return _run(args)
    except KeyboardInterrupt:
        print("synth-stream: interrupted", file=sys.stderr, flush=True)
        return 0


def _run(args: argparse.Namespace) -> int:
    rate = in_range("--rate", args.rate, "-", 0.0, MAX_RATE, low_open=True)
    wait_s = in_range("--wait-for-subscribers-s", args.wait_for_subscribers_s, "s", 0.0, 3600.0)
    config = (
        PredictorConfig.from_parameters(defaults(), load_yard(args.yard)) if args.yard else None
    )
    if args.truth_out:
        open(args.truth_out, "w").close()  # fail now, not after the wait for subscribers
    stream = stream_from_args(args, config)
    signer = tool_signer(args.signing_key)  # a bad key file fails before any wait

    def write_truth(t0_wall_s: float) -> None:
        if not args.truth_out:
            return
        records = stream.truth_records()
        for record, truth in zip(records, stream.truth, strict=True):
            record["published_release_stamp_s"] = wall_stamp_s(
                truth.release_stamp_s, stream.start_s, t0_wall_s, rate
            )
            record["rate"] = rate
        write_jsonl(args.truth_out, records)

    from hump_predictor.ros.session import ros_session

    # Without rclpy's handlers Ctrl-C raises KeyboardInterrupt wherever the loop is; SIGTERM
    # is treated the same way (see ros_session).
    with ros_session(NODE_NAME, args.ros_args or []) as (node, _):
        node.get_logger().info(
            f"{len(stream.releases)} releases, {len(stream.measurements)} measurements, "
            f"{len(stream.wind)} wind samples over {stream.end_s - stream.start_s:.0f} s "
            f"of stream time at rate {rate:g}"
        )
        if signer is None:
            node.get_logger().warning("no signing key: publishing unauthenticated messages")
        result = publish_stream(
            node,
            stream,
            rate=rate,
            wait_for_subscribers_s=wait_s,
            on_start=write_truth,
            signer=signer,
        )
        print(
            f"published {result.releases} releases, {result.measurements} measurements, "
            f"{result.occupancy} occupancy reports, {result.wind} wind samples",
            flush=True,
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point (``python -m hump_predictor.ros.stream``); the exit status."""
    parser = argparse.ArgumentParser(prog="synth-stream", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        return run(args)
    except (InputError, OSError) as err:
        print(f"synth-stream: error: {err}", file=sys.stderr)
        return EXIT_INPUT_ERROR


if __name__ == "__main__":
    sys.exit(main())
