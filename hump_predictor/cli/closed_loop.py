"""``hump-predictor closed-loop``: does the exit-speed advice work?

Runs :func:`hump_predictor.synthetic.closed_loop.run_closed_loop` (the service in closed loop
with a synthetic truth whose retarders obey its advice, and the same cuts at today's fixed
exit speeds) and prints the outcomes from the truth side by side: a table, or ``--json``.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.params.declarations import defaults
from hump_predictor.synthetic.closed_loop import (
    ACTUATOR_SCALE,
    FILL_KNOWN_M,
    LATENCY_S,
    run_closed_loop,
    summary,
)


def add_closed_loop(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``closed-loop``."""
    p = sub.add_parser(
        "closed-loop",
        help="the exit-speed advice in closed loop with a synthetic truth that obeys it, "
        "against today's fixed exit speeds on the same cuts: outcomes from the truth",
    )
    p.add_argument("--cuts", type=int, default=500, help="cuts in all (default 500)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--actuator-scale",
        type=float,
        default=ACTUATOR_SCALE,
        help="a truth retarder's exit-speed error over the node's control sigma "
        f"(decision.retarder_control_sigma_mps) (default {ACTUATOR_SCALE:g}: as the node "
        "assumes; above 1: a worse actuator than it assumes)",
    )
    p.add_argument(
        "--latency-s",
        type=float,
        default=LATENCY_S,
        help="an envelope steers a retarder only if published this long before the cut "
        f"reaches it [s] (default {LATENCY_S:g})",
    )
    p.add_argument(
        "--exact-fill",
        action="store_true",
        help="tell the node each track's exact fill just before each release (the advice "
        "without the node's track-fill errors)",
    )
    p.add_argument("--params", help="node parameter file (policies, retarders, yard.file, ...)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_closed_loop)


def _cmd_closed_loop(args: argparse.Namespace) -> int:
    config = PredictorConfig.from_parameters(
        parameters_from_file(args.params) if args.params else defaults()
    )
    report = run_closed_loop(
        config,
        cuts=args.cuts,
        seed=args.seed,
        actuator_scale=args.actuator_scale,
        latency_s=args.latency_s,
        exact_fill=args.exact_fill,
    )
    figures = summary(report)
    print(json.dumps(figures, indent=2) if args.json else format_summary(figures))
    return 0


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100.0 * value:.1f} %"


def _mps(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def format_summary(figures: dict[str, Any]) -> str:
    """The closed-loop figures (:func:`~hump_predictor.synthetic.closed_loop.summary`) as
    text tables: both runs side by side, then feasibility and f_eq precision."""
    advice, fixed = figures["advice"], figures["fixed"]
    lines = [
        f"closed loop: {figures['cuts']} cuts over {figures['days']} days, seed "
        f"{figures['seed']}; advice policy {figures['policy']!r}, empty window "
        f"{figures['empty_window_policy']!r}; truth actuator error "
        f"{figures['actuator_scale']:g} x the node's control sigma, latency "
        f"{figures['latency_s']:g} s; "
        + ("exact track fill before each release; " if figures.get("exact_fill") else "")
        + f"{_pct(figures['advised_brakings_share'])} of the brakings steered by an advice",
        "",
        f"{'outcome (from the truth)':<44}{'advice':>12}{'fixed':>12}",
    ]
    limit = figures["max_coupling_speed_mps"]
    rows = [
        (f"coupling above {limit:g} m/s", "overspeed_share", _pct),
        ("stopping short of the coupling point", "stop_short_share", _pct),
        ("  of those feasible at the last retarder", "stop_short_share_feasible_at_last", _pct),
        (
            f"    and coupling point known within {FILL_KNOWN_M:g} m",
            "stop_short_share_feasible_at_last_fill_known",
            _pct,
        ),
        ("coupling speed P5 [m/s]", "coupling_speed_p05_mps", _mps),
        ("coupling speed P50 [m/s]", "coupling_speed_p50_mps", _mps),
        ("coupling speed P95 [m/s]", "coupling_speed_p95_mps", _mps),
    ]
    for label, key, fmt in rows:
        lines.append(f"{label:<44}{fmt(advice[key]):>12}{fmt(fixed[key]):>12}")
    lines.append(
        f"{'gap violations at parting switches':<44}"
        f"{advice['gap_violations']:>8} /{advice['switch_pairs']:<3}"
        f"{fixed['gap_violations']:>8} /{fixed['switch_pairs']:<3}"
    )
    lines += [
        "",
        f"{'by track fill':<14}{'cuts':>6}{'feasible':>11}{'feasible':>11}"
        f"{'overspeed':>12}{'overspeed':>11}{'stop short':>12}{'stop short':>12}",
        f"{'':<14}{'':>6}{'release':>11}{'last ret.':>11}{'advice':>12}{'fixed':>11}"
        f"{'advice':>12}{'fixed':>12}",
    ]
    for name, feasible in figures["feasible_window"].items():
        a = advice["by_fill"].get(name, advice)
        f = fixed["by_fill"].get(name, fixed)
        lines.append(
            f"{name:<14}{feasible['cuts']:>6}{_pct(feasible['at_release']):>11}"
            f"{_pct(feasible['at_last_retarder']):>11}{_pct(a['overspeed_share']):>12}"
            f"{_pct(f['overspeed_share']):>11}{_pct(a['stop_short_share']):>12}"
            f"{_pct(f['stop_short_share']):>12}"
        )
    lines += ["", "f_eq the service knew when the cut reached each braking position [permille]:"]
    for position, row in figures["feq_precision"].items():
        lines.append(
            f"  {position:<8} posterior std P50 {row['posterior_std_p50_permille']:.3f}, "
            f"P90 {row['posterior_std_p90_permille']:.3f}; RMS error of its mean "
            f"{row['error_rms_permille']:.3f} ({row['cuts']} cuts)"
        )
    targets = figures["targets"]
    lines += [
        "",
        f"targets: overspeed <= {_pct(targets['overspeed_share_max'])}: "
        f"{'met' if targets['overspeed_met'] else 'NOT met'}; below the baseline: "
        f"{'yes' if targets['overspeed_below_baseline'] else 'NO'}; stops short among the "
        f"feasible <= {_pct(targets['stop_short_feasible_max'])}: "
        + {True: "met", False: "NOT met", None: "no cut feasible"}[
            targets["stop_short_feasible_met"]
        ],
    ]
    return "\n".join(lines)
