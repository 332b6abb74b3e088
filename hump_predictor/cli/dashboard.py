"""``hump-predictor dashboard``: the hump-tower page, live over DDS or from a recorded day.

Live (the default), it is an rclpy node (:mod:`hump_predictor.ros.dashboard`, imported only
then) that subscribes to the yard's topics and ``/diagnostics``.  With ``--bag DAY`` it plays
the recorded day into the same page and loads no ROS.  It binds to loopback unless another
address is named with ``--bind``; it is read-only (it never publishes or calls the node).
"""

from __future__ import annotations

import argparse
import signal
import sys

DEFAULT_BIND = "127.0.0.1"
DEFAULT_PORT = 8080


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The dashboard's flags (``--ros-args ...`` after them go to rclpy)."""
    parser.add_argument(
        "--bind",
        default=DEFAULT_BIND,
        help="address to listen on (default 127.0.0.1: this machine only; name another, "
        "e.g. the yard network's interface address or 0.0.0.0, to serve the yard network)",
    )
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="TCP port (default 8080)")
    parser.add_argument(
        "--bag",
        metavar="DAY",
        help="play this recorded day (a rosbag2 bag) instead of the live topics; a bag "
        "without envelopes is replayed offline through the predictor first",
    )
    parser.add_argument(
        "--params",
        metavar="FILE",
        help="with --bag: the node's parameter file for that offline replay (default: the "
        "declared defaults)",
    )
    parser.add_argument(
        "--yard",
        default="",
        metavar="FILE",
        help="the yard file to draw (default: the embedded default yard, as the node's yard.file)",
    )
    parser.add_argument(
        "--trusted-keys",
        metavar="FILE",
        help="verify every envelope (live, or recorded in --bag DAY) with this trusted-keys "
        "file before showing it; one that fails is counted, not shown (default "
        "$HUMP_PREDICTOR_TRUSTED_KEYS; empty: envelopes are shown unverified, and the page "
        "says so)",
    )
    parser.add_argument(
        "--rate", type=float, default=1.0, help="with --bag: the initial playback rate [-]"
    )
    parser.add_argument(
        "--play", action="store_true", help="with --bag: start playing at once (else paused)"
    )


def _announce(url: str) -> None:
    print(f"dashboard: {url}", flush=True)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace, ros_args: list[str]) -> int:
    """Serve the dashboard until Ctrl-C or SIGTERM; returns the exit status (0)."""
    # imported here: the other commands need none of the web server
    from hump_predictor.dashboard.layout import yard_layout
    from hump_predictor.dashboard.player import BagPlayer, load_timeline
    from hump_predictor.dashboard.server import Hub, check_bind, serve
    from hump_predictor.dashboard.state import YardState
    from hump_predictor.params.config import load_yard

    check_bind(args.bind, args.port)
    layout = yard_layout(load_yard(args.yard))
    if args.bag is None:
        from hump_predictor.ros.dashboard import run_live

        hub = Hub(YardState(layout))
        return run_live(hub, args.bind, args.port, ros_args, _announce, args.trusted_keys)
    timeline = load_timeline(args.bag, args.params, args.trusted_keys)
    shown = timeline.verification
    player = BagPlayer(timeline.entries, lambda: YardState(layout, mode="bag", verification=shown))
    player.set_rate(args.rate)
    hub = Hub(player.seek(0.0), player)
    if args.play:
        player.play()
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        serve(hub, args.bind, args.port, _announce)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


def _cmd_dashboard(args: argparse.Namespace) -> int:
    parser = argparse.ArgumentParser(prog="hump-predictor dashboard", description=__doc__)
    add_arguments(parser)
    rest = list(args.rest)
    ros_args: list[str] = []
    if "--ros-args" in rest:
        i = rest.index("--ros-args")
        rest, ros_args = rest[:i], rest[i + 1 :]
    return run(parser.parse_args(rest), ros_args)


def add_dashboard(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``dashboard``."""
    p = sub.add_parser(
        "dashboard",
        help="the hump-tower dashboard in the browser (live or --bag DAY)",
        add_help=False,
    )
    p.set_defaults(func=_cmd_dashboard, forward=True)


if __name__ == "__main__":
    sys.exit(_cmd_dashboard(argparse.Namespace(rest=sys.argv[1:])))
