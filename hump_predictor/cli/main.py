"""``hump-predictor``: the command-line tool for studies, replay and calibration.

Every bad input ends the command with exit status 2 and one line that names
the field, the value and the expected unit; never a traceback.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from hump_predictor.checks import InputError, in_range, read_yaml
from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import (
    MAX_MASS_KG,
    MIN_MASS_KG,
    Cut,
    Environment,
    ModelLevel,
    Scenario,
)
from hump_predictor.physics.profile import Chainage, Profile, Section, paper_profile
from hump_predictor.physics.simulation import Method, RunResult, simulate
from hump_predictor.uncertainty.ensemble import EnsembleSpec, EnsembleSummary, run_ensemble

EXIT_INPUT_ERROR = 2


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from hump_predictor.paper.report import reproduce_data, reproduce_text

    data = reproduce_data()
    print(json.dumps(data, indent=2) if args.json else reproduce_text(data))
    return 0


def load_profile(path: str) -> Profile:
    """Read a profile YAML file (the keys of :meth:`Profile.from_mapping`), or a node
    parameter file, whose ``profile.*`` parameters are used."""
    data = read_yaml("--profile", path)
    if isinstance(data, dict) and "section_length_m" not in data:
        values = parameters_from_file(path)
        data = {
            k.removeprefix("profile."): v for k, v in values.items() if k.startswith("profile.")
        }
    if not isinstance(data, dict):
        raise InputError(
            "--profile",
            path,
            "file",
            "a YAML mapping of profile keys, or a node parameter file with profile.*",
        )
    return Profile.from_mapping(data)


def _profile_from_args(args: argparse.Namespace) -> Profile:
    if args.profile:
        if args.length_m is not None or args.gradient_permille is not None:
            raise InputError(
                "--profile",
                args.profile,
                "file",
                "either --profile or --length-m/--gradient-permille, not both",
            )
        return load_profile(args.profile)
    length = 60.0 if args.length_m is None else args.length_m
    gradient = 18.0 if args.gradient_permille is None else args.gradient_permille
    section = Section(length_m=length, gradient_permille=gradient)
    return Profile((section,), (Chainage("end", section.length_m),))


def _scenario_from_args(args: argparse.Namespace) -> Scenario:
    mass_t = in_range("--mass-t", args.mass_t, "t", MIN_MASS_KG / 1000.0, MAX_MASS_KG / 1000.0)
    return Scenario(
        cut=Cut(
            mass_kg=mass_t * 1000.0,
            kappa=args.kappa,
            frontal_area_m2=args.area_m2,
            drag_coefficient=args.cd,
        ),
        environment=Environment(air_density_kgpm3=args.rho, wind_mps=args.wind_mps),
        release_speed_mps=args.v0_mps,
        resistance_permille=args.resistance_permille,
    )


def run_to_json(result: RunResult) -> dict:
    """The JSON layout of ``simulate --json``."""
    end = result.end
    return {
        "end_speed_mps": end.speed_mps if end.arrived else None,
        "time_s": end.time_s if end.arrived else None,
        "energy_J": end.energy_j if end.arrived else None,
        "arrived": result.arrived,
        "stop_chainage_m": result.stop_chainage_m,
        "chainages": [
            {
                "name": c.name,
                "chainage_m": c.chainage_m,
                "arrived": c.arrived,
                "speed_mps": c.speed_mps if c.arrived else None,
                "time_s": c.time_s if c.arrived else None,
                "energy_J": c.energy_j if c.arrived else None,
            }
            for c in result.chainages
        ],
    }


def write_history(result: RunResult, path: str, mass_kg: float) -> None:
    """Write the run's history as CSV: time [s], chainage [m], speed [m/s],
    acceleration [m/s^2], translational kinetic energy [J]."""
    h = result.history
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time_s", "chainage_m", "speed_mps", "acceleration_mps2", "energy_J"])
        for row in zip(
            h.time_s[0], h.chainage_m[0], h.speed_mps[0], h.acceleration_mps2[0], strict=True
        ):
            writer.writerow([f"{x:.9g}" for x in row] + [f"{0.5 * mass_kg * row[2] ** 2:.9g}"])


def _cmd_simulate(args: argparse.Namespace) -> int:
    scenario = _scenario_from_args(args)
    profile = _profile_from_args(args)
    result = simulate(
        scenario, profile, ModelLevel(args.model), Method(args.method), dt_s=args.dt_s
    )
    if args.history:
        write_history(result, args.history, scenario.cut.mass_kg)
    if args.json:
        print(json.dumps(run_to_json(result), indent=2))
        return 0
    label = scenario.environment.label
    print(f"model {args.model}, method {args.method}, wind {args.wind_mps:+g} m/s ({label})")
    print(f"{'chainage':>18} {'[m]':>8} {'speed [m/s]':>12} {'time [s]':>10} {'energy [kJ]':>12}")
    for c in result.chainages:
        if c.arrived:
            print(
                f"{c.name:>18} {c.chainage_m:8.1f} {c.speed_mps:12.4f} {c.time_s:10.2f} "
                f"{c.energy_j / 1e3:12.1f}"
            )
        else:
            print(f"{c.name:>18} {c.chainage_m:8.1f} {'not reached':>12}")
    if not result.arrived:
        print(f"STALL: the cut stops at {result.stop_chainage_m:.1f} m")
    return 0


def _cmd_figures(args: argparse.Namespace) -> int:
    from hump_predictor.paper.figures import write_figures

    for path in write_figures(Path(args.out)):
        print(path)
    return 0


def load_spec(path: str | None) -> EnsembleSpec:
    """Read a distributions YAML (see config/distributions_table4.yaml); the paper's by default."""
    from hump_predictor.paper.studies import table4_spec

    if path is None:
        return table4_spec()
    data = read_yaml("--distributions", path)
    if not isinstance(data, dict):
        raise InputError("--distributions", path, "file", "a YAML mapping of field: distribution")
    return EnsembleSpec.from_mapping(data)


