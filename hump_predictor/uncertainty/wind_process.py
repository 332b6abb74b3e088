"""The track wind as a random process in time: an Ornstein-Uhlenbeck fluctuation per sample.

A cut crosses the yard in one to three minutes while the wind gusts and turns.  Each
ensemble sample keeps its constant wind ``u_i`` (the spec's draw: the window mean and its
error, common to the whole route) and adds a fluctuation that varies along the roll::

    u_i(t) = u_i + e_i(t),   de = -e / tau dt + sigma sqrt(2 / tau) dW

started from its stationary law, ``e_i(0) ~ N(0, sigma^2)``, and advanced exactly over each
integration step of ``dt``: ``e' = a e + sigma sqrt(1 - a^2) z`` with ``a = exp(-dt / tau)``.
Its variance is ``sigma^2`` at every time and its autocorrelation ``exp(-|lag| / tau)``.  Its
parameters come from the anemometer's recent samples (:func:`fit_series`).  ``sigma = 0`` is
the constant-wind ensemble: no path at all, so the integrator runs exactly as without one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hump_predictor.checks import InputError, in_range
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.exponential import exp_nonpositive

MAX_TIME_SCALE_S = 3600.0


@dataclass(frozen=True)
class WindProcess:
    """Parameters of the along-track wind fluctuation.

    Attributes
    ----------
    sigma_mps : float
        Stationary standard deviation of the fluctuation [m/s], >= 0; 0 = constant wind.
    time_scale_s : float
        Its correlation time tau [s], > 0: the autocorrelation at lag L is exp(-L / tau).
    """

    sigma_mps: float
    time_scale_s: float

    def __post_init__(self) -> None:
        in_range("wind_process.sigma_mps", self.sigma_mps, "m/s", 0.0, 30.0)
        in_range(
            "wind_process.time_scale_s",
            self.time_scale_s,
            "s",
            0.0,
            MAX_TIME_SCALE_S,
            low_open=True,
        )

    @property
    def constant(self) -> bool:
        """No fluctuation: the constant-wind ensemble."""
        return self.sigma_mps == 0.0

    def path(
        self, base_mps: FloatArray, rng: np.random.Generator, start_mps: FloatArray | None = None
    ) -> OrnsteinUhlenbeck:
        """A path per sample around ``base_mps`` [m/s], shape (n,).

        ``start_mps`` [m/s], shape (n,): the wind at the start, for a run that continues a
        process (from the state recorded at a measurement); by default each sample starts
        from the stationary law around its base.
        """
        base = np.asarray(base_mps, dtype=float)
        if start_mps is None:
            start = base + self.sigma_mps * rng.standard_normal(base.shape)
        else:
            start = np.asarray(start_mps, dtype=float)
            if start.shape != base.shape:
                raise InputError("start_mps", start.shape, "-", f"shape {base.shape}")
        return OrnsteinUhlenbeck(base, start, self.sigma_mps, self.time_scale_s, rng)


class OrnsteinUhlenbeck:
    """One Ornstein-Uhlenbeck fluctuation per sample: a
    :class:`~hump_predictor.physics.dynamics.WindPath`.

    Parameters
    ----------
    base_mps, start_mps : ndarray, shape (n,)
        Each sample's mean wind and its wind at the start [m/s].
    sigma_mps, time_scale_s : float
        As in :class:`WindProcess` [m/s], [s].
    rng : numpy.random.Generator
        One standard normal per sample and step.
    """

    def __init__(
        self,
        base_mps: FloatArray,
        start_mps: FloatArray,
        sigma_mps: float,
        time_scale_s: float,
        rng: np.random.Generator,
    ) -> None:
        self.base_mps = base_mps
        self.start_mps = start_mps
        self.sigma_mps = sigma_mps
        self.time_scale_s = time_scale_s
        self.rng = rng

    def initial(self) -> FloatArray:
        """The wind over the first step [m/s], shape (n,)."""
        return self.start_mps

    def normals(self, steps: int) -> FloatArray:
        """The standard normals of the next ``steps`` calls of :meth:`advance`, shape
        (steps, n): the same stream, in the same order (the compiled run's)."""
        return self.rng.standard_normal((steps, *self.base_mps.shape))

    def advance(self, wind_mps: FloatArray, time_s: FloatArray, dt_s: FloatArray) -> FloatArray:
        """The exact OU transition over each sample's ``dt_s`` [s]; returns [m/s], shape (n,).

        ``time_s`` is not needed: the process is stationary.  A step of 0 s keeps the wind.
        """
        decay = exp_nonpositive(-np.asarray(dt_s, dtype=float) / self.time_scale_s)
        kick = self.sigma_mps * np.sqrt(1.0 - decay**2)
        z = self.rng.standard_normal(self.base_mps.shape)
        return (
            self.base_mps + (np.asarray(wind_mps, dtype=float) - self.base_mps) * decay + kick * z
        )


# a fitted standard deviation at most this share of the series' largest magnitude is
# round-off, not wind: 64 float64 epsilons (1.4e-14)
ROUND_OFF = 64 * float(np.finfo(np.float64).eps)


@dataclass(frozen=True)
class SeriesFit:
    """An OU fit to a regularly sampled series.

    Attributes
    ----------
    sigma_mps : float
        Standard deviation of the series [m/s].
    time_scale_s : float
        Integral time scale [s]: the lag-1 autocorrelation rho gives tau = -period / ln rho.
    samples : int
        Samples the fit used.
    """

    sigma_mps: float
    time_scale_s: float
    samples: int


def fit_series(values_mps: FloatArray, period_s: float, max_time_scale_s: float) -> SeriesFit:
    """Fit an OU process to a series sampled every ``period_s`` [s].

    sigma is the series' standard deviation; tau the time at which the autocorrelation
    falls to 1/e, from the lag-1 autocorrelation (the exact relation for an OU process),
    clipped to [period_s, max_time_scale_s]: a series shorter than its own correlation time
    cannot tell a longer one, and white noise gives the shortest time the samples resolve.

    Parameters
    ----------
    values_mps : ndarray, shape (m,)
        The series [m/s], oldest first, m >= 3 for a time scale.
    period_s : float
        Sampling period [s], > 0.
    max_time_scale_s : float
        Upper bound of tau [s], >= period_s.

    Returns
    -------
    SeriesFit
        sigma 0 and tau ``period_s`` for fewer than 3 samples or a series constant to
        round-off (its standard deviation at most ROUND_OFF times its largest magnitude).
    """
    x = np.asarray(values_mps, dtype=float)
    period = in_range("period_s", period_s, "s", 0.0, MAX_TIME_SCALE_S, low_open=True)
    longest = max(period, float(max_time_scale_s))
    if x.size < 3:
        return SeriesFit(0.0, period, int(x.size))
    d = x - x.mean()
    var = float(d @ d) / x.size
    # a series constant to round-off (x - mean leaves ~1e-16 of it) has no fluctuation
    if var <= (ROUND_OFF * float(np.max(np.abs(x)))) ** 2:
        return SeriesFit(0.0, period, int(x.size))
    rho = float(d[1:] @ d[:-1]) / (x.size * var)
    tau = longest if rho >= math.exp(-period / longest) else -period / math.log(max(rho, 1e-9))
    return SeriesFit(math.sqrt(var), min(max(tau, period), longest), int(x.size))
