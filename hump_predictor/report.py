"""The paper's tables recomputed, as JSON-ready data and as side-by-side text."""

from __future__ import annotations

from . import paper
from .studies import factorial_study, table2, verification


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
    }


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
        f"  {'loading':7} {'wind':>5} | {'ideal':^29} | {'constant':^29} | "
        f"{'relative wind':^29}",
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
    out += ["", "Table 3: 2^4 factorial effects on end speed [m/s]" + " " * 8
            + "ours     paper      diff"]
    for name, value in data["factorial"].items():
        out.append(f"  {name:40} " + _diff(value, paper.FACTORIAL.get(name), "9.4f"))
    return "\n".join(out)
