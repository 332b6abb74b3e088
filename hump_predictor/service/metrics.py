"""Running validation metrics of release-time predictions against measured speeds."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hump_predictor.physics.arrays import BoolArray, FloatArray
from hump_predictor.uncertainty.scoring import (
    IntArray,
    Uniformity,
    crps,
    pit,
    uniformity_of,
    with_noise,
)

PIT_BINS = 10  # the PIT histogram's bins: 50 readings per bin at 500 readings


def _no_pit() -> IntArray:
    return np.zeros(PIT_BINS, dtype=np.int64)


@dataclass
class RunningMetrics:
    """Scores of (measured - predicted) speeds [m/s]: bias, MAE, RMSE, P5-P95 coverage, and,
    for the readings scored against their ensemble, the PIT histogram and the mean CRPS.

    ``by_detector`` holds the same scores per detector id (one chainage each).
    """

    count: int = 0
    sum_error: float = 0.0
    sum_abs: float = 0.0
    sum_sq: float = 0.0
    covered: int = 0
    pit_counts: IntArray = field(default_factory=_no_pit)
    scored: int = 0  # readings with a PIT and a CRPS
    sum_crps: float = 0.0
    by_detector: dict[str, RunningMetrics] = field(default_factory=dict)

    def add(
        self,
        error_mps: float,
        inside_interval: bool,
        pit_value: float = math.nan,
        crps_mps: float = math.nan,
        detector: str = "",
    ) -> None:
        """Add one measured-minus-predicted error [m/s], whether P5 <= measured <= P95, and,
        when known, its PIT [-] and CRPS [m/s]; ``detector`` also adds it to that detector's
        scores."""
        self.count += 1
        self.sum_error += error_mps
        self.sum_abs += abs(error_mps)
        self.sum_sq += error_mps * error_mps
        self.covered += int(inside_interval)
        if math.isfinite(pit_value) and math.isfinite(crps_mps):
            self.pit_counts[min(int(pit_value * PIT_BINS), PIT_BINS - 1)] += 1
            self.scored += 1
            self.sum_crps += crps_mps
        if detector:
            self.by_detector.setdefault(detector, RunningMetrics()).add(
                error_mps, inside_interval, pit_value, crps_mps
            )

    @property
    def bias_mps(self) -> float:
        """Mean error [m/s]; NaN before the first measurement."""
        return self.sum_error / self.count if self.count else math.nan

    @property
    def mae_mps(self) -> float:
        """Mean absolute error [m/s]."""
        return self.sum_abs / self.count if self.count else math.nan

    @property
    def rmse_mps(self) -> float:
        """Root-mean-square error [m/s]."""
        return math.sqrt(self.sum_sq / self.count) if self.count else math.nan

    @property
    def coverage(self) -> float:
        """Share of measurements inside the P5-P95 interval [-]."""
        return self.covered / self.count if self.count else math.nan

    @property
    def crps_mps(self) -> float:
        """Mean CRPS of the readings scored against their ensemble [m/s]; NaN without one."""
        return self.sum_crps / self.scored if self.scored else math.nan

    def uniformity(self) -> Uniformity:
        """The PIT histogram and its chi-square test of uniformity."""
        return uniformity_of(self.pit_counts.copy())


def reading_scores(
    speed_mps: FloatArray,
    arrived: BoolArray,
    chainage_m: FloatArray,
    reading_chainage_m: float,
    measured_mps: float,
    detector_sigma_mps: float,
    seed: int,
) -> tuple[float, float]:
    """The PIT [-] and CRPS [m/s] of one reading against its cut's ensemble.

    Each member's speed is interpolated linearly to the reading's chainage (a member that
    did not arrive counts as 0 m/s, as in the envelope), then given the detector's error:
    the ensemble of the reading, not of the true speed.

    Parameters
    ----------
    speed_mps : ndarray, shape (n, k)
        The members' speeds at the report chainages [m/s] (NaN where not arrived).
    arrived : ndarray of bool, shape (n, k)
    chainage_m : ndarray, shape (k,)
        The report chainages, ascending [m].
    reading_chainage_m, measured_mps : float
        The reading [m], [m/s]; beyond the last report chainage it is held at the last.
    detector_sigma_mps : float
        The detector's standard error [m/s].
    seed : int
        For the detector errors and the PIT's randomisation: the same reading scores the same.
    """
    speeds = np.where(arrived, speed_mps, 0.0)
    # the weights np.interp gives each report chainage, the same for every member
    weights = np.array(
        [np.interp(reading_chainage_m, chainage_m, unit) for unit in np.eye(chainage_m.size)]
    )
    members = speeds @ weights
    rng = np.random.default_rng(seed)
    reading = with_noise(members[None, :], detector_sigma_mps, rng)
    observed = np.array([measured_mps])
    return float(pit(reading, observed, rng)[0]), float(crps(reading, observed)[0])
