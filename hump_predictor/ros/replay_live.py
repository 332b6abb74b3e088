"""Live replay of a recorded bag over DDS: ``hump-predictor replay BAG [--rate R | --fast]``.

The recorded ``wind``, ``release``, ``measured_speed`` and ``track_occupancy`` messages are
republished, in receive order, as the CDR bytes that were recorded (nothing is re-stamped),
on the relative topics of those names (the type decides the topic, so
``--ros-args -r __ns:=/yard`` works as for the node).  Keeping the recorded stamps makes a
live replay give the envelopes the offline replay gives (``replay --offline``): the node's
future-stamp checks compare with its wall clock, and recorded stamps lie in the past, which
passes once the node runs with ``release.max_age_s: 0.0`` (no age limit); wind staleness and
the track fill are judged against the release stamp, not the clock.  One thing is judged
against the clock: whether a re-route came too late (the cut passed its parting switch), so
a live replay of an old bag refuses its re-routes (``reroute_too_late``) where the offline
replay takes them.

``--rate R`` (default 1): each message is sent ``(t - t_first) / R`` after the start, ``t``
its receive time; each topic with the node's QoS (:data:`hump_predictor.interface.QOS`: wind
best effort, events reliable, occupancy reliable and transient local).  This mimics the
yard's feed, and like the yard's feed it leaves the interleaving of messages that are close
in time on different topics to the middleware and the node's executor.

``--fast``: as fast as the node keeps up, never dropping, with the cross-topic order kept.
All four publishers are RELIABLE, KEEP_LAST 1000; ``track_occupancy`` stays
TRANSIENT_LOCAL, as the node asks for it (a volatile writer would not match its reader).
The node's single-threaded executor takes at most one message per subscription per
wake-up, so two topics with messages pending at once could be handled out of recorded order
(a wind sample after a release that preceded it, which changes that release's wind).  So
after every message the replay waits until it has been handled: it waits for the reliable
message to be acknowledged (``Publisher.wait_for_all_acked``), then calls the node's
``get_parameters`` service (``--sync-node``, default ``hump_predictor``) and waits for the
answer.  The node serves
that request only after the callbacks of the messages that arrived before it, since
subscriptions are handled before services in a wake-up.  The node's wind subscription is
best effort, so a wind sample cannot be acknowledged; it travels on the same transport just
before the service request, and in practice arrives first.  Without the service
(``--sync-node ''`` or none found) the replay pauses ``--settle-s`` after each message
instead, which is only as good as the pause is long.  Nothing on the node side was changed
for this; an exact guarantee would need the node to report what it has handled.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

from hump_predictor.bags.reader import RawRecord, read_raw
from hump_predictor.checks import InputError, in_range
from hump_predictor.interface import INPUT_ROLES, QOS, TOPICS, TYPE_ROLES, Reliability
from hump_predictor.ros.stream import wait_until

NODE_NAME = "hump_predictor_replay"
MAX_RATE = 100_000.0
DISCOVERY_SETTLE_S = 0.5  # after matching: lets the node's best-effort reader match us too


@dataclass(frozen=True)
class LiveReplayResult:
    """What :func:`publish_records` sent.

    Attributes
    ----------
    counts : dict of str to int
        Messages published per role.
    wall_s : float
        Time from the first to the last message [s].
    span_s : float
        Recorded time covered [s].
    synced : bool
        Whether ``--fast`` paced itself on the node's service (False: pauses).
    acknowledged : bool
        Whether every reliable message was acknowledged.
    """

    counts: dict[str, int]
    wall_s: float
    span_s: float
    synced: bool
    acknowledged: bool


class _Sync:
    """The barrier of ``--fast``: the node's get_parameters service, or a pause."""

    def __init__(
        self, node: Any, executor: Any, sync_node: str, settle_s: float, timeout_s: float
    ) -> None:
        from rcl_interfaces.srv import GetParameters

        self.node, self.executor = node, executor
        self.settle_s, self.timeout_s = settle_s, timeout_s
        self.client = None
        self.request = GetParameters.Request(names=[])
        if sync_node:
            self.client = node.create_client(GetParameters, f"{sync_node}/get_parameters")
            if not self.client.wait_for_service(timeout_sec=timeout_s):
                node.get_logger().warning(
                    f"no service {self.client.srv_name}; pacing with {settle_s:g} s pauses"
                )
                node.destroy_client(self.client)
                self.client = None

    @property
    def synced(self) -> bool:
        return self.client is not None

    def __call__(self) -> None:
        if self.client is None:
            time.sleep(self.settle_s)
            return
        future = self.client.call_async(self.request)
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout_s)
        if not future.done():
            future.cancel()
            self.node.get_logger().warning(
                f"{self.client.srv_name} did not answer within {self.timeout_s:g} s; going on"
            )


