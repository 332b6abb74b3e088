"""Scores of probabilistic predictions against what was measured.

Coverage of one band overall can hide a band too narrow at one chainage and too wide at
another; these scores see it:

- coverage per detector (chainage) of the P5-P95 band;
- the PIT, the rank of the measurement in its ensemble (randomised for ties), whose
  histogram is flat for a calibrated ensemble, with a chi-square and a Kolmogorov-Smirnov
  test of its uniformity;
- the CRPS, the integral of the squared difference between the ensemble's CDF and the
  measurement's step [unit of the measurement]: lower is better, and it rewards a sharp
  ensemble only where it is also calibrated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import stats

from hump_predictor.physics.arrays import BoolArray, FloatArray

IntArray = npt.NDArray[np.int64]


def _checked(ensemble: FloatArray, observed: FloatArray) -> tuple[FloatArray, FloatArray]:
    members = np.asarray(ensemble, dtype=np.float64)
    values = np.asarray(observed, dtype=np.float64)
    if members.ndim != 2 or values.shape != members.shape[:1] or members.shape[1] == 0:
        raise ValueError(
            f"ensemble shape {members.shape} and observed shape {values.shape}: expected "
            "(n, m) with m >= 1 and (n,)"
        )
    return members, values


def pit(ensemble: FloatArray, observed: FloatArray, rng: np.random.Generator) -> FloatArray:
    """Randomised probability integral transform of observations in their ensembles.

    The rank r of the observation among the m members is the number of members below it
    plus a uniform draw from 0 to the number equal to it (ties shared at random); the PIT
    is (r + V) / (m + 1), V uniform on (0, 1), so that it is exactly uniform on (0, 1) when
    the observation is exchangeable with the members.

    Parameters
    ----------
    ensemble : ndarray, shape (n, m)
        Members [any unit]; no NaN (map a sample that did not arrive to its value first).
    observed : ndarray, shape (n,)
        Observations [the unit of ``ensemble``].
    rng : numpy.random.Generator
        For the ties and V.

    Returns
    -------
    ndarray, shape (n,)
        PIT values in (0, 1) [-].
    """
    members, values = _checked(ensemble, observed)
    below = np.sum(members < values[:, None], axis=1)
    equal = np.sum(members == values[:, None], axis=1)
    rank = below + np.floor(rng.random(values.size) * (equal + 1))
    return np.asarray((rank + rng.random(values.size)) / (members.shape[1] + 1))


def crps(ensemble: FloatArray, observed: FloatArray) -> FloatArray:
    """CRPS of each ensemble's empirical distribution against its observation.

    ``E|X - y| - E|X - X'| / 2`` over the m members, the second term from the sorted
    members as ``sum_i (2 i - m - 1) x_(i) / m**2``: the exact integral of
    ``(F_m(x) - 1{y <= x})**2``.  A one-member ensemble scores ``|x - y|``.

    Parameters
    ----------
    ensemble : ndarray, shape (n, m)
        Members [any unit]; no NaN.
    observed : ndarray, shape (n,)
        Observations [the unit of ``ensemble``].

    Returns
    -------
    ndarray, shape (n,)
        [the unit of ``ensemble``].
    """
    members, values = _checked(ensemble, observed)
    m = members.shape[1]
    spread_weights = (2.0 * np.arange(1, m + 1) - m - 1) / m**2
    spread = np.sort(members, axis=1) @ spread_weights
    return np.asarray(np.mean(np.abs(members - values[:, None]), axis=1) - spread)


def with_noise(ensemble: FloatArray, sigma: float, rng: np.random.Generator) -> FloatArray:
    """The ensemble of a reading: each member plus a normal sensor error.

    Parameters
    ----------
    ensemble : ndarray, shape (n, m)
        The predicted true values [any unit].
    sigma : float
        The sensor's standard error [the unit of ``ensemble``]; 0 gives a copy.
    rng : numpy.random.Generator
    """
    members = np.asarray(ensemble, dtype=np.float64)
    if sigma <= 0:
        return members.copy()
    return np.asarray(members + rng.normal(0.0, sigma, members.shape))


@dataclass(frozen=True)
class Uniformity:
    """The PIT histogram and two tests of its uniformity.

    Attributes
    ----------
    counts : ndarray of int, shape (bins,)
        PIT values in each of ``bins`` equal-width bins of [0, 1].
    chi2 : float
        Pearson's chi-square of ``counts`` against equal counts [-].
    dof : int
        ``bins - 1``.
    p_value : float
        P(chi-square with ``dof`` degrees >= ``chi2``) [-]; NaN without values.
    ks_p_value : float
        Kolmogorov-Smirnov p-value against U(0, 1) [-]; NaN without values.
    n : int
    """

    counts: IntArray
    chi2: float
    dof: int
    p_value: float
    ks_p_value: float
    n: int

    @property
    def density(self) -> FloatArray:
        """The histogram as a density: 1 everywhere for a uniform PIT [-], shape (bins,)."""
        total = max(self.n, 1)
        return np.asarray(self.counts * self.counts.size / total, dtype=np.float64)


def histogram(pit_values: FloatArray, bins: int = 10) -> IntArray:
    """Counts of PIT values in ``bins`` equal-width bins of [0, 1] (NaN skipped)."""
    values = np.asarray(pit_values, dtype=np.float64)
    values = values[np.isfinite(values)]
    index = np.clip((values * bins).astype(np.int64), 0, bins - 1)
    return np.bincount(index, minlength=bins).astype(np.int64)


def uniformity_of(counts: IntArray, ks_p_value: float = np.nan) -> Uniformity:
    """:class:`Uniformity` from histogram counts (the KS p-value needs the values)."""
    counts = np.asarray(counts, dtype=np.int64)
    n = int(counts.sum())
    if n == 0:
        return Uniformity(counts, np.nan, counts.size - 1, np.nan, np.nan, 0)
    expected = n / counts.size
    chi2 = float(np.sum((counts - expected) ** 2) / expected)
    p_value = float(stats.chi2.sf(chi2, counts.size - 1))
    return Uniformity(counts, chi2, counts.size - 1, p_value, ks_p_value, n)


def uniformity(pit_values: FloatArray, bins: int = 10) -> Uniformity:
    """The PIT histogram of ``pit_values`` (shape (n,), NaN skipped) and its tests."""
    values = np.asarray(pit_values, dtype=np.float64)
    values = values[np.isfinite(values)]
    ks = float(stats.kstest(values, "uniform").pvalue) if values.size else np.nan
    return uniformity_of(histogram(values, bins), ks)


@dataclass(frozen=True)
class DetectorCoverage:
    """P5-P95 coverage at each detector, in the order of their mean chainage.

    Attributes
    ----------
    detector : tuple of str
        The detectors (``coupling_point`` for the readings where each cut coupled).
    chainage_m : ndarray, shape (d,)
        Each detector's mean reading chainage [m from the release point].
    count : ndarray of int, shape (d,)
        Readings at each.
    coverage : ndarray, shape (d,)
        Share of them inside their P5-P95 band [-].
    width_mps : ndarray, shape (d,)
        Mean P95 - P5 width [m/s]; NaN where no widths were given.
    """

    detector: tuple[str, ...]
    chainage_m: FloatArray
    count: IntArray
    coverage: FloatArray
    width_mps: FloatArray


def coverage_by_detector(
    detector: Sequence[str],
    chainage_m: FloatArray,
    inside: BoolArray,
    width_mps: FloatArray | None = None,
) -> DetectorCoverage:
    """Coverage and band width of n readings grouped by detector.

    Parameters
    ----------
    detector : sequence of str, length n
        Each reading's detector id.
    chainage_m : ndarray, shape (n,)
        Each reading's chainage [m].
    inside : ndarray of bool, shape (n,)
        Whether it fell inside its P5-P95 band.
    width_mps : ndarray, shape (n,), optional
        Each reading's band width P95 - P5 [m/s].
    """
    names, group = np.unique(np.asarray(detector, dtype=str), return_inverse=True)
    group = group.reshape(-1)
    hit = np.asarray(inside, dtype=np.float64)
    widths = np.full(hit.shape, np.nan) if width_mps is None else np.asarray(width_mps)
    count = np.bincount(group, minlength=names.size).astype(np.int64)
    where = np.bincount(group, weights=np.asarray(chainage_m), minlength=names.size) / count
    covered = np.bincount(group, weights=hit, minlength=names.size) / count
    width = np.bincount(group, weights=widths, minlength=names.size) / count
    order = np.argsort(where, kind="stable")
    return DetectorCoverage(
        tuple(str(n) for n in names[order]),
        where[order],
        count[order],
        covered[order],
        width[order],
    )


@dataclass(frozen=True)
class Scores:
    """Every score of a set of readings.

    Attributes
    ----------
    n : int
        Readings scored.
    coverage : float
        Share inside P5-P95 [-].
    crps_mps : float
        Mean CRPS [m/s] over the readings that have one.
    by_detector : DetectorCoverage
    uniformity : Uniformity
    """

    n: int
    coverage: float
    crps_mps: float
    by_detector: DetectorCoverage
    uniformity: Uniformity


def scores(
    detector: Sequence[str],
    chainage_m: FloatArray,
    inside: BoolArray,
    pit_values: FloatArray,
    crps_mps: FloatArray,
    width_mps: FloatArray | None = None,
    bins: int = 10,
) -> Scores:
    """Coverage overall and by detector, PIT uniformity and mean CRPS of n readings.

    Parameters
    ----------
    detector, chainage_m, inside, width_mps
        As :func:`coverage_by_detector`, length n.
    pit_values : ndarray, shape (n,)
        [-]; NaN where a reading has none.
    crps_mps : ndarray, shape (n,)
        [m/s]; NaN where a reading has none.
    bins : int
        PIT histogram bins.
    """
    hit = np.asarray(inside, dtype=bool)
    values = np.asarray(crps_mps, dtype=np.float64)
    finite = values[np.isfinite(values)]
    return Scores(
        n=int(hit.size),
        coverage=float(hit.mean()) if hit.size else np.nan,
        crps_mps=float(finite.mean()) if finite.size else np.nan,
        by_detector=coverage_by_detector(detector, chainage_m, hit, width_mps),
        uniformity=uniformity(pit_values, bins),
    )
