"""Running validation metrics of release-time predictions against measured speeds."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class RunningMetrics:
    """Bias, MAE, RMSE and P5-P95 coverage of (measured - predicted P50) speed errors [m/s]."""

    count: int = 0
    sum_error: float = 0.0
    sum_abs: float = 0.0
    sum_sq: float = 0.0
    covered: int = 0

    def add(self, error_mps: float, inside_interval: bool) -> None:
        """Add one measured-minus-predicted error [m/s] and whether P5 <= measured <= P95."""
        self.count += 1
        self.sum_error += error_mps
        self.sum_abs += abs(error_mps)
        self.sum_sq += error_mps * error_mps
        self.covered += int(inside_interval)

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
