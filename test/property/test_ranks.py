"""Hypothesis properties of the one-pass ranks and the Spearman table: scipy's ``rankdata`` and
``spearmanr`` (ties averaged) on the same columns, with ties as a stalled ensemble has them
(many samples at 0 m/s and 0 J, times that never come at +inf)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any
from unittest import mock

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import rankdata, spearmanr

from helpers.profiles import examples
from hump_predictor.physics import threads
from hump_predictor.physics.dynamics import EnsembleRun
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.profile import Profile
from hump_predictor.uncertainty import ensemble
from hump_predictor.uncertainty.ensemble import rank_correlations, ranks, summarise


def _columns(rng: np.random.Generator, n: int, k: int, stalled: float) -> np.ndarray:
    """Outputs of n samples at k chainages: speeds, with a share ``stalled`` at 0 (ties), some
    on a coarse grid (more ties), and one column of times with +inf where stalled."""
    speed = rng.gamma(3.0, 1.0, (n, k))
    stops = rng.random((n, k)) < stalled
    speed[stops] = 0.0
    speed[:, 0] = np.round(speed[:, 0], 1)  # a column of many ties at many values
    time = np.where(stops[:, -1], np.inf, rng.gamma(5.0, 2.0, n))
    return np.column_stack([speed, time])


def _samples(rng: np.random.Generator, n: int) -> SampleSet:
    """Inputs as the ensemble draws them: continuous draws, one coarse column, fixed ones."""
    return SampleSet(
        release_speed_mps=rng.uniform(0.5, 2.0, n),
        mass_kg=np.round(rng.uniform(20e3, 90e3, n), -4),  # few distinct masses: ties
        kappa=0.06,
        frontal_area_m2=9.5,
        drag_coefficient=rng.uniform(0.8, 1.6, n),
        resistance_permille=rng.gamma(4.0, 0.6, n),
        gradient_offset_permille=np.zeros(n),  # an array that does not vary
        wind_mps=rng.normal(0.0, 3.0, n),
        air_density_kgpm3=1.225,
    )


@settings(max_examples=examples(80), deadline=None)
@given(st.integers(1, 300), st.integers(1, 5), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
def test_ranks_equal_scipy_rankdata(n: int, k: int, stalled: float, seed: int) -> None:
    """Exactly scipy's average ranks, column by column, +inf and ties included."""
    values = _columns(np.random.default_rng(seed), n, k, stalled)
    np.testing.assert_array_equal(ranks(values), rankdata(values, axis=0))


