"""The blind validation's probabilistic scores: coverage per detector, PIT, CRPS.

``calibrate`` prints them, draws them (coverage against chainage and the PIT histogram) and
compares a challenger with the champion on them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hump_predictor.calibration.scored import Scored
from hump_predictor.uncertainty.scoring import Scores, scores

#: The band's promise and the range per detector the issue's targets ask for [-].
TARGET_COVERAGE = 0.90
DETECTOR_RANGE = (0.85, 0.95)
REJECTED_P = 0.01  # a PIT histogram is judged not uniform below this p-value


def scorecard(scored: Scored) -> Scores:
    """The scores of blind validation readings (:class:`~hump_predictor.calibration.scored.Scored`:
    ``detector_id``, ``chainage_m`` [m], ``inside``, ``pit`` [-], ``crps_mps`` [m/s],
    ``predicted_p05_mps`` and ``predicted_p95_mps`` [m/s])."""
    return scores(
        scored.texts("detector_id"),
        scored.column("chainage_m"),
        scored.column("inside"),
        scored.column("pit"),
        scored.column("crps_mps"),
        scored.column("predicted_p95_mps") - scored.column("predicted_p05_mps"),
    )


def scorecard_lines(result: Scores) -> list[str]:
    """The report's lines: coverage, mean band width per detector, PIT histogram and tests,
    CRPS."""
    u = result.uniformity
    lines = [
        f" P5-P95 coverage {result.coverage:.1%} of {result.n} readings, "
        f"CRPS {result.crps_mps:.4f} m/s",
        " per detector (mean chainage, readings, coverage, mean P5-P95 width):",
    ]
    d = result.by_detector
    for name, where, count, covered, width in zip(
        d.detector, d.chainage_m, d.count, d.coverage, d.width_mps, strict=True
    ):
        low, high = DETECTOR_RANGE
        flag = "" if low <= covered <= high else f"  <- outside {low:.0%}-{high:.0%}"
        lines.append(
            f"  {name:15} {where:7.1f} m n={count:4d} coverage {covered:6.1%} "
            f"width {width:.3f} m/s{flag}"
        )
    if u.n == 0:
        return [*lines, " PIT: no reading was scored against its ensemble"]
    verdict = "not rejected" if u.p_value >= REJECTED_P else "REJECTED"
    lines += [
        f" PIT histogram ({u.counts.size} bins, {u.n} readings): "
        + " ".join(str(c) for c in u.counts),
        f"  uniformity {verdict} at {REJECTED_P:.0%}: chi2 {u.chi2:.1f} ({u.dof} dof) "
        f"p = {u.p_value:.4f}, KS p = {u.ks_p_value:.4f}",
    ]
    return lines


def scorecard_figure(result: Scores, out: Path) -> Path:
    """``validation_calibration.png`` in ``out``: coverage against chainage per detector,
    with the target and the per-detector range, beside the PIT histogram as a density."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    d = result.by_detector
    left.axhspan(*DETECTOR_RANGE, color="tab:green", alpha=0.12, label="85-95 %")
    left.axhline(TARGET_COVERAGE, color="tab:green", linewidth=1.0, label="90 % promise")
    left.plot(d.chainage_m, d.coverage, "o-", color="tab:blue", label="blind coverage")
    for name, x, y in zip(d.detector, d.chainage_m, d.coverage, strict=True):
        left.annotate(
            name,
            (x, y),
            fontsize=7,
            rotation=30,
            xytext=(3, 3),
            ha="left",
            textcoords="offset points",
        )
    left.set_xlabel("chainage [m from the release point]")
    left.set_ylabel("share of readings inside P5-P95 [-]")
    left.set_ylim(0.5, 1.02)
    left.legend(loc="lower left", fontsize=8)
    left.set_title(f"coverage per detector ({result.n} readings)")
    u = result.uniformity
    edges = np.linspace(0.0, 1.0, u.counts.size + 1)
    right.bar(edges[:-1], u.density, width=np.diff(edges), align="edge", edgecolor="white")
    right.axhline(1.0, color="black", linewidth=1.0, label="uniform")
    right.set_xlabel("PIT: rank of the reading in its ensemble [-]")
    right.set_ylabel("density [-]")
    right.set_title(f"PIT: chi2 p = {u.p_value:.3g}, KS p = {u.ks_p_value:.3g}")
    right.legend(loc="upper center", fontsize=8)
    fig.tight_layout()
    path = out / "validation_calibration.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
