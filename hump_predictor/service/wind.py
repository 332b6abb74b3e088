"""Anemometer samples to the track-aligned wind distribution of the ensemble.

Each sample is projected onto the direction of motion (positive = tailwind)
and kept.  The wind a cut meets has two parts:

- a constant per sample, common to the whole route: normal around the mean of the
  last ``window_s``, with a spread of at least ``sigma_floor_mps`` and at least
  ``gust_factor`` times the mean gust excess (gust - mean speed, counted in full
  whatever its direction: conservative), and at least the error of that window
  mean as the mean of the fluctuation below (``sigma sqrt(2 tau / window)``);
- a fluctuation that varies along the roll, an Ornstein-Uhlenbeck process whose
  variance and correlation time are those of the along-track samples of the last
  ``process_window_s`` (:func:`~hump_predictor.uncertainty.wind_process.fit_series`),
  the correlation time at most ``process_max_time_s``.

With ``process_window_s`` 0 the wind is constant per sample and the window's own
spread goes into the constant part instead.  Without a valid sample younger than
``stale_after_s`` the wide fallback distribution is used, never calm air.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hump_predictor.params.config import WindConfig
from hump_predictor.physics.inputs import MAX_WIND_MPS
from hump_predictor.service.events import WindSample
from hump_predictor.uncertainty.distributions import Distribution, Fixed, TruncatedNormal
from hump_predictor.uncertainty.wind_process import WindProcess, fit_series

CONSTANT = WindProcess(0.0, 1.0)  # no fluctuation: a constant wind per sample

MAX_PLAUSIBLE_WIND_MPS = 75.0  # above any recorded surface gust in a yard


class WindStatus(enum.Enum):
    """Whether the wind used is measured, stale or missing."""

    OK = "ok"
    STALE = "stale"
    MISSING = "missing"


def along_track_mps(
    speed_mps: ArrayLike, direction_from_deg: ArrayLike, track_bearing_deg: ArrayLike
) -> float | np.ndarray:
    """Project the wind onto the track: the along-track component, positive = tailwind.

    ``u_w = -speed * cos(direction_from - track_bearing)``.  A wind blowing *from* the
    direction the cut is heading towards (``direction_from == track_bearing``) is a pure
    headwind (``-speed``); one from behind is a tailwind (``+speed``); a crosswind gives 0.

    Parameters
    ----------
    speed_mps : float or array_like
        Wind speed [m/s], >= 0; any shape broadcastable with the other arguments.
    direction_from_deg : float or array_like
        Direction the wind blows from, clockwise from true north [deg].
    track_bearing_deg : float or array_like
        Direction of motion of the cuts, clockwise from true north [deg].

    Returns
    -------
    float or ndarray
        Along-track wind [m/s], positive = tailwind; a float for scalar inputs, otherwise
        an array of the broadcast shape.
    """
    angle = np.radians(
        np.asarray(direction_from_deg, dtype=float) - np.asarray(track_bearing_deg, dtype=float)
    )
    result = -np.asarray(speed_mps, dtype=float) * np.cos(angle)
    return float(result) if result.ndim == 0 else result


@dataclass(frozen=True)
class WindEstimate:
    """The wind a release is predicted with.

    Attributes
    ----------
    status : WindStatus
    mean_mps : float
        Track-aligned wind used [m/s], positive = tailwind (the fallback mean
        when stale or missing).
    sigma_mps : float
        Its standard deviation [m/s].
    samples : int
        Valid samples in the window.
    age_s : float
        Age of the newest valid sample at the release [s]; NaN if none.
    distribution : Distribution
        What the ensemble samples [m/s]: each sample's constant wind.
    process : WindProcess
        The fluctuation around it during the roll (``CONSTANT`` when stale or missing).
    """

    status: WindStatus
    mean_mps: float
    sigma_mps: float
    samples: int
    age_s: float
    distribution: Distribution
    process: WindProcess = CONSTANT


class WindEstimator:
    """Keeps the recent valid wind samples and turns them into a distribution.

    Parameters
    ----------
    config : WindConfig
    track_bearing_deg : float
        Direction of motion [deg from north].
    """

    def __init__(self, config: WindConfig, track_bearing_deg: float) -> None:
        self.config = config
        self.track_bearing_deg = track_bearing_deg
        self._samples: deque[tuple[float, float, float]] = deque()  # stamp, along, gust excess
        self._newest_s = -math.inf

    def add(self, sample: WindSample, now_s: float) -> str | None:
        """Keep a sample, or return why it was rejected.

        Parameters
        ----------
        sample : WindSample
        now_s : float
            Receive time [s since epoch].

        Returns
        -------
        str or None
            ``non_finite``, ``bad_direction`` (outside [-360, 720] deg),
            ``negative_speed``, ``implausible_speed``, ``bad_gust``,
            ``future_stamp`` or ``out_of_order``; None when kept.
        """
        values = (sample.stamp_s, sample.speed_mps, sample.direction_from_deg)
        if not all(isinstance(v, float | int) and math.isfinite(v) for v in values):
            return "non_finite"
        if sample.stamp_s <= 0:
            return "non_finite"
        if not -360.0 <= sample.direction_from_deg <= 720.0:
            return "bad_direction"
        if sample.speed_mps < 0:
            return "negative_speed"
        if sample.speed_mps > MAX_PLAUSIBLE_WIND_MPS:
            return "implausible_speed"
        gust = sample.gust_mps
        if not math.isnan(gust) and (
            not math.isfinite(gust) or gust < sample.speed_mps or gust > MAX_PLAUSIBLE_WIND_MPS
        ):
            return "bad_gust"
        if sample.stamp_s > now_s + self.config.future_tolerance_s:
            return "future_stamp"
        if sample.stamp_s <= self._newest_s:
            return "out_of_order"
        self._newest_s = sample.stamp_s
        along = float(
            along_track_mps(sample.speed_mps, sample.direction_from_deg, self.track_bearing_deg)
        )
        excess = 0.0 if math.isnan(gust) else gust - sample.speed_mps
        self._samples.append((sample.stamp_s, along, excess))
        cfg = self.config
        horizon = self._newest_s - max(cfg.window_s, cfg.stale_after_s, cfg.process_window_s)
        while self._samples and self._samples[0][0] < horizon:
            self._samples.popleft()
        return None

    def estimate(self, at_s: float) -> WindEstimate:
        """The wind for a release at ``at_s`` [s since epoch]."""
        cfg = self.config
        usable = [s for s in self._samples if s[0] <= at_s + cfg.future_tolerance_s]
        if not usable:
            status = WindStatus.MISSING if self._newest_s == -math.inf else WindStatus.STALE
            return self._fallback(
                status, math.nan if status is WindStatus.MISSING else at_s - self._newest_s
            )
        newest = usable[-1][0]
        age = max(at_s - newest, 0.0)
        if age > cfg.stale_after_s:
            return self._fallback(WindStatus.STALE, age)
        window = np.array([s for s in usable if s[0] >= newest - cfg.window_s])
        along, excess = window[:, 1], window[:, 2]
        mean = float(along.mean())
        process, mean_error = self._process(usable, newest)
        spread = float(along.std()) if process.constant else mean_error
        sigma = max(cfg.sigma_floor_mps, spread, cfg.gust_factor * float(excess.mean()))
        return WindEstimate(
            WindStatus.OK, mean, sigma, len(window), age, _bounded_normal(mean, sigma), process
        )

    def _process(
        self, usable: list[tuple[float, float, float]], newest_s: float
    ) -> tuple[WindProcess, float]:
        """The fluctuation fitted to the last ``process_window_s``, and the error [m/s] of
        the ``window_s`` mean as the mean of that fluctuation."""
        cfg = self.config
        if cfg.process_window_s <= 0:
            return CONSTANT, 0.0
        series = np.array([s[:2] for s in usable if s[0] >= newest_s - cfg.process_window_s])
        if len(series) < 3:
            return CONSTANT, 0.0
        period = float(np.median(np.diff(series[:, 0])))
        fit = fit_series(series[:, 1], period, cfg.process_max_time_s)
        if fit.sigma_mps <= 0:
            return CONSTANT, 0.0
        process = WindProcess(min(fit.sigma_mps, 30.0), fit.time_scale_s)
        share = min(1.0, 2.0 * fit.time_scale_s / max(cfg.window_s, period))
        return process, fit.sigma_mps * math.sqrt(share)

    def _fallback(self, status: WindStatus, age: float) -> WindEstimate:
        dist = self.config.fallback
        return WindEstimate(status, dist.mean, dist.std, 0, age, dist)


def _bounded_normal(mean: float, sigma: float) -> Distribution:
    if sigma <= 0:
        return Fixed(mean)
    return TruncatedNormal(
        mean, sigma, max(mean - 6 * sigma, -MAX_WIND_MPS), min(mean + 6 * sigma, MAX_WIND_MPS)
    )
