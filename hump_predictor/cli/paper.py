"""``hump-predictor`` commands of the seed paper: reproduce, simulate, mc, bench, figures."""

from __future__ import annotations

import argparse
import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hump_predictor.checks import InputError, finite, in_range, read_yaml
from hump_predictor.params.config import DEFAULT_YARD_FILE, PredictorConfig, profile_from_file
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
from hump_predictor.physics.yard import Yard
from hump_predictor.service.routing import CutPlan, plan_cut
from hump_predictor.uncertainty.ensemble import EnsembleSpec, EnsembleSummary, summarise
from hump_predictor.uncertainty.ensemble import simulate as simulate_ensemble

MC_PERCENTILES = (5.0, 50.0, 95.0)  # [%] the percentiles ``mc`` reports


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from hump_predictor.paper.report import reproduce_data, reproduce_text

    data = reproduce_data()
    print(json.dumps(data, indent=2) if args.json else reproduce_text(data))
    return 0


@dataclass(frozen=True)
class YardRoute:
    """A cut's route on a yard, as ``simulate`` and ``mc`` roll it (``--yard``/``--track``).

    Attributes
    ----------
    yard : str
        The yard's name.
    free_length_m : float
        Free length of the track assumed [m from its clearance point].
    margin_m : float
        Safety margin short of the last standing wagon [m] (``track.safety_margin_m``).
    plan : CutPlan
        The route, its coupling point and the retarders' exit speeds.
    """

    yard: str
    free_length_m: float
    margin_m: float
    plan: CutPlan

    def to_json(self) -> dict[str, object]:
        """The ``route`` entry of ``simulate --json`` and ``mc --json``."""
        caps = self.plan.speed_caps_mps
        return {
            "yard": self.yard,
            "track": self.plan.route.track,
            "free_length_m": self.free_length_m,
            "safety_margin_m": self.margin_m,
            "coupling_chainage_m": self.plan.coupling_chainage_m,
            "retarder_exit_speeds_mps": {
                self.plan.profile.chainage_names[i]: v for i, v in sorted(caps.items())
            },
        }

    def describe(self) -> str:
        """One line for the text output."""
        caps = ", ".join(
            f"{self.plan.profile.chainage_names[i]} {v:g}"
            for i, v in sorted(self.plan.speed_caps_mps.items())
        )
        return (
            f"yard {self.yard}, track {self.plan.route.track}: free length "
            f"{self.free_length_m:.1f} m, coupling point at "
            f"{self.plan.coupling_chainage_m:.1f} m (margin {self.margin_m:g} m); "
            f"retarder exit speeds [m/s]: {caps}"
        )