@settings(max_examples=examples(40), deadline=None)
@given(st.integers(1, 300), st.integers(1, 5), st.floats(0.0, 1.0), st.integers(0, 2**32 - 1))
def test_ranks_on_threads_equal_scipy_and_fill_the_sorted_rows(
    n: int, k: int, stalled: float, seed: int
) -> None:
    """The threaded path (a large ensemble's) gives scipy's ranks and each column sorted (NaN
    last, a column with a NaN ranked NaN), and it is the path taken."""
    values = _columns(np.random.default_rng(seed), n, k, stalled)
    values[n // 2, -1] = np.nan if seed % 2 else values[n // 2, -1]
    handed: list[object] = []  # the shares the helper thread ranked
    helper = ThreadPoolExecutor(1)

    class Counting:
        def submit(self, work: Any, *args: Any) -> Any:
            handed.append(work)
            return helper.submit(work, *args)

    ordered = np.empty((k + 1, n))
    with (
        mock.patch.object(ensemble, "THREADED_RANK_SAMPLES", 1),
        mock.patch.object(threads, "SPLIT_MIN_ENTRIES", 1),
        mock.patch.object(threads, "_helper", Counting),
    ):
        got = ranks(values, ordered)
    np.testing.assert_array_equal(got, rankdata(values, axis=0))
    np.testing.assert_array_equal(ordered, np.sort(values, axis=0).T)
    assert len(handed) == 1  # the helper ranked a share of the columns


def test_a_column_with_nan_ranks_nan_as_scipy() -> None:
    values = np.array([[1.0, 3.0], [np.nan, 2.0], [0.5, 1.0]])
    got = ranks(values)
    np.testing.assert_array_equal(got, rankdata(values, axis=0))
    assert np.isnan(got[:, 0]).all() and np.array_equal(got[:, 1], [3.0, 2.0, 1.0])


@settings(max_examples=examples(60), deadline=None)
@given(st.integers(3, 300), st.integers(1, 4), st.floats(0.0, 0.95), st.integers(0, 2**32 - 1))
def test_rank_correlations_equal_scipy_spearmanr(
    n: int, k: int, stalled: float, seed: int
) -> None:
    """Every varying input against every output column within 1e-12; constant ones left out,
    a constant output column NaN (as spearmanr)."""
    rng = np.random.default_rng(seed)
    inputs = _samples(rng, n)
    output = _columns(rng, n, k, stalled)
    got = rank_correlations(inputs, output)
    varying = {"release_speed_mps", "drag_coefficient", "resistance_permille", "wind_mps"}
    if np.ptp(inputs.mass_kg) > 0:
        varying.add("mass_kg")
    assert set(got) == varying
    for name, rho in got.items():
        assert rho.shape == (k + 1,)
        for j in range(k + 1):
            column = output[:, j]
            if np.all(column == column[0]):
                assert np.isnan(rho[j])  # a constant column has no rank correlation
                continue
            expected = spearmanr(getattr(inputs, name), column).statistic
            assert abs(rho[j] - expected) <= 1e-12, (name, j, rho[j], expected)


def _stalling_run(seed: int, n: int, arriving: float) -> tuple[Profile, SampleSet, EnsembleRun]:
    """n samples on two chainages (30 and 60 m); a share ``arriving`` gets to the second."""
    rng = np.random.default_rng(seed)
    inputs = _samples(rng, n)
    profile = Profile.from_arrays([30.0, 30.0], [10.0, 0.0], ["a", "b"], [30.0, 60.0])
    arrived = np.column_stack([np.ones(n, bool), rng.random(n) < arriving])
    run = EnsembleRun(
        chainage_m=profile.chainage_m,
        speed_mps=np.where(arrived, rng.gamma(3.0, 1.0, (n, 2)), np.nan),
        time_s=np.where(arrived, rng.gamma(4.0, 3.0, (n, 2)), np.nan),
        arrived=arrived,
        stop_chainage_m=np.where(arrived[:, 1], np.nan, 45.0),
        mass_kg=np.asarray(inputs.mass_kg),
    )
    return profile, inputs, run


def test_summary_spearman_ties_stalled_samples_at_zero() -> None:
    """The summary's table: a stalled sample counts at 0 m/s and 0 J (and +inf s) when
    ranked, exactly as spearmanr of those arrays."""
    profile, inputs, run = _stalling_run(3, 500, 0.6)
    arrived = run.arrived
    table = summarise(profile, run, inputs, (5.0, 50.0, 95.0), 0).spearman
    outputs = {
        "speed": np.where(arrived, run.speed_mps, 0.0),
        "energy": np.where(arrived, run.energy_j, 0.0),
        "time": np.where(arrived, run.time_s, np.inf),
    }
    for out, values in outputs.items():
        for name in ("wind_mps", "resistance_permille", "mass_kg"):
            for j in range(2):
                expected = spearmanr(getattr(inputs, name), values[:, j]).statistic
                assert abs(table[out][name][j] - expected) <= 1e-12, (out, name, j)


def test_the_summary_takes_its_percentiles_from_the_ranking_sort() -> None:
    """With inputs, the percentiles come from the sort the ranking made (float64); without,
    from :func:`percentiles` (float32): the same table within float32's rounding, +inf and
    NaN (times never reached by p % of the samples) in the same places."""
    profile, inputs, run = _stalling_run(4, 700, 0.3)
    pct = (5.0, 50.0, 95.0)
    fused, alone = summarise(profile, run, inputs, pct, 0), summarise(profile, run, None, pct, 0)
    assert fused.spearman and not alone.spearman
    for got, expected in (
        (fused.speed_mps, alone.speed_mps),
        (fused.energy_j, alone.energy_j),
        (fused.time_s, alone.time_s),
    ):
        np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
        finite = np.isfinite(expected)
        assert finite.sum() >= 4
        np.testing.assert_allclose(got[finite], expected[finite], rtol=3e-7, atol=0)
