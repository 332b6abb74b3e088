"""The yard's side of hump_predictor_node, for the demo, the benchmarks and the tests.

``NodeProcess`` starts ``python -m hump_predictor.ros.node`` in its own process, on a
parameter file or on the declared defaults; ``YardClient`` is an rclpy node that publishes
wind, releases, measurements and track occupancy, collects envelopes and diagnostics, and
calls the node's parameter and lifecycle services.
"""

from __future__ import annotations

import dataclasses
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from hump_predictor_msgs.msg import (
    ReleaseEvent,
    SpeedEnvelope,
    SpeedMeasurement,
    TrackOccupancy,
    WindObservation,
)
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.client import Client
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hump_predictor.interface import (
    ENVELOPE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    QOS,
    RELEASE_TYPE,
    TOPICS,
    WIND_TYPE,
)
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.ros.qos import PROFILES, qos_profile
from hump_predictor.security.checks import Signer, Verdict
from hump_predictor.security.endpoints import tool_signer, tool_verifier

# A client keeps more diagnostics than the node's publisher queue holds.
DIAGNOSTICS_DEPTH = 50


class NodeProcess:
    """hump_predictor_node as a subprocess; stop() returns its exit code and output.

    The node's output goes to a temporary file, never to a pipe that nobody
    reads (a full pipe would block the node).

    Parameters
    ----------
    params_file : Path, optional
        The node's parameter file; without one the node runs on its declared defaults
        (those that ``config/hump_predictor.yaml`` documents).
    extra_args : tuple of str
        More ROS arguments (after ``--ros-args``).
    """

    def __init__(self, params_file: Path | None = None, extra_args: tuple[str, ...] = ()) -> None:
        self._log = tempfile.TemporaryFile(mode="w+")
        ros_args = [
            *(() if params_file is None else ("--params-file", str(params_file))),
            *extra_args,
        ]
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hump_predictor.ros.node",
                *(["--ros-args", *ros_args] if ros_args else []),
            ],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            text=True,
        )

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 15.0) -> tuple[int, str]:
        """Signal the node, wait for it, and return (exit code, combined output)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._log.seek(0)
        output = self._log.read()
        self._log.close()
        return self.proc.returncode, output

    def alive(self) -> bool:
        """Whether the process is still running."""
        return self.proc.poll() is None


class SigningPublisher:
    """An rclpy publisher that signs every message it publishes (when it has a signer)."""

    def __init__(self, publisher: Any, msgtype: str, signer: Signer | None) -> None:
        self.publisher, self.msgtype, self.signer = publisher, msgtype, signer

    def publish(self, msg: Any) -> None:
        """Sign ``msg`` in place (its authentication fields and code), then publish it."""
        if self.signer is not None:
            self.signer.sign(msg, self.msgtype, MESSAGES)
        self.publisher.publish(msg)

    def __getattr__(self, name: str) -> Any:  # get_subscription_count, topic_name, ...
        return getattr(self.publisher, name)


class YardClient:
    """The yard's side: signing publishers, verified envelopes, service clients.

    Parameters
    ----------
    name : str
        The client's node name.
    on_envelope : callable, optional
        Takes every envelope that passes verification (default: append to ``envelopes``).
    signing_key, trusted_keys : str, optional
        Key files (:mod:`hump_predictor.security.endpoints`): the client signs what it
        publishes with ``signing_key`` and verifies envelopes with ``trusted_keys``; None:
        ``$HUMP_PREDICTOR_SIGNING_KEY`` and ``$HUMP_PREDICTOR_TRUSTED_KEYS``; empty: none
        (unsigned messages; envelopes taken unverified).
    """

    def __init__(
        self,
        name: str = "yard_client",
        on_envelope: Callable[[Any], None] | None = None,
        signing_key: str | None = None,
        trusted_keys: str | None = None,
    ) -> None:
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.envelopes: list[SpeedEnvelope] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.refused_envelopes: list[tuple[SpeedEnvelope, Verdict]] = []
        self.signer = tool_signer(signing_key)
        self.verifier = tool_verifier(trusted_keys)
        n = self.node

        def publisher(cls: Any, role: str, msgtype: str) -> SigningPublisher:
            pub = n.create_publisher(cls, TOPICS[role], PROFILES[role])
            return SigningPublisher(pub, msgtype, self.signer)

        self.wind_pub = publisher(WindObservation, "wind", WIND_TYPE)
        self.release_pub = publisher(ReleaseEvent, "release", RELEASE_TYPE)
        self.measure_pub = publisher(SpeedMeasurement, "measured_speed", MEASUREMENT_TYPE)
        # transient local, as the yard's: a node (re)started later still gets the last reports
        self.occupancy_pub = publisher(TrackOccupancy, "track_occupancy", OCCUPANCY_TYPE)
        take = on_envelope or self.envelopes.append

        def envelope(msg: SpeedEnvelope) -> None:
            verdict = (
                None
                if self.verifier is None
                else self.verifier.check(msg, ENVELOPE_TYPE, time.time())
            )
            if verdict is None or verdict.accepted:
                take(msg)
            else:
                self.refused_envelopes.append((msg, verdict))

        n.create_subscription(SpeedEnvelope, TOPICS["envelope"], envelope, PROFILES["envelope"])
        n.create_subscription(
            DiagnosticArray,
            TOPICS["diagnostics"],
            self.diagnostics.append,
            qos_profile(dataclasses.replace(QOS["diagnostics"], depth=DIAGNOSTICS_DEPTH)),
        )
        self.set_params = n.create_client(SetParameters, "/hump_predictor/set_parameters")
        self.set_atomic = n.create_client(
            SetParametersAtomically, "/hump_predictor/set_parameters_atomically"
        )
        self.get_params = n.create_client(GetParameters, "/hump_predictor/get_parameters")
        self.change_state = n.create_client(ChangeState, "/hump_predictor/change_state")
        self.get_state = n.create_client(GetState, "/hump_predictor/get_state")

    def spin_until(self, condition: Callable[[], bool], timeout_s: float = 15.0) -> bool:
        """Spin until ``condition()`` holds or the timeout passes; returns whether it held."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` [s]."""
        self.spin_until(lambda: False, seconds)

    def wait_for_node(self, timeout_s: float = 30.0) -> None:
        """Until the node's services answer and its subscriptions have matched ours."""
        deadline = time.monotonic() + timeout_s
        ok = self.spin_until(
            lambda: (
                self.get_state.service_is_ready()
                and self.release_pub.get_subscription_count() > 0
                and self.wind_pub.get_subscription_count() > 0
                and self.measure_pub.get_subscription_count() > 0
                and self.occupancy_pub.get_subscription_count() > 0
            ),
            timeout_s,
        )
        # A node of the same name that has just exited stays in discovery for a while, so
        # "ready" can mean the old one: ask again until the new one answers.
        while ok and time.monotonic() < deadline:
            try:
                if (
                    self.call(
                        self.get_state, GetState.Request(), timeout_s=2.0
                    ).current_state.label
                    == "active"
                ):
                    return
            except TimeoutError:
                pass
            self.spin_for(0.2)
        raise TimeoutError("hump_predictor_node did not come up active")

    def call(self, client: Client, request: object, timeout_s: float = 10.0) -> Any:
        """Call a service and wait for its answer; raises TimeoutError."""
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise TimeoutError(f"{client.srv_name} not available")
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout_s):
            raise TimeoutError(f"no answer from {client.srv_name}")
        return future.result()

    def state(self) -> str:
        """The node's lifecycle state label."""
        return self.call(self.get_state, GetState.Request()).current_state.label

    def transition(self, label: str) -> bool:
        """Ask for a lifecycle transition (configure, activate, deactivate, ...)."""
        request = ChangeState.Request()
        request.transition.label = label
        return self.call(self.change_state, request).success

    def set_parameters(self, values: dict[str, object], atomic: bool = True) -> Any:
        """Set parameters through the node's services; returns the service result(s)."""
        params = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        if atomic:
            return self.call(
                self.set_atomic, SetParametersAtomically.Request(parameters=params)
            ).result
        return self.call(self.set_params, SetParameters.Request(parameters=params)).results

    def parameters(self, names: list[str]) -> dict[str, object]:
        """Current values of the named parameters."""
        reply = self.call(self.get_params, GetParameters.Request(names=names))
        return {
            name: Parameter.from_parameter_msg(ParameterMsg(name=name, value=value)).value
            for name, value in zip(names, reply.values, strict=True)
        }

    def diagnostic_values(self) -> dict[str, dict[str, str]]:
        """The newest diagnostics: status name -> {key: value}, plus '<name>.level'."""
        if not self.diagnostics:
            return {}
        out = {}
        for status in self.diagnostics[-1].status:
            values = {kv.key: kv.value for kv in status.values}
            values["level"] = str(
                int.from_bytes(status.level, "little")
                if isinstance(status.level, bytes)
                else status.level
            )
            values["message"] = status.message
            values["hardware_id"] = status.hardware_id
            out[status.name] = values
        return out

    def close(self) -> None:
        """Destroy the client node."""
        self.executor.shutdown()
        self.node.destroy_node()
