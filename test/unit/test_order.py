"""physics.order: the entries a sort puts at given positions, compiled and with numpy alike,
for ties, signed zeros, infinities, subnormals and NaN (last)."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.physics import kernels, order


def _cases(rng: np.random.Generator) -> list[np.ndarray]:
    out = []
    for trial in range(600):
        n = int(rng.integers(1, 60)) if trial % 3 == 0 else int(rng.integers(60, 4000))
        kind = trial % 5
        if kind == 0:
            x = rng.normal(0.0, 1.0, n)
        elif kind == 1:  # heavy ties: stalled samples at 0 m/s
            x = rng.integers(-3, 3, n).astype(float)
        elif kind == 2:  # times that never come, and missing entries
            x = np.where(rng.random(n) < 0.2, np.inf, rng.gamma(2.0, 1.0, n))
            x[rng.random(n) < 0.1] = np.nan
        elif kind == 3:  # one value, and signed zeros
            x = np.full(n, 2.5)
            x[rng.random(n) < 0.3] = -0.0
            x[rng.random(n) < 0.1] = 0.0
        else:
            x = rng.choice([0.0, -np.inf, np.inf, np.nan, 1e-320, -1e-320, 3.0, -7.5], n)
        out.append(x)
    return out


@pytest.mark.parametrize("path", ["compiled", "numpy"])
def test_the_entries_at_the_positions_are_those_of_a_sort(monkeypatch, path: str) -> None:
    monkeypatch.delenv(kernels.ENVIRONMENT, raising=False)
    if path == "numpy":
        monkeypatch.setenv(kernels.ENVIRONMENT, kernels.NUMPY)
    else:
        assert kernels.available()  # make setup builds the loops: a missing build fails here
    rng = np.random.default_rng(11)
    for x in _cases(rng):
        n = x.size
        ranks = np.sort(rng.choice(n, int(rng.integers(1, min(n, 8) + 1)), replace=False))
        np.testing.assert_array_equal(order.select(x, ranks), np.sort(x)[ranks])
        rows = np.stack([x, x[::-1], rng.permutation(x)]).astype(np.float32)
        at = np.stack([ranks, ranks, np.minimum(ranks + 1, n - 1)])
        expected = np.take_along_axis(np.sort(rows, axis=1), at, axis=1)
        np.testing.assert_array_equal(order.select_rows(rows, at), expected)


def test_repeated_positions_and_many_in_one_bucket() -> None:
    x = np.repeat(np.linspace(1.0, 1.001, 97), 131)  # 97 values, 131 times each
    np.random.default_rng(4).shuffle(x)
    ranks = np.array([0, 0, 5, 130, 131, 6000, 6000, x.size - 1])
    np.testing.assert_array_equal(order.select(x, ranks), np.sort(x)[ranks])
    many = np.arange(100)  # more positions than one pass takes in a bucket
    np.testing.assert_array_equal(order.select(x, many), np.sort(x)[many])
