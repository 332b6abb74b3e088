"""Where a cut couples: the error of the predicted coupling point, learned from the yard.

The coupling point is predicted from the track fill estimate (occupancy reports, the cuts
coupled since, their lengths), and that estimate is off by metres to tens of metres: gaps
between standing cuts, wagon lengths, reports that lag.  Over the last tens of metres of
a classification track the speed changes fast, so the coupling speed's band must carry
that error, or it promises more than it holds.

:class:`CouplingError` keeps the latest coupling readings' errors (the chainage where the
cut coupled, as the coupling-point detector reads it, less the chainage predicted for it)
and blends them with a prior (``track.coupling_sigma_m``, worth
``track.coupling_prior_readings`` readings).  :meth:`CouplingError.offsets` draws each
sample's offset from that blend: from the prior's normal law with the prior's share of the
weight, else one of the kept errors (a bootstrap, plus :data:`JITTER_M`), clipped to the
cut's track: not before the previous report point, not beyond the track's end.  The errors
are not normal: most are a few metres, and a cut that stopped short ahead of the one
measured moves its coupling point tens of metres nearer.  A normal law of the same spread
would put as many samples as far beyond the point, and empty windows the yard does not have.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from hump_predictor.params.config import TrackConfig
from hump_predictor.physics.arrays import FloatArray

JITTER_M = 1.0
"""Standard deviation added to a resampled error [m]: the readings' own resolution."""
MIN_CLEARANCE_M = 1.0
"""A shifted coupling point stays at least this far beyond the previous report point [m]."""


class CouplingError:
    """The coupling chainage's error, from a prior and the latest coupling readings.

    Parameters
    ----------
    config : TrackConfig
        ``coupling_sigma_m`` [m], ``coupling_prior_readings`` [-] and
        ``coupling_error_window`` [-].
    """

    def __init__(self, config: TrackConfig) -> None:
        self._errors: deque[float] = deque()
        self.configure(config)

    def configure(self, config: TrackConfig) -> None:
        """Use ``config``'s prior and window from now on; the latest readings are kept."""
        self._prior_sigma_m = config.coupling_sigma_m
        self._prior_weight = float(config.coupling_prior_readings)
        self._errors = deque(self._errors, maxlen=config.coupling_error_window)

    def add(self, error_m: float) -> None:
        """Keep one reading's error [m]: chainage read less chainage predicted (finite)."""
        if math.isfinite(error_m):
            self._errors.append(float(error_m))

    @property
    def readings(self) -> int:
        """Coupling readings kept [-]."""
        return len(self._errors)

    def offsets(self, n: int, rng: np.random.Generator, low_m: float, high_m: float) -> FloatArray:
        """Each of ``n`` samples' coupling offset [m], shape (n,), within [low_m, high_m].

        ``low_m`` < 0 bounds it before the coupling point (the previous report point plus
        :data:`MIN_CLEARANCE_M`), ``high_m`` >= 0 beyond it (the track's end); a sample
        whose offset would pass the track's end couples at the end (the buffer stop).
        """
        errors = np.asarray(self._errors, dtype=float)
        if self._prior_sigma_m == 0.0 and not errors.any():
            return np.zeros(n)
        prior = self._prior_sigma_m * rng.standard_normal(n)
        if errors.size == 0:
            return np.clip(prior, low_m, high_m)
        from_prior = rng.random(n) < self._prior_weight / (self._prior_weight + errors.size)
        resampled = errors[rng.integers(0, errors.size, n)] + JITTER_M * rng.standard_normal(n)
        return np.clip(np.where(from_prior, prior, resampled), low_m, high_m)