def summary_to_json(summary: EnsembleSummary) -> dict:
    """The JSON layout of ``mc --json``; NaN becomes null."""

    def clean(values: np.ndarray) -> list:
        return [None if not np.isfinite(v) else float(v) for v in np.ravel(values)]

    return {
        "samples": summary.samples,
        "seed": summary.seed,
        "percentiles": list(summary.percentiles),
        "chainages": [
            {
                "name": name,
                "chainage_m": float(summary.chainage_m[j]),
                "arrival_probability": float(summary.arrival_probability[j]),
                "speed_mps": dict(
                    zip(_pct_keys(summary), clean(summary.speed_mps[:, j]), strict=True)
                ),
                "time_s": dict(zip(_pct_keys(summary), clean(summary.time_s[:, j]), strict=True)),
                "energy_J": dict(
                    zip(_pct_keys(summary), clean(summary.energy_j[:, j]), strict=True)
                ),
                "spearman": {
                    out: {k: clean(v[j : j + 1])[0] for k, v in table.items()}
                    for out, table in summary.spearman.items()
                },
            }
            for j, name in enumerate(summary.chainage_name)
        ],
    }


def _pct_keys(summary: EnsembleSummary) -> list[str]:
    return [f"p{p:g}" for p in summary.percentiles]


def _cmd_mc(args: argparse.Namespace) -> int:
    profile = load_profile(args.profile) if args.profile else paper_profile()
    spec = load_spec(args.distributions)
    summary = run_ensemble(profile, spec, args.samples, args.seed, sampling=args.sampling)
    if args.json:
        print(json.dumps(summary_to_json(summary), indent=2))
        return 0
    keys = _pct_keys(summary)
    print(f"{summary.samples} samples, seed {summary.seed}")
    print(
        f"{'chainage':>18} {'[m]':>7} {'arrive':>7}  speed [m/s] "
        + "/".join(keys)
        + "   time [s]   energy [kJ]"
    )
    for j, name in enumerate(summary.chainage_name):
        speed = "/".join(f"{v:.3f}" for v in summary.speed_mps[:, j])
        time = "/".join(f"{v:.2f}" for v in summary.time_s[:, j])
        energy = "/".join(f"{v / 1e3:.0f}" for v in summary.energy_j[:, j])
        print(
            f"{name:>18} {summary.chainage_m[j]:7.1f} {summary.arrival_probability[j]:7.3f}"
            f"  {speed}   {time}   {energy}"
        )
    print("Spearman rank correlation with speed at the last chainage:")
    for name, values in sorted(summary.spearman["speed"].items(), key=lambda kv: -abs(kv[1][-1])):
        print(f"  {name:26} {values[-1]:+.3f}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from hump_predictor.paper.benchmark import format_benchmarks, run_benchmarks

    data = run_benchmarks(quick=args.quick)
    print(json.dumps(data, indent=2) if args.json else format_benchmarks(data))
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from hump_predictor.bags.bag import read_bag
    from hump_predictor.calibration import coasting
    from hump_predictor.paper.figures import calibration_figures
    from hump_predictor.params.season import load_season_file, write_season_file

    config = (
        PredictorConfig.from_parameters(parameters_from_file(args.params))
        if args.params
        else PredictorConfig.from_parameters(defaults())
    )
    events = [
        value
        for path in args.bags
        for _, _, value in read_bag(path, required=("release", "measured_speed"))
    ]
    runs = coasting.runs_from_events(events, config, season=args.season)
    split = coasting.split_runs(runs, args.split, args.calibration_fraction, args.seed)
    calib = [r for r in runs if r.key in set(split.calibration_ids)]
    valid = [r for r in runs if r.key in set(split.validation_ids)]
    fits, _ = coasting.fit_classes(calib, config)
    if not fits:
        raise InputError(
            "bags",
            args.bags,
            "-",
            f"at least {coasting.MIN_RUNS_PER_CLASS} "
            "measured runs of a known loading state in one season",
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    calibrations = coasting.calibrations_from(fits, config, args.calibration_id)
    provenance = {
        "bags": [str(b) for b in args.bags],
        "split": {
            "by": split.by,
            "seed": split.seed,
            "calibration_fraction": split.calibration_fraction,
            "calibration_runs": list(split.calibration_ids),
            "validation_runs": list(split.validation_ids),
        },
        "fits": [vars(f) for f in fits],
    }
    for season, cal in calibrations.items():
        write_season_file(cal, out / f"season_{season}.yaml", provenance)
    scored = coasting.validate(valid, config, calibrations, events)
    with open(out / "validation.csv", "w", newline="") as handle:
        if scored.rows:
            writer = csv.DictWriter(handle, fieldnames=list(scored.rows[0]))
            writer.writeheader()
            writer.writerows(scored.rows)
    calibration_figures(scored.rows, out)
    print(
        f"{len(runs)} runs: {len(calib)} calibrate, {len(valid)} kept blind "
        f"(split by {split.by}, seed {split.seed}; recorded in the season files)"
    )
    for fit in fits:
        print(
            f"  {fit.season:8} {fit.loading:7} f_eq {fit.mean_permille:.3f} +/- "
            f"{fit.std_permille:.3f} permille from {fit.runs} runs"
        )
    print("Blind validation (measured - predicted P50) by loading state and wind class:")
    for (loading, wind), m in sorted(scored.by_class.items()):
        print(
            f"  {loading:8} {wind:9} n={m.count:4d} bias {m.bias_mps:+.3f} MAE {m.mae_mps:.3f} "
            f"RMSE {m.rmse_mps:.3f} m/s, P5-P95 coverage {m.coverage:.0%}"
        )
    for warning in coasting.identifiability_warnings(coasting.profile_consistency(calib, config)):
        print(f"WARNING: {warning}")
    if args.champion:
        champion = {cal.season: cal for cal in map(load_season_file, args.champion)}
        for season in sorted(calibrations.keys() - champion.keys()):
            print(
                f"champion: no {season} file given; the parameters' {season} prior is the "
                "champion there"
            )
        verdict = coasting.compare(coasting.validate(valid, config, champion, events), scored)
        print(f"champion/challenger: {'SWAP' if verdict.swap else 'KEEP'} - {verdict.reason}")
    print(f"wrote {out}/season_*.yaml, validation.csv and validation_*.png")
    return 0


def _cmd_synth_stream(args: argparse.Namespace) -> int:
    from hump_predictor.ros.stream import (
        main as stream_main,  # ROS is loaded only for this command
    )

    return stream_main(args.rest)


def _cmd_record(args: argparse.Namespace) -> int:
    from hump_predictor.ros.recorder import (
        main as record_main,  # ROS is loaded only for this command
    )

    return record_main(args.rest)


def _cmd_replay(args: argparse.Namespace) -> int:
    from hump_predictor.bags.replay import build_parser as replay_parser
    from hump_predictor.bags.replay import run_offline

    options = replay_parser().parse_args(args.rest)
    if options.offline:
        return run_offline(options)  # pure: no ROS loaded
    from hump_predictor.ros.replay_live import (
        run as run_live,  # ROS is loaded only for the live replay
    )

    return run_live(options)


def _cmd_synth(args: argparse.Namespace) -> int:
    from hump_predictor.bags.bag import synth_bag

    profile = load_profile(args.profile) if args.profile else None
    try:
        result = synth_bag(
            args.out,
            days=args.days,
            seasons=args.seasons,
            seed=args.seed,
            duration_s=args.duration_s,
            start_s=args.start_s,
            release_interval_s=args.release_interval_s,
            storage=args.storage,
            profile=profile,
            track_bearing_deg=args.track_bearing_deg,
        )
    except InputError as err:
        if err.field not in vars(args):
            raise
        flag = "--" + err.field.replace("_", "-")  # name the flag the user typed
        raise InputError(flag, err.value, err.unit, err.expected) from None
    print(
        f"wrote {result.bag} ({result.days} day(s): {result.releases} releases, "
        f"{result.measurements} measurements, {result.wind} wind samples) and {result.truth}"
    )
    return 0


def _add_synth(sub: argparse._SubParsersAction) -> None:
    from hump_predictor.bags.bag import (  # no rosbags import until a bag is written
        DEFAULT_START_S,
        STORAGES,
    )
    from hump_predictor.synthetic.generator import SEASONS

    p = sub.add_parser(
        "synth",
        help="write synthetic recorded yard days to a rosbag2 bag, "
        "with a truth sidecar <OUT>.truth.jsonl",
    )
    p.add_argument("out", help="bag directory to create (must not exist)")
    p.add_argument("--days", type=int, default=1, help="recorded days (default 1)")
    p.add_argument(
        "--seasons",
        nargs="+",
        choices=SEASONS,
        default=["summer"],
        help="seasons of the days, cycled (default summer)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--duration-s",
        type=float,
        default=3600.0,
        help="span of the releases per day [s] (default 3600)",
    )
    p.add_argument(
        "--start-s",
        type=float,
        default=DEFAULT_START_S,
        help="start of the first day [s since epoch] (default 2026-01-05 06:00 UTC)",
    )
    p.add_argument(
        "--release-interval-s",
        type=float,
        default=20.0,
        help="mean time between releases [s] (default 20)",
    )
    p.add_argument(
        "--storage", choices=STORAGES, default="mcap", help="rosbag2 storage (default mcap)"
    )
    p.add_argument(
        "--track-bearing-deg",
        type=float,
        default=180.0,
        help="direction of motion, clockwise from north [deg] (default 180)",
    )
    p.add_argument("--profile", help="profile YAML; the embedded default yard otherwise")
    p.set_defaults(func=_cmd_synth)


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="roll one cut; defaults are the paper's Table 1 baseline")
    p.add_argument("--mass-t", type=float, default=68.0, help="cut mass [t] (default 68)")
    p.add_argument(
        "--gradient-permille",
        type=float,
        default=None,
        help="gradient of the single section [permille] (default 18)",
    )
    p.add_argument(
        "--resistance-permille",
        type=float,
        default=2.5,
        help="equivalent resistance f_eq [permille] (default 2.5)",
    )
    p.add_argument("--kappa", type=float, default=0.06, help="rotating-mass coefficient [-]")
    p.add_argument("--area-m2", type=float, default=9.5, help="frontal area [m^2]")
    p.add_argument("--cd", type=float, default=1.2, help="drag coefficient [-]")
    p.add_argument("--rho", type=float, default=1.225, help="air density [kg/m^3]")
    p.add_argument(
        "--wind-mps", type=float, default=0.0, help="track-aligned wind [m/s], positive = tailwind"
    )
    p.add_argument("--v0-mps", type=float, default=0.5, help="release speed [m/s]")
    p.add_argument(
        "--length-m",
        type=float,
        default=None,
        help="length of the single section [m] (default 60)",
    )
    p.add_argument("--dt-s", type=float, default=0.01, help="time step of the paper method [s]")
    p.add_argument("--model", choices=[m.value for m in ModelLevel], default="wind")
    p.add_argument("--method", choices=[m.value for m in Method], default="accurate")
    p.add_argument("--profile", help="multi-section profile YAML (see config/profile_*.yaml)")
    p.add_argument("--history", help="write the run's history to this CSV file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_simulate)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hump-predictor``."""
    parser = argparse.ArgumentParser(prog="hump-predictor", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reproduce", help="recompute the seed paper's tables, side by side")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_reproduce)
    _add_simulate(sub)
    p = sub.add_parser("mc", help="Monte Carlo envelope at every chainage")
    p.add_argument("--samples", type=int, default=3500, help="ensemble size (default 3500)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--profile", help="profile YAML; the paper's 60 m section by default")
    p.add_argument("--distributions", help="input distributions YAML; Table 4's by default")
    p.add_argument(
        "--sampling",
        choices=["random", "lhs"],
        default="random",
        help="independent draws, or a Latin hypercube paired to independence",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_mc)
    p = sub.add_parser("bench", help="time the per-sample loop, vectorised stepping and engine")
    p.add_argument("--quick", action="store_true", help="fewer repetitions and loop samples")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_bench)
    p = sub.add_parser(
        "calibrate",
        help="fit seasonal resistance priors from recorded bags, "
        "and validate them on runs kept blind",
    )
    p.add_argument(
        "bags", nargs="+", help="rosbag2 directories with release, measured_speed and wind"
    )
    p.add_argument(
        "--split",
        choices=["day", "run"],
        default="day",
        help="keep whole days blind, or single runs (default day)",
    )
    p.add_argument(
        "--calibration-fraction",
        type=float,
        default=0.5,
        help="share of days (or runs) used to calibrate (default 0.5)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the split (default 0)")
    p.add_argument("--season", help="season of every run; by default from the release date")
    p.add_argument("--params", help="node parameter file (profile, retarders, ...)")
    p.add_argument("--calibration-id", default="calibrated", help="prefix of the new ids")
    p.add_argument(
        "--champion",
        nargs="*",
        default=[],
        help="season files in force, compared with the new ones on the blind runs",
    )
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_calibrate)
    p = sub.add_parser(
        "synth-stream", help="publish a synthetic yard stream over DDS", add_help=False
    )
    p.set_defaults(func=_cmd_synth_stream, forward=True)
    _add_synth(sub)
    p = sub.add_parser(
        "record", help="record yard topics to a rosbag2 bag over DDS", add_help=False
    )
    p.set_defaults(func=_cmd_record, forward=True)
    p = sub.add_parser(
        "replay",
        help="replay a recorded bag: over DDS, or --offline through the predictor",
        add_help=False,
    )
    p.set_defaults(func=_cmd_replay, forward=True)
    p = sub.add_parser("figures", help="write PNG figures equivalent to the paper's")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_figures)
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
