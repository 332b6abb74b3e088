"""The yard's side of hump_predictor_node, for the demo, the benchmarks and the tests.

``NodeProcess`` starts ``python -m hump_predictor.ros.node`` with a parameter file
in its own process; ``YardClient`` is an rclpy node that publishes wind,
releases and measurements, collects envelopes and diagnostics, and calls the
node's parameter and lifecycle services; ``ReleaseProbe`` times releases against their
envelopes.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, WindObservation
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hump_predictor.physics.inputs import Loading
from hump_predictor.ros.conversions import release_to_msg
from hump_predictor.ros.node import ENVELOPE_QOS, EVENT_QOS, WIND_QOS
from hump_predictor.service.envelope import envelope_from_msg, guard
from hump_predictor.service.events import Release

DEFAULT_PARAMS = Path(__file__).resolve().parents[2] / "config" / "hump_predictor.yaml"


def write_params(path: Path, overrides: dict[str, object]) -> Path:
    """The default parameter file with dotted ``overrides`` applied; returns ``path``."""
    data = yaml.safe_load(DEFAULT_PARAMS.read_text())
    params = data["hump_predictor"]["ros__parameters"]
    for name, value in overrides.items():
        node = params
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    path.write_text(yaml.safe_dump(data))
    return path


class NodeProcess:
    """hump_predictor_node as a subprocess; stop() returns its exit code and output.

    The node's output goes to a temporary file, never to a pipe that nobody
    reads (a full pipe would block the node).
    """

    def __init__(self, params_file: Path, extra_args: tuple[str, ...] = ()) -> None:
        self._log = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hump_predictor.ros.node",
                "--ros-args",
                "--params-file",
                str(params_file),
                *extra_args,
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


class YardClient:
    """The test's side of the yard: publishers, subscribers and service clients."""

    def __init__(self, name: str = "yard_client", on_envelope: Callable | None = None) -> None:
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.envelopes: list[SpeedEnvelope] = []
        self.diagnostics: list[DiagnosticArray] = []
        n = self.node
        self.wind_pub = n.create_publisher(WindObservation, "wind", WIND_QOS)
        self.release_pub = n.create_publisher(ReleaseEvent, "release", EVENT_QOS)
        self.measure_pub = n.create_publisher(SpeedMeasurement, "measured_speed", EVENT_QOS)
        n.create_subscription(
            SpeedEnvelope, "envelope", on_envelope or self.envelopes.append, ENVELOPE_QOS
        )
        n.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 50)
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

    def call(self, client: rclpy.client.Client, request: object, timeout_s: float = 10.0):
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

    def set_parameters(self, values: dict[str, object], atomic: bool = True):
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


class ReleaseProbe:
    """Publishes releases stamped now and records every envelope that comes back, for the
    load benchmark and the fault tests.

    Attributes
    ----------
    client : YardClient
    releases : dict
        Cut id -> the Release published.
    sent : dict
        Cut id -> ``time.perf_counter()`` at publishing [s].
    got : dict
        Cut id -> ``time.perf_counter()`` of every envelope received for it [s].
    messages : dict
        Cut id -> the last SpeedEnvelope received for it.
    guard_problems : list
        (cut id, problems) of every received envelope that fails the output guard.
    """

    def __init__(self, name: str = "release_probe") -> None:
        self.client = YardClient(name, on_envelope=self._on_envelope)
        self.sequence = 0
        self.releases: dict[str, Release] = {}
        self.sent: dict[str, float] = {}
        self.got: dict[str, list[float]] = {}
        self.messages: dict[str, SpeedEnvelope] = {}
        self.guard_problems: list[tuple[str, list[str]]] = []

    def _on_envelope(self, msg: SpeedEnvelope) -> None:
        self.got.setdefault(msg.cut_id, []).append(time.perf_counter())
        self.messages[msg.cut_id] = msg
        problems = guard(envelope_from_msg(msg))
        if problems:
            self.guard_problems.append((msg.cut_id, problems))

    def release(self, valid: bool = True) -> str:
        """Publish a release stamped now; an invalid one (a negative mass) must be refused
        and counted.  Returns its cut id."""
        self.sequence += 1
        cut = f"L{self.sequence:06d}"
        r = Release(
            time.time(), cut, self.sequence, 0.9, 60_000.0 if valid else -5.0, 1, Loading.LOADED
        )
        self.releases[cut] = r
        self.sent[cut] = time.perf_counter()
        self.client.release_pub.publish(release_to_msg(r))
        return cut

    @property
    def duplicates(self) -> int:
        """Envelopes received beyond the first for a cut."""
        return sum(len(times) - 1 for times in self.got.values())

    def latencies_ms(self, cuts: Sequence[str]) -> np.ndarray:
        """Publish-to-first-envelope latency of each answered cut of ``cuts`` [ms]."""
        return np.array([(self.got[c][0] - self.sent[c]) * 1e3 for c in cuts if c in self.got])

    def spin_to(self, deadline: float) -> None:
        """Take envelopes until ``deadline`` (``time.perf_counter()``) [s]: a reader that
        is not read drops the oldest silently."""
        while (left := deadline - time.perf_counter()) > 0:
            self.client.executor.spin_once(timeout_sec=min(left, 0.05))


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def ros_session(
    name: str, ros_args: Sequence[str] = (), on_signal: Callable[[], None] | None = None
) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """rclpy initialised for one command-line tool: a node and an executor.

    rclpy's own signal handlers are off (one of them would invalidate the
    context under a pending publish).  By default SIGTERM raises
    KeyboardInterrupt, as Ctrl-C does; with ``on_signal`` both SIGINT and
    SIGTERM call it instead, so the caller can stop at a point of its choosing.
    Everything is torn down, and the previous handlers restored, on exit.
    """
    previous = {}
    if threading.current_thread() is threading.main_thread():
        signals = (signal.SIGINT, signal.SIGTERM) if on_signal else (signal.SIGTERM,)
        handler = (lambda signum, frame: on_signal()) if on_signal else _interrupt
        previous = {sig: signal.signal(sig, handler) for sig in signals}
    node = executor = None
    try:
        rclpy.init(
            args=[name, "--ros-args", *ros_args],
            signal_handler_options=rclpy.SignalHandlerOptions.NO,
        )
        node = rclpy.create_node(name)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        yield node, executor
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
