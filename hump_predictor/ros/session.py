"""rclpy for one command-line tool: :func:`ros_session` gives it a node and an executor."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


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
        for sig, old in previous.items():
            signal.signal(sig, old)
