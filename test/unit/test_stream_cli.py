"""``synth-stream``'s command line, without DDS: registered in the CLI without loading ROS,
wall stamps, and flag errors; the stream over real Fast DDS is test/dds/test_stream.py."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from hump_predictor.ros import stream as synth

ROOT = Path(__file__).resolve().parents[2]


def test_cli_hook_registers_synth_stream():
    parser = argparse.ArgumentParser(prog="hump-predictor")
    sub = parser.add_subparsers(dest="command", required=True)
    synth.add_parser(sub)
    args = parser.parse_args(
        [
            "synth-stream",
            "--rate",
            "10",
            "--season",
            "winter",
            "--ros-args",
            "-r",
            "__ns:=/yard",
            "-r",
            "wind:=/met/wind",
        ]
    )
    assert args.func is synth.run
    assert (args.rate, args.season, args.duration_s) == (10.0, "winter", 60.0)
    assert args.ros_args == ["-r", "__ns:=/yard", "-r", "wind:=/met/wind"]
    assert parser.parse_args(["synth-stream"]).ros_args is None


def test_registering_the_subcommand_loads_no_ros():
    """The CLI may hook synth-stream in without importing rclpy for its other commands."""
    script = (
        "import argparse, sys\n"
        "from hump_predictor.ros import stream\n"
        "stream.add_parser(argparse.ArgumentParser().add_subparsers())\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'"
        " or m.split('.')[0].endswith('_msgs')))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


def test_wall_stamps_scale_with_rate():
    assert synth.wall_stamp_s(1010.0, 1000.0, 5000.0, 10.0) == 5001.0
    assert synth.wall_stamp_s(1000.0, 1000.0, 5000.0, 10.0) == 5000.0
    assert synth.wall_stamp_s(1030.0, 1000.0, 5000.0, 1.0) == 5030.0


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--rate", "0"], "--rate ="),
        (["--duration-s", "-1"], "--duration-s ="),
        (["--track-bearing-deg", "400"], "--track-bearing-deg ="),
        (["--release-interval-s", "nan"], "--release-interval-s ="),
    ],
)
def test_bad_flags_exit_with_2_naming_the_flag(capsys, argv, flag):
    assert synth.main(argv) == synth.EXIT_INPUT_ERROR
    assert flag in capsys.readouterr().err
