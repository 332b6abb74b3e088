"""PNG figures equivalent to the paper's Figs. 4-9, drawn headless (Agg).

Every function takes the output folder and returns the path(s) of the PNG files it wrote.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from hump_predictor.paper import published as paper
from hump_predictor.paper.studies import (
    TABLE4_SAMPLING,
    TABLE4_SEED,
    factorial_study,
    response_surface,
    table2,
    table4_spec,
    wind_histories,
)
from hump_predictor.physics.profile import paper_profile
from hump_predictor.uncertainty.ensemble import rank_correlations, simulate

_WIND_STYLE = {
    -12.0: ("tab:blue", "12 m/s headwind"),
    0.0: ("tab:gray", "calm"),
    12.0: ("tab:red", "12 m/s tailwind"),
}


def _save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` as PNG at 120 dpi, close it, and return ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def fig4_levels(out: Path) -> Path:
    """End speed of the three model levels for both masses and three winds."""
    rows = table2()
    labels = [f"{r.loading}\n{r.wind_mps:+.0f} m/s" for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for offset, key, name in (
        (-0.27, "ideal_mps", "ideal (gravity only)"),
        (0.0, "constant_mps", "constant resistance"),
        (0.27, "relative_wind_mps", "relative wind"),
    ):
        values = [getattr(r, key) for r in rows]
        bars = ax.bar(x + offset, values, width=0.26, label=name)
        ax.bar_label(bars, fmt="%.2f", fontsize=7)
    ax.set_xticks(x, labels)
    ax.set_ylabel("end speed at 60 m [m/s]")
    ax.set_ylim(2.5, 5.2)
    ax.set_title("Fig. 4: end speed by model level")
    ax.legend(loc="upper center", ncol=3, fontsize=8)
    return _save(fig, out / "fig4_model_levels.png")


def fig5_6_histories(out: Path) -> tuple[Path, Path]:
    """v(s) and v(t) for the loaded wagon in headwind, calm and tailwind."""
    runs = wind_histories()
    paths = []
    for name, xkey, xlabel, title in (
        (
            "fig5_speed_distance.png",
            "chainage_m",
            "distance from release [m]",
            "Fig. 5: speed along the section (68 t)",
        ),
        (
            "fig6_speed_time.png",
            "time_s",
            "time after release [s]",
            "Fig. 6: speed over time (68 t)",
        ),
    ):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for wind, run in runs.items():
            colour, label = _WIND_STYLE[wind]
            ax.plot(
                getattr(run.history, xkey)[0],
                run.history.speed_mps[0],
                color=colour,
                label=f"{label}: {run.end.speed_mps:.3f} m/s",
            )
        ax.set_xlabel(xlabel)
        ax.set_ylabel("speed [m/s]")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend()
        paths.append(_save(fig, out / name))
    return paths[0], paths[1]


def fig7_factorial(out: Path) -> Path:
    """Main effects and pairwise interactions of the 2^4 design."""
    result = factorial_study()
    effects = {**result.main, **{k.replace(":", " x "): v for k, v in result.interaction.items()}}
    names = sorted(effects, key=lambda k: abs(effects[k]))
    fig, ax = plt.subplots(figsize=(7, 5))
    values = [effects[k] for k in names]
    colours = ["tab:red" if v < 0 else "tab:blue" for v in values]
    bars = ax.barh(names, values, color=colours)
    ax.bar_label(bars, fmt="%+.3f", fontsize=8, padding=2)
    ax.axvline(0, color="black", linewidth=0.8)
    ax.set_xlabel("effect on end speed, high minus low [m/s]")
    ax.set_title("Fig. 7: factorial main effects and interactions")
    ax.set_xlim(-0.6, 1.05)
    return _save(fig, out / "fig7_factorial_effects.png")


def fig8_surface(out: Path) -> Path:
    """End speed over gradient x resistance, other inputs at the baseline."""
    grades = np.linspace(15.0, 21.0, 61)
    resistances = np.linspace(1.8, 4.2, 49)
    speed = response_surface(grades, resistances)
    fig, ax = plt.subplots(figsize=(7, 5))
    filled = ax.contourf(resistances, grades, speed, levels=20, cmap="viridis")
    lines = ax.contour(resistances, grades, speed, levels=10, colors="white", linewidths=0.6)
    ax.clabel(lines, fmt="%.2f", fontsize=7)
    fig.colorbar(filled, ax=ax, label="end speed [m/s]")
    ax.set_xlabel("equivalent resistance f_eq [permille]")
    ax.set_ylabel("gradient i [permille]")
    ax.set_title(
        "Fig. 8: response surface (iso-speed lines show the\n"
        "gradient-resistance identifiability problem)"
    )
    return _save(fig, out / "fig8_response_surface.png")


def fig9_monte_carlo(out: Path) -> tuple[Path, Path]:
    """Histogram of the Table 4 end speeds, and their rank correlations with the inputs."""
    spec = table4_spec()
    inputs, run = simulate(
        paper_profile(), spec, paper.TABLE4_SAMPLES, TABLE4_SEED, sampling=TABLE4_SAMPLING
    )
    speed = run.speed_mps[:, -1]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.hist(speed, bins=50, color="tab:blue", alpha=0.8)
    for q, style in zip(np.percentile(speed, [5, 50, 95]), (":", "-", ":"), strict=True):
        ax.axvline(q, color="black", linestyle=style, linewidth=1)
        ax.text(q, ax.get_ylim()[1] * 0.95, f" {q:.3f}", fontsize=8)
    ax.set_xlabel("end speed at 60 m [m/s]")
    ax.set_ylabel("samples")
    ax.set_title(
        f"Fig. 9: Monte Carlo end speed, {paper.TABLE4_SAMPLES} samples (P5, P50, P95 marked)"
    )
    hist = _save(fig, out / "fig9_monte_carlo_histogram.png")
    rho = rank_correlations(inputs, speed[:, None])
    labels = {
        "gradient_offset_permille": "gradient",
        "wind_mps": "wind",
        "resistance_permille": "resistance",
        "mass_kg": "mass",
        "kappa": "kappa",
        "frontal_area_m2": "frontal area",
        "drag_coefficient": "C_D",
        "release_speed_mps": "release speed",
    }
    names = sorted(rho, key=lambda k: abs(rho[k][0]))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    values = [rho[k][0] for k in names]
    bars = ax.barh(
        [labels.get(k, k) for k in names],
        values,
        color=["tab:red" if v < 0 else "tab:blue" for v in values],
    )
    ax.bar_label(bars, fmt="%+.3f", fontsize=8, padding=2)
    ax.axvline(0, color="black", linewidth=0.8)
    ax.set_xlim(-0.5, 0.9)
    ax.set_xlabel("Spearman rank correlation with end speed [-]")
    ax.set_title("Rank correlations of the Monte Carlo inputs")
    return hist, _save(fig, out / "fig9b_rank_correlations.png")


def write_figures(out: Path) -> list[Path]:
    """Write every figure into ``out`` (created if needed); return the paths."""
    out.mkdir(parents=True, exist_ok=True)
    return [
        fig4_levels(out),
        *fig5_6_histories(out),
        fig7_factorial(out),
        fig8_surface(out),
        *fig9_monte_carlo(out),
    ]


#: The most readings a validation plot draws; a larger set is drawn as a seeded sample.
MAX_PLOTTED_READINGS = 20_000
_PLOTTED = (
    "measured_mps",
    "predicted_p05_mps",
    "predicted_p50_mps",
    "predicted_p95_mps",
    "error_mps",
    "wind_mps",
    "mass_kg",
    "release_speed_mps",
    "chainage_m",
)
#: The columns :func:`calibration_figures` reads.
PLOTTED_COLUMNS = ("loading", *_PLOTTED)


def calibration_figures(
    columns: Mapping[str, np.ndarray], out: Path, max_points: int = MAX_PLOTTED_READINGS
) -> list[Path]:
    """Blind validation plots: measured against predicted speed, and the residuals
    against wind, mass, release speed and chainage, coloured by loading state.

    Parameters
    ----------
    columns : mapping of str to ndarray, each shape (n,)
        One entry per scored measurement: ``loading`` (labels) and the numbers
        ``measured_mps``, ``predicted_p05_mps``, ``predicted_p50_mps``,
        ``predicted_p95_mps``, ``error_mps`` [m/s], ``wind_mps`` [m/s], ``mass_kg``
        [kg], ``release_speed_mps`` [m/s] and ``chainage_m`` [m].
    out : Path
        Output folder, created if needed.
    max_points : int
        Above this many readings the plots draw a seeded sample of this size (a year of
        readings would bury its own pattern), and their titles say so.

    Returns
    -------
    list of Path
        The two PNG files written.
    """
    out.mkdir(parents=True, exist_ok=True)
    n = len(columns["loading"])
    pick_all = np.arange(n)
    note = ""
    if n > max_points:
        pick_all = np.sort(np.random.default_rng(0).choice(n, max_points, replace=False))
        note = f" ({max_points:,} of {n:,} readings)"
    data = {key: np.asarray(columns[key])[pick_all] for key in ("loading", *_PLOTTED)}
    for key in _PLOTTED:
        if not np.issubdtype(data[key].dtype, np.number):
            raise TypeError(f"calibration_figures: {key!r} holds {data[key].dtype}, not numbers")
    colours = {"loaded": "tab:blue", "empty": "tab:orange", "unknown": "tab:gray"}
    fig, ax = plt.subplots(figsize=(6, 6))
    for loading, colour in colours.items():
        pick = data["loading"] == loading
        if pick.any():
            p05, p50, p95 = (data[f"predicted_p{p}_mps"][pick] for p in ("05", "50", "95"))
            ax.errorbar(
                p50,
                data["measured_mps"][pick],
                xerr=[p50 - p05, p95 - p50],
                fmt="o",
                ms=3,
                alpha=0.5,
                color=colour,
                elinewidth=0.5,
                label=loading,
            )
    top = max([*data["measured_mps"], *data["predicted_p95_mps"], 1.0])
    ax.plot([0, top], [0, top], color="black", linewidth=0.8)
    ax.set_xlabel("predicted speed, P50 with P5-P95 [m/s]")
    ax.set_ylabel("measured speed [m/s]")
    ax.set_title(f"Blind validation: measured against predicted{note}")
    ax.legend()
    paths = [_save(fig, out / "validation_measured_vs_predicted.png")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey=True)
    for ax, (key, label) in zip(
        axes.ravel(),
        (
            ("wind_mps", "track wind [m/s], + = tailwind"),
            ("mass_kg", "cut mass [kg]"),
            ("release_speed_mps", "release speed [m/s]"),
            ("chainage_m", "detector chainage [m]"),
        ),
        strict=True,
    ):
        for loading, colour in colours.items():
            pick = data["loading"] == loading
            ax.scatter(
                data[key][pick],
                data["error_mps"][pick],
                s=6,
                alpha=0.5,
                color=colour,
                label=loading,
            )
        ax.axhline(0, color="black", linewidth=0.8)
        ax.set_xlabel(label)
        ax.set_ylabel("measured - predicted P50 [m/s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Blind validation residuals{note}")
    paths.append(_save(fig, out / "validation_residuals.png"))
    return paths
