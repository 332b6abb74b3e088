"""exponential.exp_nonpositive: exp(x) for x <= 0 within 2 ulp of the correctly rounded
value, exact at 0, floored at EXP_FLOOR."""

from __future__ import annotations

import math

import numpy as np

from hump_predictor.physics.exponential import EXP_FLOOR, exp_nonpositive


def test_within_two_ulp_of_exp_over_the_wind_decays() -> None:
    # -dt / tau: steps of 0-60 s against time scales of 1-600 s, and far tails
    x = -np.concatenate(
        [
            np.random.default_rng(0).exponential(0.3, 20_000),
            np.linspace(0.0, 40.0, 4001),
            [0.5 * math.log(2), math.log(2), 100.0, 699.0],
        ]
    )
    got = exp_nonpositive(x)
    expected = np.array([math.exp(v) for v in x])
    ulps = np.abs(got - expected) / np.spacing(expected)
    assert float(ulps.max()) <= 2.0


def test_exact_at_zero_floored_below_and_nan_kept() -> None:
    out = exp_nonpositive(np.array([0.0, -0.0, EXP_FLOOR, 2 * EXP_FLOOR, math.nan]))
    assert out[0] == 1.0 and out[1] == 1.0  # a stopped sample's wind is kept exactly
    assert out[2] == out[3] == exp_nonpositive(np.array([EXP_FLOOR]))[0] > 0.0
    assert math.isclose(out[2], math.exp(EXP_FLOOR), rel_tol=1e-15)
    assert math.isnan(out[4])