def publish_records(
    node: Any,
    executor: Any,
    records: list[RawRecord],
    *,
    fast: bool,
    rate: float = 1.0,
    wait_for_subscribers_s: float = 10.0,
    subscribers: int = 1,
    sync_node: str = "hump_predictor",
    settle_s: float = 0.02,
    ack_timeout_s: float = 10.0,
) -> LiveReplayResult:
    """Publish recorded input messages on ``node`` (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
    executor : rclpy.executors.Executor
        Holds ``node``; spun for the sync service's answers.
    records : list of RawRecord
        In receive order; only the four input types are published.
    fast : bool
        ``--fast`` (paced on the node) instead of the recorded timing.
    rate : float
        Speed-up of the recorded timing [-], in (0, 100000]; ignored with ``fast``.
    wait_for_subscribers_s : float
        Longest wait for ``subscribers`` subscriptions to every published topic [s].
    subscribers : int
        Subscriptions to wait for per topic, >= 1 (2 with a recorder beside the node).
    sync_node : str
        Node whose ``get_parameters`` service paces ``fast``; '' for pauses.
    settle_s : float
        Pause after each message in ``fast`` without a sync service [s].
    ack_timeout_s : float
        Longest wait for an acknowledgement or an answer [s].

    Returns
    -------
    LiveReplayResult
    """
    from rclpy.duration import Duration

    from hump_predictor.ros.messages import MESSAGE_CLASSES
    from hump_predictor.ros.qos import PROFILES, qos_profile

    records = [r for r in records if TYPE_ROLES.get(r.msgtype) in INPUT_ROLES]
    # --fast: every topic reliable and as deep as the events' (KEEP_LAST 1000), wind too
    deep = {
        role: dataclasses.replace(
            QOS[role], reliability=Reliability.RELIABLE, depth=QOS["release"].depth
        )
        for role in INPUT_ROLES
    }
    qos = {role: qos_profile(deep[role]) if fast else PROFILES[role] for role in INPUT_ROLES}
    used = sorted({TYPE_ROLES[r.msgtype] for r in records}, key=INPUT_ROLES.index)
    publishers = {
        role: node.create_publisher(MESSAGE_CLASSES[role], TOPICS[role], qos[role])
        for role in used
    }
    log = node.get_logger()
    timeout = Duration(nanoseconds=int(ack_timeout_s * 1e9))
    counts: Counter[str] = Counter()
    acked = True
    sync = None
    try:
        matched = wait_until(
            lambda: all(p.get_subscription_count() >= subscribers for p in publishers.values()),
            wait_for_subscribers_s,
            node,
        )
        if not matched:
            missing = [
                p.topic_name
                for p in publishers.values()
                if p.get_subscription_count() < subscribers
            ]
            log.warning(
                f"fewer than {subscribers} subscriber(s) on {missing} after "
                f"{wait_for_subscribers_s:g} s; publishing anyway"
            )
        if fast:
            sync = _Sync(node, executor, sync_node, settle_s, ack_timeout_s)
        time.sleep(DISCOVERY_SETTLE_S)
        first_ns = records[0].time_ns if records else 0
        t0 = time.monotonic()
        for record in records:
            if not node.context.ok():
                log.warning("context shut down; stopping the replay")
                break
            role = TYPE_ROLES[record.msgtype]
            publisher = publishers[role]
            if not fast:
                delay_s = t0 + (record.time_ns - first_ns) * 1e-9 / rate - time.monotonic()
                if delay_s > 0:
                    time.sleep(delay_s)
            publisher.publish(record.data)
            counts[role] += 1
            if sync is not None:  # --fast
                sync()
        wall_s = time.monotonic() - t0
        for role, publisher in publishers.items():
            if role != "wind" or fast:
                acked = publisher.wait_for_all_acked(timeout) and acked
        if not acked:
            log.warning(f"not every message was acknowledged within {ack_timeout_s:g} s")
    finally:
        for publisher in publishers.values():
            node.destroy_publisher(publisher)
    span_s = (records[-1].time_ns - records[0].time_ns) * 1e-9 if records else 0.0
    return LiveReplayResult(dict(counts), wall_s, span_s, bool(sync and sync.synced), acked)


def run(args: argparse.Namespace) -> int:
    """``hump-predictor replay BAG [--rate R | --fast]``; returns the exit status (0).

    Raises InputError for a bad flag or bag (the CLI makes it exit status 2); Ctrl-C or
    SIGTERM end the replay cleanly with status 0.
    """
    offline_only = [
        flag
        for flag, given in (("--params", args.params), ("--out", args.out), ("--csv", args.csv))
        if given
    ]
    if offline_only:
        raise InputError(
            offline_only[0],
            getattr(args, offline_only[0][2:]),
            "-",
            "with --offline only (the live node has its own parameters)",
        )
    rate = (
        1.0
        if args.rate is None
        else in_range("--rate", args.rate, "-", 0.0, MAX_RATE, low_open=True)
    )
    wait_s = in_range("--wait-for-subscribers-s", args.wait_for_subscribers_s, "s", 0.0, 3600.0)
    settle_s = in_range("--settle-s", args.settle_s, "s", 0.0, 10.0)
    if not 1 <= args.subscribers <= 100:
        raise InputError("--subscribers", args.subscribers, "-", "an integer in [1, 100]")
    records = read_raw(args.bag, topics=list(INPUT_ROLES), required=("release",))
    try:
        return _run(args, records, rate, wait_s, settle_s)
    except KeyboardInterrupt:
        print("replay: interrupted", file=sys.stderr, flush=True)
        return 0


def _run(
    args: argparse.Namespace, records: list[RawRecord], rate: float, wait_s: float, settle_s: float
) -> int:
    from hump_predictor.ros.session import ros_session

    with ros_session(NODE_NAME, args.ros_args or []) as (node, executor):
        result = publish_records(
            node,
            executor,
            records,
            fast=args.fast,
            rate=rate,
            wait_for_subscribers_s=wait_s,
            subscribers=args.subscribers,
            sync_node=args.sync_node,
            settle_s=settle_s,
        )
        counts = result.counts
        mode = (
            ("fast, paced on the node" if result.synced else "fast, paced by pauses")
            if args.fast
            else f"rate {rate:g}"
        )
        print(
            f"published {counts.get('wind', 0)} wind, {counts.get('release', 0)} release, "
            f"{counts.get('measured_speed', 0)} measured_speed, "
            f"{counts.get('track_occupancy', 0)} track_occupancy messages "
            f"({result.span_s:.0f} s recorded) in {result.wall_s:.2f} s ({mode})",
            flush=True,
        )
    return 0
