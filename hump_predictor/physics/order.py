"""Order statistics: the entries a sort would put at given positions, without the sort.

The percentiles of an envelope and the chance constraints of the advice read a few order
statistics of 10,000 samples.  The compiled loops (``_kernels.c``: a most-significant-digit
radix selection on the floats' order-preserving bit patterns, three passes over the entries
at most for float32) find them several times faster than ``numpy.partition``, and exactly:
the same entries, with NaN after every number and +inf after every finite one (a sort's
order; -0 and +0 compare equal, either may come back).  ``numpy.partition`` is the path
where the loops are not available.

Units: those of the values.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hump_predictor.physics import kernels
from hump_predictor.physics.arrays import FloatArray, IndexArray


def select(values: FloatArray, ranks: IndexArray) -> FloatArray:
    """The entries of ``values`` (n,) at the ascending positions ``ranks`` (m,) of a sort,
    NaN last; float64, shape (m,).  ``ranks`` ascending, each in [0, n)."""
    at = np.asarray(ranks, dtype=np.int64)
    if kernels.available():
        return kernels.select(values, at)
    return np.asarray(np.partition(np.asarray(values, dtype=np.float64), at)[at])


def select_rows(rows: NDArray[np.floating[Any]], ranks: IndexArray) -> NDArray[np.float32]:
    """The entries of each float32 row of ``rows`` (k, n) at its ascending positions
    ``ranks`` (k, m) of a sort, NaN last; shape (k, m).  Each row's ranks ascending, in
    [0, n)."""
    at = np.asarray(ranks, dtype=np.int64)
    if kernels.available():
        return kernels.select_rows(np.asarray(rows, dtype=np.float32), at)
    values = np.asarray(rows, dtype=np.float32)
    return np.stack([np.partition(row, r)[r] for row, r in zip(values, at, strict=True)])
