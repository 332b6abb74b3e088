"""The paper's tables recomputed, as JSON-ready data and as side-by-side text."""

from __future__ import annotations

from hump_predictor.paper import published as paper
from hump_predictor.paper.studies import (
    factorial_study,
    table2,
    table4,
    table4_sensitivity,
    verification,
)

SPEARMAN_KEYS = {
    "gradient": "gradient_offset_permille",
    "wind": "wind_mps",
    "resistance": "resistance_permille",
    "mass": "mass_kg",
    "kappa": "kappa",
    "area": "frontal_area_m2",
    "cd": "drag_coefficient",
    "v0": "release_speed_mps",
}


def reproduce_data() -> dict:
    """Every reproduced study, keyed as ``hump-predictor reproduce --json`` prints it."""
    check = verification()
    fact = factorial_study()
    return {
        "verification": {
            "analytic_mps": check.analytic_mps,
            "numeric_mps": check.numeric_mps,
            "relative_difference": check.relative_difference,
            "first_past_end_mps": check.first_past_end_mps,
        },
        "table2": [
            {
                "loading": row.loading,
                "mass_kg": row.mass_kg,
                "wind_mps": row.wind_mps,
                "ideal_mps": row.ideal_mps,
                "constant_mps": row.constant_mps,
                "relative_wind_mps": row.relative_wind_mps,
                "ideal_deviation_pct": row.ideal_deviation_pct,
                "constant_deviation_pct": row.constant_deviation_pct,
                "time_s": row.time_s,
                "energy_J": row.energy_J,
            }
            for row in table2()
        ],
        "factorial": {**fact.main, **fact.interaction},
        "monte_carlo": monte_carlo_data(),
        "monte_carlo_sensitivity": sensitivity_data(),
    }


def monte_carlo_data() -> dict:
    """Table 4 recomputed: percentiles at 60 m and Spearman correlations with end speed."""
    mc = table4()

    def pct(values) -> dict:
        return {
            "p5": float(values[0, -1]),
            "p50": float(values[1, -1]),
            "p95": float(values[2, -1]),
        }

    speed_rho = mc.spearman["speed"]
    return {
        "samples": mc.samples,
        "seed": mc.seed,
        "speed_mps": pct(mc.speed_mps),
        "time_s": pct(mc.time_s),
        "energy_J": pct(mc.energy_j),
        "spearman": {key: float(speed_rho[field][-1]) for key, field in SPEARMAN_KEYS.items()},
    }


def sensitivity_data() -> list[dict]:
    """Table 4 at 60 m under other defensible distribution choices (random draws)."""
    rows = []
    for name, mc in table4_sensitivity().items():
        rho = mc.spearman["speed"]
        rows.append(
            {
                "distributions": name,
                "samples": mc.samples,
                "speed_mps": {
                    p: float(mc.speed_mps[i, -1]) for i, p in enumerate(("p5", "p50", "p95"))
                },
                "time_p50_s": float(mc.time_s[1, -1]),
                "energy_p50_J": float(mc.energy_j[1, -1]),
                "spearman": {
                    k: float(rho[SPEARMAN_KEYS[k]][-1]) for k in ("gradient", "wind", "resistance")
                },
            }
        )
    return rows


def _diff(ours: float, theirs: float | None, fmt: str) -> str:
    if theirs is None:
        return f"{ours:{fmt}} {'-':>9} {'-':>9}"
    return f"{ours:{fmt}} {theirs:{fmt}} {ours - theirs:+{fmt}}"


