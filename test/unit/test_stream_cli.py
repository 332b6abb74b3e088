"""``synth-stream``'s command line, without DDS: its flags, wall stamps and flag errors; the
stream over real Fast DDS is test/dds/test_stream.py."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from hump_predictor.ros import stream as synth

ROOT = Path(__file__).resolve().parents[2]


def test_the_flags_parse_with_ros_arguments_passed_on():
    parser = argparse.ArgumentParser(prog="synth-stream")
    synth.add_arguments(parser)
    args = parser.parse_args(
        [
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
    assert (args.rate, args.season, args.duration_s) == (10.0, "winter", 60.0)
    assert args.ros_args == ["-r", "__ns:=/yard", "-r", "wind:=/met/wind"]
    assert parser.parse_args([]).ros_args is None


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