def _yard_route(args: argparse.Namespace) -> YardRoute | None:
    """The route of ``--yard``/``--track``/``--free-length-m``; None when none is given."""
    if args.yard is None and args.track is None and args.free_length_m is None:
        return None
    if args.profile:
        raise InputError(
            "--profile", args.profile, "file", "either --profile or --yard/--track, not both"
        )
    path = args.yard or DEFAULT_YARD_FILE
    try:
        yard = Yard.from_file(path)
    except InputError as err:
        where = "--yard" if err.field == "yard.file" else f"--yard {str(path)!r}: {err.field}"
        raise InputError(where, err.value, err.unit, err.expected) from None
    track = yard.tracks[0] if args.track is None else args.track
    if track not in yard.tracks:
        raise InputError(
            "--track", track, "-", f"a track of yard {yard.name}: {list(yard.tracks)}"
        )
    route = yard.route(track)
    usable_m = route.length_m - route.clearance_m
    node = PredictorConfig.from_parameters(defaults())  # the node's defaults
    if args.free_length_m is None:
        free_m = node.track.unknown_free_share * usable_m
    else:
        free_m = in_range(
            "--free-length-m",
            finite("--free-length-m", args.free_length_m, "m"),
            "m",
            0.0,
            usable_m,
        )
    margin_m = node.track.safety_margin_m
    plan = plan_cut(route, free_m, margin_m, node.decision.retarder_exit_speeds_mps)
    return YardRoute(yard.name, free_m, margin_m, plan)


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
    route = _yard_route(args)
    if route is not None:
        for flag, value, unit in (
            ("--length-m", args.length_m, "m"),
            ("--gradient-permille", args.gradient_permille, "permille"),
        ):
            if value is not None:
                raise InputError(
                    flag, value, unit, "no value with --yard/--track: the route gives its sections"
                )
    method = Method(args.method)
    if route is not None and method is Method.PAPER:
        raise InputError(
            "--method",
            method.value,
            "-",
            "accurate on a yard route: its retarders cap the speed, the paper's "
            "time-stepping has none",
        )
    profile = _profile_from_args(args) if route is None else route.plan.profile
    result = simulate(
        scenario,
        profile,
        ModelLevel(args.model),
        method,
        dt_s=args.dt_s,
        speed_caps_mps=None if route is None else route.plan.speed_caps_mps,
    )
    if args.history:
        write_history(result, args.history, scenario.cut.mass_kg)
    if args.json:
        data = run_to_json(result)
        if route is not None:
            data["route"] = route.to_json()
        print(json.dumps(data, indent=2))
        return 0
    label = scenario.environment.label
    print(f"model {args.model}, method {args.method}, wind {args.wind_mps:+g} m/s ({label})")
    if route is not None:
        print(route.describe())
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
    route = _yard_route(args)
    spec = load_spec(args.distributions)
    if route is None:
        profile = profile_from_file(args.profile) if args.profile else paper_profile()
    else:
        profile = route.plan.profile
    inputs, run = simulate_ensemble(
        profile,
        spec,
        args.samples,
        args.seed,
        speed_caps_mps=None if route is None else route.plan.speed_caps_mps,
        sampling=args.sampling,
    )
    summary = summarise(profile, run, inputs, MC_PERCENTILES, args.seed)
    if args.json:
        data = summary_to_json(summary)
        if route is not None:
            data["route"] = route.to_json()
        print(json.dumps(data, indent=2))
        return 0
    keys = _pct_keys(summary)
    print(f"{summary.samples} samples, seed {summary.seed}")
    if route is not None:
        print(route.describe())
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
    p = sub.add_parser(
        "simulate",
        help="roll one cut, on the paper's section or a profile (free rolling) or on a route "
        "of a yard (--yard/--track, its retarders capping); defaults are the paper's Table 1 "
        "baseline",
    )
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
    p.add_argument(
        "--profile",
        help="a plain profile YAML: section_length_m, section_gradient_permille, "
        "section_extra_resistance_permille (optional), chainage_name, chainage_m",
    )
    add_route_options(p)
    p.add_argument("--history", help="write the run's history to this CSV file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_simulate)


def add_route_options(p: argparse.ArgumentParser) -> None:
    """``--yard``, ``--track`` and ``--free-length-m``: roll on a route of a yard file."""
    node = defaults()
    p.add_argument(
        "--yard",
        metavar="FILE",
        help="roll on a route of this yard file (the README's yard file section), with its "
        "retarders capping the speed at the node's default exit speeds; --track or "
        "--free-length-m alone use the embedded default yard; not with --profile",
    )
    p.add_argument(
        "--track",
        metavar="NAME",
        help="destination track of the route (default: the yard's first track, '1' on the "
        "embedded yard)",
    )
    p.add_argument(
        "--free-length-m",
        type=float,
        metavar="M",
        help="free length of the track [m from its clearance point to the last standing "
        "wagon]; the coupling point is the clearance point + M - track.safety_margin_m "
        f"({node['track.safety_margin_m']:g} m). Default: track.unknown_free_share "
        f"({node['track.unknown_free_share']:g}) of the track's usable length (clearance "
        "point to track end), what the node assumes before any occupancy report",
    )


def add_mc(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``mc``."""
    p = sub.add_parser("mc", help="Monte Carlo envelope at every chainage")
    p.add_argument("--samples", type=int, default=3500, help="ensemble size (default 3500)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--profile",
        help="a plain profile YAML (keys as for simulate); the paper's 60 m section by default",
    )
    add_route_options(p)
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
    p = sub.add_parser(
        "bench",
        help="time the per-sample loop, vectorised stepping and engine, and the release "
        "envelope on the longest route of the default yard through the service and directly",
    )
    p.add_argument("--quick", action="store_true", help="fewer repetitions and loop samples")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_bench)


def add_figures(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``figures``."""
    p = sub.add_parser("figures", help="write PNG figures equivalent to the paper's")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_figures)
