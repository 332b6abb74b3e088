"""``hump-predictor`` commands over DDS: synth-stream, record and the live replay.

These are the only commands that load ROS, and only when they run: each function imports
its :mod:`hump_predictor.ros` module inside, so importing the command-line tool, and
running every other command, loads no rclpy.  Each parses its own flags (and
``--ros-args``).
"""

from __future__ import annotations

import argparse


def _cmd_synth_stream(args: argparse.Namespace) -> int:
    from hump_predictor.ros.stream import main as stream_main

    return stream_main(args.rest)


def _cmd_record(args: argparse.Namespace) -> int:
    from hump_predictor.ros.recorder import main as record_main

    return record_main(args.rest)


def replay(options: argparse.Namespace) -> int:
    """The live replay of ``hump-predictor replay`` (without ``--offline``)."""
    from hump_predictor.ros.replay_live import run as run_live

    return run_live(options)


def add_synth_stream(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``synth-stream``."""
    p = sub.add_parser(
        "synth-stream", help="publish a synthetic yard stream over DDS", add_help=False
    )
    p.set_defaults(func=_cmd_synth_stream, forward=True)


def add_record(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``record``."""
    p = sub.add_parser(
        "record", help="record yard topics to a rosbag2 bag over DDS", add_help=False
    )
    p.set_defaults(func=_cmd_record, forward=True)
