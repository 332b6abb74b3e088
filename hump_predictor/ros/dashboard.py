"""The dashboard's rclpy side: subscribe to the yard's topics and feed the page's state.

The node ``hump_dashboard`` subscribes to ``envelope``, ``measured_speed``, ``wind``,
``release``, ``track_occupancy`` and ``/diagnostics`` with the node's own QoS profiles; it
publishes nothing and calls no service (a display is read-only).  Each callback reads its
message into a core value with the interface's readers and hands it to the
:class:`~hump_predictor.dashboard.server.Hub`, which applies it on the web server's loop and
pushes the result to every browser.  The executor spins in a thread of its own; the web
server (uvicorn) runs in the main thread and owns Ctrl-C and SIGTERM.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from hump_predictor_msgs.msg import (
    ReleaseEvent,
    SpeedEnvelope,
    SpeedMeasurement,
    TrackOccupancy,
    WindObservation,
)

from hump_predictor.dashboard.server import Hub, serve
from hump_predictor.interface import (
    DIAGNOSTIC_LEVELS,
    ENVELOPE_TYPE,
    QOS,
    TOPICS,
    envelope_from_msg,
    measurement_from_msg,
    occupancy_from_msg,
    release_from_msg,
    wind_from_msg,
)
from hump_predictor.ros.qos import PROFILES, qos_profile
from hump_predictor.ros.session import ros_session
from hump_predictor.security.checks import Verifier
from hump_predictor.security.endpoints import tool_verifier

NODE_NAME = "hump_dashboard"
DIAGNOSTICS_DEPTH = 50  # more than the node's publisher keeps, so a burst is not lost


def _diagnostic_statuses(msg: DiagnosticArray) -> list[tuple[str, str, str, dict[str, str]]]:
    """(name, level name, message, values) of each status of a DiagnosticArray."""
    out = []
    for s in msg.status:
        level = int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level)
        name = DIAGNOSTIC_LEVELS[level] if 0 <= level < len(DIAGNOSTIC_LEVELS) else str(level)
        out.append((s.name, name, s.message, {kv.key: kv.value for kv in s.values}))
    return out


def subscribe(
    node: Any, hub: Hub, verifier: Verifier | None, clock: Callable[[], float] = time.time
) -> list[Any]:
    """Create the dashboard's subscriptions on ``node``; returns them.

    ``verifier`` checks every envelope before it is shown (None: envelopes are shown
    unverified, and the page says so); ``clock`` gives the receive time of each message
    [s since epoch] (the wall clock).
    """

    def on_envelope(msg: SpeedEnvelope) -> None:
        now = clock()
        if verifier is not None:
            verdict = verifier.check(msg, ENVELOPE_TYPE, now)
            if verdict.refusal is not None:
                cut_id, reason = str(msg.cut_id), verdict.refusal.value
                hub.submit(lambda state: state.on_refused(cut_id, reason, now))
                return
        env = envelope_from_msg(msg)
        hub.submit(lambda state: state.on_envelope(env, now))

    subs = [
        node.create_subscription(
            SpeedEnvelope, TOPICS["envelope"], on_envelope, PROFILES["envelope"]
        )
    ]
    readers: list[tuple[type, str, Callable[[Any], Any], str]] = [
        (ReleaseEvent, "release", release_from_msg, "on_release"),
        (SpeedMeasurement, "measured_speed", measurement_from_msg, "on_measurement"),
        (WindObservation, "wind", wind_from_msg, "on_wind"),
        (TrackOccupancy, "track_occupancy", occupancy_from_msg, "on_occupancy"),
    ]
    for msg_type, role, read, method in readers:

        def callback(msg: Any, read: Callable[[Any], Any] = read, method: str = method) -> None:
            value, now = read(msg), clock()
            hub.submit(lambda state: getattr(state, method)(value, now))

        subs.append(node.create_subscription(msg_type, TOPICS[role], callback, PROFILES[role]))

    def on_diagnostics(msg: DiagnosticArray) -> None:
        statuses, now = _diagnostic_statuses(msg), clock()
        hub.submit(lambda state: state.on_diagnostics(statuses, now))

    diag_qos = qos_profile(dataclasses.replace(QOS["diagnostics"], depth=DIAGNOSTICS_DEPTH))
    subs.append(
        node.create_subscription(DiagnosticArray, TOPICS["diagnostics"], on_diagnostics, diag_qos)
    )
    return subs


def run_live(
    hub: Hub,
    host: str,
    port: int,
    ros_args: Sequence[str] = (),
    on_ready: Callable[[str], None] | None = None,
    trusted_keys: str | None = None,
) -> int:
    """Serve the dashboard on the live topics until Ctrl-C or SIGTERM; returns 0.

    Parameters
    ----------
    hub : Hub
        Holds the page's state (live mode).
    host, port : str, int
        Bind address and TCP port of the web server.
    ros_args : sequence of str
        Arguments after ``--ros-args`` (remaps, a namespace, ...).
    on_ready : callable, optional
        Called with the page's URL once the server listens.
    trusted_keys : str, optional
        The trusted-keys file envelopes are verified with; default
        ``$HUMP_PREDICTOR_TRUSTED_KEYS``; empty: none (envelopes shown unverified).
    """
    verifier = tool_verifier(trusted_keys)
    if verifier is not None:
        hub.state.verification = "envelopes verified (signature, source, key, sequence)"
    try:
        with ros_session(NODE_NAME, ros_args) as (node, executor):
            subscribe(node, hub, verifier)
            spinner = threading.Thread(target=executor.spin, name="rclpy", daemon=True)
            spinner.start()
            try:
                serve(hub, host, port, on_ready)
            finally:  # the spinning thread ends before rclpy is torn down
                executor.shutdown()
                spinner.join(timeout=5.0)
    except KeyboardInterrupt:
        pass
    return 0
