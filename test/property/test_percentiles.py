"""Hypothesis property of the ensemble's percentiles: numpy's nanpercentile over the entries of
each column that are not NaN, +inf counted as beyond every number."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor
from typing import Any
from unittest import mock

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers.profiles import examples
from hump_predictor.physics import threads
from hump_predictor.uncertainty.ensemble import percentiles


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(1, 400), st.integers(1, 6), st.floats(0.0, 0.9), st.integers(0, 2**32 - 1))
def test_percentiles_equal_numpy_nanpercentile(n: int, k: int, missing: float, seed: int) -> None:
    """NaN left out, +inf beyond every number; float32 sorting leaves ~1e-7 relative."""
    rng = np.random.default_rng(seed)
    values = rng.gamma(2.0, 3.0, (n, k))
    values[rng.random((n, k)) < missing] = np.nan
    values[rng.random((n, k)) < 0.05] = np.inf  # a time that never comes
    q = [0.0, 5.0, 50.0, 95.0, 100.0]
    huge = 1e30  # stands for +inf in numpy's interpolation: anything touching it stays huge
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
        expected = np.nanpercentile(np.where(np.isinf(values), huge, values), q, axis=0)
    expected[expected >= huge / 1e3] = np.inf
    got = percentiles(values, q)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
    np.testing.assert_array_equal(np.isposinf(got), np.isposinf(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(got[finite], expected[finite], rtol=3e-7, atol=0)


@settings(max_examples=examples(30), deadline=None)
@given(st.integers(1, 400), st.integers(2, 6), st.floats(0.0, 0.9), st.integers(0, 2**32 - 1))
def test_percentiles_split_over_two_threads_are_the_same(
    n: int, k: int, missing: float, seed: int
) -> None:
    """Rows handed in halves to the helper thread (as an envelope's are): the same values as
    in one thread, bit for bit, and the helper did take a share."""
    rng = np.random.default_rng(seed)
    values = rng.gamma(2.0, 3.0, (n, k))
    values[rng.random((n, k)) < missing] = np.nan
    values[rng.random((n, k)) < 0.05] = np.inf
    q = [5.0, 50.0, 95.0]
    alone = percentiles(values, q)
    handed: list[object] = []
    helper = ThreadPoolExecutor(1)

    class Counting:
        def submit(self, work: Any, *args: Any) -> Any:
            handed.append(work)
            return helper.submit(work, *args)

    with (
        mock.patch.object(threads, "SPLIT_MIN_ENTRIES", 1),
        mock.patch.object(threads, "_helper", Counting),
    ):
        split = percentiles(values, q)
    np.testing.assert_array_equal(split, alone)
    # the k >= 2 rows in two shares, one of them the helper's
    assert len(handed) == 1
