"""The paper's tables recomputed, as JSON-ready data and as side-by-side text."""

from __future__ import annotations

from typing import TypedDict

from hump_predictor.paper import published as paper
from hump_predictor.paper.studies import (
    factorial_study,
    table2,
    table4,
    table4_sensitivity,
    verification,
)
from hump_predictor.physics.arrays import FloatArray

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


class VerificationData(TypedDict):
    """Section 2.5: end speeds [m/s] and their relative difference [-]."""

    analytic_mps: float
    numeric_mps: float
    relative_difference: float
    first_past_end_mps: float


class Table2Data(TypedDict):
    """One row of Table 2: speeds [m/s], deviations [%], time [s], energy [J]."""

    loading: str
    mass_kg: float
    wind_mps: float
    ideal_mps: float
    constant_mps: float
    relative_wind_mps: float
    ideal_deviation_pct: float
    constant_deviation_pct: float
    time_s: float
    energy_J: float


class EndPercentiles(TypedDict):
    """P5, P50 and P95 at the end of the 60 m section, in the quantity's unit."""

    p5: float
    p50: float
    p95: float


class MonteCarloData(TypedDict):
    """Table 4: end speed [m/s], time [s], energy [J]; rank correlations [-]."""

    samples: int
    seed: int | tuple[int, ...]
    speed_mps: EndPercentiles
    time_s: EndPercentiles
    energy_J: EndPercentiles
    spearman: dict[str, float]


class SensitivityData(TypedDict):
    """Table 4 under one choice of distributions (units as in MonteCarloData)."""

    distributions: str
    samples: int
    speed_mps: EndPercentiles
    time_p50_s: float
    energy_p50_J: float
    spearman: dict[str, float]


class ReproduceData(TypedDict):
    """Every reproduced study, keyed as ``hump-predictor reproduce --json`` prints it."""

    verification: VerificationData
    table2: list[Table2Data]
    factorial: dict[str, float]
    monte_carlo: MonteCarloData
    monte_carlo_sensitivity: list[SensitivityData]


def reproduce_data() -> ReproduceData:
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


def _end_percentiles(values: FloatArray) -> EndPercentiles:
    """P5, P50 and P95 at the last chainage of a (3, k) percentile table."""
    return {"p5": float(values[0, -1]), "p50": float(values[1, -1]), "p95": float(values[2, -1])}


def monte_carlo_data() -> MonteCarloData:
    """Table 4 recomputed: percentiles at 60 m and Spearman correlations with end speed."""
    mc = table4()
    speed_rho = mc.spearman["speed"]
    return {
        "samples": mc.samples,
        "seed": mc.seed,
        "speed_mps": _end_percentiles(mc.speed_mps),
        "time_s": _end_percentiles(mc.time_s),
        "energy_J": _end_percentiles(mc.energy_j),
        "spearman": {key: float(speed_rho[field][-1]) for key, field in SPEARMAN_KEYS.items()},
    }


def sensitivity_data() -> list[SensitivityData]:
    """Table 4 at 60 m under other defensible distribution choices (random draws)."""
    rows: list[SensitivityData] = []
    for name, mc in table4_sensitivity().items():
        rho = mc.spearman["speed"]
        rows.append(
            {
                "distributions": name,
                "samples": mc.samples,
                "speed_mps": _end_percentiles(mc.speed_mps),
                "time_p50_s": float(mc.time_s[1, -1]),
                "energy_p50_J": float(mc.energy_j[1, -1]),
                "spearman": {
                    k: float(rho[SPEARMAN_KEYS[k]][-1]) for k in ("gradient", "wind", "resistance")
                },
            }
        )
    return rows


def _diff(ours: float, theirs: float | None, fmt: str) -> str:
    """``ours``, ``theirs`` and their difference in format ``fmt``; dashes without theirs."""
    if theirs is None:
        return f"{ours:{fmt}} {'-':>9} {'-':>9}"
    return f"{ours:{fmt}} {theirs:{fmt}} {ours - theirs:+{fmt}}"


def reproduce_text(data: ReproduceData) -> str:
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
        ours = (row["ideal_mps"], row["constant_mps"], row["relative_wind_mps"])
        cells = " | ".join(_diff(o, r, "9.4f") for o, r in zip(ours, ref, strict=True))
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
    for values, key, label, scale, fmt in (
        (mc["speed_mps"], "speed_mps", "end speed [m/s]", 1.0, "9.3f"),
        (mc["time_s"], "time_s", "travel time [s]", 1.0, "9.2f"),
        (mc["energy_J"], "energy_J", "end kinetic energy [MJ]", 1e-6, "9.3f"),
    ):
        by_p = (("p5", values["p5"]), ("p50", values["p50"]), ("p95", values["p95"]))
        for i, (p, value) in enumerate(by_p):
            theirs = paper.TABLE4[key][i] * scale
            out.append(
                f"  {label:26} {p.upper():>4}          " + _diff(value * scale, theirs, fmt)
            )
    for name, value in mc["spearman"].items():
        out.append(
            f"  Spearman rho, {name:16}           "
            + _diff(value, paper.SPEARMAN.get(name), "9.3f")
        )
    choices = data["monte_carlo_sensitivity"]
    out += [
        "",
        f"Table 4 sensitivity to the distributions, {choices[0]['samples']} random draws "
        "each: speed P5/P50/P95 [m/s], time P50 [s], energy P50 [MJ], rho gradient/"
        "wind/resistance",
    ]
    for choice in choices:
        speed, rho = choice["speed_mps"], choice["spearman"]
        out.append(
            f"  {choice['distributions']:61} {speed['p5']:.3f} {speed['p50']:.3f}"
            f" {speed['p95']:.3f}"
            f"  {choice['time_p50_s']:.2f}  {choice['energy_p50_J'] / 1e6:.3f}"
            f"  {rho['gradient']:+.3f} {rho['wind']:+.3f} {rho['resistance']:+.3f}"
        )
    return "\n".join(out)