def reproduce_text(data: dict) -> str:
    """Render :func:`reproduce_data` as plain-text tables: ours, the paper's, the difference."""
    v, pv = data["verification"], paper.VERIFICATION
    out = [
        "Verification (Section 2.5, Eq. 5, C_D = 0)            ours     paper      diff",
        "  Eq. 5 analytic end speed [m/s]          "
        + _diff(v["analytic_mps"], pv["analytic_mps"], "9.6f"),
        "  paper method, interpolated at L [m/s]   " + _diff(v["numeric_mps"], None, "9.6f"),
        "  paper method, first state past L [m/s]  "
        + _diff(v["first_past_end_mps"], pv["numeric_mps"], "9.6f"),
        "  relative difference, interpolated [%]   "
        + _diff(100 * v["relative_difference"], 100 * pv["relative_difference"], "9.4f"),
        "",
        "Table 2 (accurate method): end speed [m/s], each cell ours / paper / diff",
        f"  {'loading':7} {'wind':>5} | {'ideal':^29} | {'constant':^29} | {'relative wind':^29}",
    ]
    for row in data["table2"]:
        ref = paper.TABLE2[(row["loading"], row["mass_kg"], row["wind_mps"])]
        keys = ("ideal_mps", "constant_mps", "relative_wind_mps")
        cells = " | ".join(_diff(row[key], ref[i], "9.4f") for i, key in enumerate(keys))
        out.append(f"  {row['loading']:7} {row['wind_mps']:+5.0f} | {cells}")
    out += ["", "Table 2 deviations [%], loaded time [s] and energy [MJ]: ours / paper / diff"]
    for row in data["table2"]:
        dev = paper.TABLE2_DEVIATION_PCT[(row["loading"], row["wind_mps"])]
        line = (
            f"  {row['loading']:7} {row['wind_mps']:+5.0f}  ideal "
            + _diff(row["ideal_deviation_pct"], dev[0], "9.2f")
            + "  constant "
            + _diff(row["constant_deviation_pct"], dev[1], "9.2f")
        )
        wind = row["wind_mps"]
        if row["loading"] == "loaded" and wind in paper.LOADED_TIME_S:
            line += "  time " + _diff(row["time_s"], paper.LOADED_TIME_S[wind], "9.3f")
            line += "  energy " + _diff(
                row["energy_J"] / 1e6, paper.LOADED_ENERGY_J[wind] / 1e6, "9.4f"
            )
        out.append(line)
    out += [
        "",
        "Table 3: 2^4 factorial effects on end speed [m/s]" + " " * 8 + "ours     paper      diff",
    ]
    for name, value in data["factorial"].items():
        out.append(f"  {name:40} " + _diff(value, paper.FACTORIAL.get(name), "9.4f"))
    mc = data["monte_carlo"]
    out += [
        "",
        f"Table 4: Monte Carlo, {mc['samples']} samples, seed {mc['seed']}"
        + " " * 14
        + "ours     paper      diff",
    ]
    for key, label, scale, fmt in (
        ("speed_mps", "end speed [m/s]", 1.0, "9.3f"),
        ("time_s", "travel time [s]", 1.0, "9.2f"),
        ("energy_J", "end kinetic energy [MJ]", 1e-6, "9.3f"),
    ):
        for i, p in enumerate(("p5", "p50", "p95")):
            ours = mc[key][p] * scale
            theirs = paper.TABLE4[key][i] * scale
            out.append(f"  {label:26} {p.upper():>4}          " + _diff(ours, theirs, fmt))
    for name, value in mc["spearman"].items():
        out.append(
            f"  Spearman rho, {name:16}           "
            + _diff(value, paper.SPEARMAN.get(name), "9.3f")
        )
    rows = data["monte_carlo_sensitivity"]
    out += [
        "",
        f"Table 4 sensitivity to the distributions, {rows[0]['samples']} random draws "
        "each: speed P5/P50/P95 [m/s], time P50 [s], energy P50 [MJ], rho gradient/"
        "wind/resistance",
    ]
    for row in rows:
        v, rho = row["speed_mps"], row["spearman"]
        out.append(
            f"  {row['distributions']:61} {v['p5']:.3f} {v['p50']:.3f} {v['p95']:.3f}"
            f"  {row['time_p50_s']:.2f}  {row['energy_p50_J'] / 1e6:.3f}"
            f"  {rho['gradient']:+.3f} {rho['wind']:+.3f} {rho['resistance']:+.3f}"
        )
    return "\n".join(out)
