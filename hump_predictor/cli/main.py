"""``hump-predictor``: the command-line tool for studies, replay and calibration.

Every bad input ends the command with exit status 2 and one line that names
the field, the value and the expected unit; never a traceback.

The commands live in groups: :mod:`hump_predictor.cli.paper` (reproduce, simulate, mc,
bench, figures), :mod:`hump_predictor.cli.recorded` (calibrate, synth, replay) and
:mod:`hump_predictor.cli.live` (synth-stream, record, and the live replay: the only ones that
load ROS, and only when they run).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from hump_predictor.checks import EXIT_INPUT_ERROR, InputError
from hump_predictor.cli import closed_loop, dashboard, keys, live, paper, recorded


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hump-predictor``."""
    parser = argparse.ArgumentParser(prog="hump-predictor", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (
        paper.add_reproduce,
        paper.add_simulate,
        paper.add_mc,
        paper.add_bench,
        recorded.add_calibrate,
        live.add_synth_stream,
        recorded.add_synth,
        live.add_record,
        recorded.add_replay,
        paper.add_figures,
        closed_loop.add_closed_loop,
        dashboard.add_dashboard,
        keys.add_keys,
    ):
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if getattr(args, "forward", False):
        args.rest = rest  # the ROS commands parse their own flags (and --ros-args)
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except (InputError, OSError) as err:
        print(f"hump-predictor: error: {err}", file=sys.stderr)
        return EXIT_INPUT_ERROR


if __name__ == "__main__":
    sys.exit(main())
