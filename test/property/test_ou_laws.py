"""Hypothesis properties of the ensemble's wind process: its variance and autocorrelation are
those it was built from, at any step, and a fit to its own path recovers them."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers.profiles import examples
from hump_predictor.uncertainty.wind_process import WindProcess, fit_series

N = 20_000  # samples (paths) per property: std of a variance estimate ~1 %


@settings(max_examples=examples(25), deadline=None)
@given(
    sigma=st.floats(0.1, 5.0),
    tau=st.floats(2.0, 300.0),
    dt=st.floats(0.05, 60.0),
    steps=st.integers(1, 12),
    seed=st.integers(0, 2**32 - 1),
)
def test_variance_and_autocorrelation_match_the_parameters(
    sigma: float, tau: float, dt: float, steps: int, seed: int
) -> None:
    """Across samples: var(u(t)) = sigma^2 at every step, corr(u(0), u(t)) = exp(-t / tau),
    around each sample's own base wind (which the process never moves)."""
    rng = np.random.default_rng(seed)
    base = rng.normal(0.0, 3.0, N)
    path = WindProcess(sigma, tau).path(base, rng)
    start = path.initial() - base
    wind = path.initial()
    elapsed = 0.0
    for _ in range(steps):
        wind = path.advance(wind, np.full(N, elapsed), np.full(N, dt))
        elapsed += dt
    e = wind - base
    tol = 5.0 / math.sqrt(N)  # 5 standard errors of a correlation / relative variance
    assert abs(np.var(start) / sigma**2 - 1.0) < 5.0 * math.sqrt(2.0 / N)
    assert abs(np.var(e) / sigma**2 - 1.0) < 5.0 * math.sqrt(2.0 / N)
    assert abs(float(np.mean(e)) / sigma) < tol
    rho = float(np.corrcoef(start, e)[0, 1])
    assert abs(rho - math.exp(-elapsed / tau)) < tol


@settings(max_examples=examples(25), deadline=None)
@given(
    sigma=st.floats(0.1, 5.0),
    tau=st.floats(0.5, 5.0),
    dt=st.floats(0.2, 3.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_uneven_steps_are_the_same_process(sigma: float, tau: float, dt: float, seed: int) -> None:
    """Two steps of dt/2 have the law of one step of dt (the exact transition): the
    correlation of the start with the end is exp(-dt / tau) either way."""
    rng = np.random.default_rng(seed)
    base = np.zeros(N)
    path = WindProcess(sigma, tau).path(base, rng)
    start = path.initial()
    half = path.advance(start, np.zeros(N), np.full(N, dt / 2))
    two = path.advance(half, np.full(N, dt / 2), np.full(N, dt / 2))
    one = path.advance(start, np.zeros(N), np.full(N, dt))
    expected = math.exp(-dt / tau)
    for end in (two, one):
        assert abs(float(np.corrcoef(start, end)[0, 1]) - expected) < 5.0 / math.sqrt(N)
        assert abs(np.var(end) / sigma**2 - 1.0) < 5.0 * math.sqrt(2.0 / N)


@settings(max_examples=examples(20), deadline=None)
@given(
    sigma=st.floats(0.2, 5.0),
    tau=st.floats(2.0, 30.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_a_fit_to_a_path_recovers_its_parameters(sigma: float, tau: float, seed: int) -> None:
    """fit_series on one long path sampled every second: sigma within 10 %, tau within 20 %
    (a 20,000 s path holds ~1,000 correlation times or more)."""
    rng = np.random.default_rng(seed)
    path = WindProcess(sigma, tau).path(np.zeros(1), rng)
    x = np.empty(20_000)
    x[0] = path.initial()[0]
    wind = path.initial()
    one = np.ones(1)
    for i in range(1, x.size):
        wind = path.advance(wind, one * i, one)
        x[i] = wind[0]
    fit = fit_series(x, 1.0, 3600.0)
    assert fit.samples == x.size
    assert abs(fit.sigma_mps / sigma - 1.0) < 0.1
    assert abs(fit.time_scale_s / tau - 1.0) < 0.2
