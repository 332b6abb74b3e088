"""``hump-predictor`` commands of the seed paper: reproduce, simulate, mc, bench, figures."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from hump_predictor.checks import InputError, in_range, read_yaml
from hump_predictor.params.config import profile_from_file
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


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from hump_predictor.paper.report import reproduce_data, reproduce_text

    data = reproduce_data()
    print(json.dumps(data, indent=2) if args.json else reproduce_text(data))
    return 0


def _profile_from_args(args: argparse.Namespace) -> Profile:
    if args.profile:
        if args.length_m is not None or args.gradient_permille is not None:
            raise InputError(
                "--profile",
                args.profile,
                "file",
                "either --profile or --length-m/--gradient-permille, not both",
            )
        return profile_from_file(args.profile)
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
    profile = profile_from_file(args.profile) if args.profile else paper_profile()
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


def add_reproduce(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``reproduce``."""
    p = sub.add_parser("reproduce", help="recompute the seed paper's tables, side by side")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_reproduce)


def add_simulate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``simulate``."""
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


def add_mc(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``mc``."""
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


def add_bench(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``bench``."""
    p = sub.add_parser("bench", help="time the per-sample loop, vectorised stepping and engine")
    p.add_argument("--quick", action="store_true", help="fewer repetitions and loop samples")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_bench)


def add_figures(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``figures``."""
    p = sub.add_parser("figures", help="write PNG figures equivalent to the paper's")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_figures)
