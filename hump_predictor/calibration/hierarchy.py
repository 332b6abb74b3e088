"""Class statistics of resistance with the per-cut identification noise removed.

Each cut's identified f_eq is its true resistance plus an identification error: the
detectors' noise, the wind during the roll that the anemometer did not see, the radar's
release speed.  The spread of the estimates is therefore wider than the class's true
spread; a prior fitted to it makes every envelope of the class too wide.

The model (normal-normal, random effects): ``f_hat_i = mu + b_i + e_i`` with the cut's
own resistance ``b_i ~ N(0, tau**2)`` and its identification error ``e_i ~ N(0, s_i**2)``,
``s_i`` known per cut.  ``mu`` and ``tau`` are fitted by restricted maximum likelihood
(REML, unbiased for the variance with few runs); ``mu``'s standard error is exact given
``tau``, ``tau``'s from the curvature of the profile likelihood.  A new cut of the class
then has ``f_eq ~ N(mu_hat, tau**2 + se(mu)**2)``: the class mean's own uncertainty goes
into the envelope, which matters when the class has few runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from hump_predictor.physics.arrays import FloatArray


@dataclass(frozen=True)
class ClassSpread:
    """The fitted resistance class.

    Attributes
    ----------
    runs : int
        Estimates used.
    mean_permille, mean_se_permille : float
        The class mean and its standard error [permille].
    spread_permille, spread_se_permille : float
        The true class standard deviation tau (identification noise removed) and its
        standard error [permille].
    raw_std_permille : float
        The plain standard deviation of the estimates, noise included [permille].
    noise_rms_permille : float
        RMS of the per-cut identification errors [permille].
    """

    runs: int
    mean_permille: float
    mean_se_permille: float
    spread_permille: float
    spread_se_permille: float
    raw_std_permille: float
    noise_rms_permille: float

    @property
    def predictive_std_permille(self) -> float:
        """Standard deviation of a new cut's f_eq: the spread and the mean's error [permille]."""
        return math.hypot(self.spread_permille, self.mean_se_permille)


def _restricted_loglik(tau: float, values: FloatArray, noise_var: FloatArray) -> float:
    """The REML log-likelihood of ``tau`` [permille] (constants dropped)."""
    weights = 1.0 / (tau * tau + noise_var)
    mean = float(np.sum(weights * values) / np.sum(weights))
    return float(
        0.5 * np.sum(np.log(weights))
        - 0.5 * np.sum(weights * (values - mean) ** 2)
        - 0.5 * math.log(float(np.sum(weights)))
    )


def class_spread(estimates_permille: FloatArray, noise_std_permille: FloatArray) -> ClassSpread:
    """Fit the class mean and true spread of per-cut f_eq estimates with known noise.

    Parameters
    ----------
    estimates_permille : ndarray, shape (n,)
        Identified f_eq of the class's cuts [permille]; n >= 2.
    noise_std_permille : ndarray, shape (n,)
        Each estimate's identification standard error [permille], >= 0.

    Returns
    -------
    ClassSpread
    """
    values = np.asarray(estimates_permille, dtype=np.float64)
    noise_var = np.asarray(noise_std_permille, dtype=np.float64) ** 2
    if values.ndim != 1 or values.size < 2 or noise_var.shape != values.shape:
        raise ValueError(
            f"estimates shape {values.shape}, noise shape {noise_var.shape}: "
            "expected two arrays of the same shape (n,), n >= 2"
        )
    raw = float(np.std(values, ddof=1))
    scale = max(raw, float(np.sqrt(noise_var.mean())), 1e-9)

    def negative(tau: float) -> float:
        return -_restricted_loglik(tau, values, noise_var)

    best = optimize.minimize_scalar(negative, bounds=(0.0, 3.0 * scale), method="bounded")
    tau = float(best.x)
    if noise_var.min() > 0 and negative(0.0) <= negative(tau):  # no spread beyond the noise
        tau = 0.0
    weights = 1.0 / (tau * tau + noise_var)
    mean = float(np.sum(weights * values) / np.sum(weights))
    mean_se = float(1.0 / np.sqrt(np.sum(weights)))
    # curvature of the log-likelihood in tau; one-sided at the boundary
    h = 1e-3 * scale
    centre = max(tau, h)
    curvature = (negative(centre + h) - 2.0 * negative(centre) + negative(centre - h)) / h**2
    spread_se = float(1.0 / math.sqrt(curvature)) if curvature > 0 else math.inf
    return ClassSpread(
        runs=int(values.size),
        mean_permille=mean,
        mean_se_permille=mean_se,
        spread_permille=tau,
        spread_se_permille=spread_se,
        raw_std_permille=raw,
        noise_rms_permille=float(np.sqrt(noise_var.mean())),
    )
