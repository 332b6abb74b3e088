"""The vectorised ensemble: exactness, agreement with the single cut, accounting."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import spearmanr

from hump_predictor.checks import InputError
from hump_predictor.physics import exact
from hump_predictor.physics.dynamics import coefficients, integrate_distance
from hump_predictor.physics.inputs import Cut, Environment, ModelLevel, Scenario
from hump_predictor.physics.profile import Profile, default_yard, paper_profile
from hump_predictor.physics.simulation import simulate
from hump_predictor.uncertainty.distributions import Fixed, Triangular, Uniform
from hump_predictor.uncertainty.ensemble import (
    EnsembleSpec,
    rank_correlations,
    run_ensemble,
)

SPEC = EnsembleSpec(
    release_speed_mps=Uniform(0.25, 0.8),
    mass_kg=Uniform(24_000, 68_000),
    resistance_permille=Triangular(1.8, 2.5, 4.2),
    gradient_offset_permille=Uniform(-3.0, 3.0),
    wind_mps=Uniform(-15.0, 15.0),
    drag_coefficient=Uniform(0.9, 1.4),
)


def draw(n: int, seed: int = 0, spec: EnsembleSpec = SPEC):
    return spec.sample(np.random.default_rng(seed), n)


def test_engine_matches_closed_forms_sample_by_sample() -> None:
    samples = draw(300)
    profile = paper_profile()
    run = integrate_distance(profile, samples)
    coef = coefficients(profile, samples, ModelLevel.WIND, 9.81)
    for i in range(samples.size):
        v, t = exact.section_speed(
            samples.release_speed_mps[i],
            60.0,
            coef.a_static[i, 0],
            coef.drag[i],
            samples.wind_mps[i],
        )
        assert abs(run.speed_mps[i, 0] - v) < 1e-4
        assert abs(run.time_s[i, 0] - t) < 1e-3


def test_engine_equals_the_single_cut_method_sample_by_sample() -> None:
    samples = draw(25, seed=3, spec=replace(SPEC, gradient_offset_permille=Fixed(0.0)))
    profile = default_yard()
    run = integrate_distance(profile, samples)
    for i in range(samples.size):
        scenario = Scenario(
            cut=Cut(
                mass_kg=samples.mass_kg[i],
                kappa=samples.kappa[i],
                frontal_area_m2=samples.frontal_area_m2[i],
                drag_coefficient=samples.drag_coefficient[i],
            ),
            environment=Environment(wind_mps=samples.wind_mps[i]),
            release_speed_mps=samples.release_speed_mps[i],
            resistance_permille=samples.resistance_permille[i],
        )
        single = simulate(scenario, profile)
        speeds = [c.speed_mps for c in single.chainages]
        np.testing.assert_allclose(run.speed_mps[i], speeds, rtol=0, atol=1e-12)


def test_chunking_does_not_change_the_result() -> None:
    a = run_ensemble(default_yard(), SPEC, 5000, seed=9, chunk=16_384)
    b = run_ensemble(default_yard(), SPEC, 5000, seed=9, chunk=777)
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
    np.testing.assert_array_equal(a.time_s, b.time_s)


def test_seed_reproducible_and_seeds_differ() -> None:
    a = run_ensemble(paper_profile(), SPEC, 2000, seed=1)
    b = run_ensemble(paper_profile(), SPEC, 2000, seed=1)
    c = run_ensemble(paper_profile(), SPEC, 2000, seed=2)
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
    assert not np.array_equal(a.speed_mps, c.speed_mps)


def test_non_arrival_accounting_against_the_energy_balance() -> None:
    """Zero drag: a sample stops on the counter-slope iff its kinetic energy at the crest
    end is below the work the counter-slope and resistance take over its length."""
    profile = Profile.from_arrays([60.0, 120.0], [18.0, -4.0], ["crest_end", "far"], [60.0, 180.0])
    spec = EnsembleSpec(
        release_speed_mps=Uniform(0.25, 0.8),
        mass_kg=Fixed(68_000),
        resistance_permille=Uniform(1.0, 4.0),
        drag_coefficient=Fixed(0.0),
    )
    summary = run_ensemble(profile, spec, 4000, seed=4, percentiles=(1, 5, 50, 95))
    samples = draw(4000, seed=4, spec=spec)
    f = samples.resistance_permille / 1000
    v60_sq = samples.release_speed_mps**2 + 2 * 9.81 * (0.018 - f) / 1.06 * 60
    reach = v60_sq > 2 * 9.81 * (0.004 + f) / 1.06 * 120
    assert 0.05 < summary.arrival_probability[1] < 0.95  # the case really mixes
    assert summary.arrival_probability[1] == pytest.approx(reach.mean(), abs=1e-9)
    assert summary.arrival_probability[0] == 1.0
    assert summary.stop_chainage_m.size == int((~reach).sum())
    assert np.all((summary.stop_chainage_m > 60) & (summary.stop_chainage_m < 180))
    # non-arrivals count as 0 m/s in the speed percentiles
    assert summary.speed_mps[0, 1] == 0.0 and summary.speed_mps[-1, 1] > 0.0
    assert summary.percentiles == (1.0, 5.0, 50.0, 95.0)
    # a time percentile p is reached where at least p % of the samples arrive, not elsewhere
    arrived = summary.arrival_probability[1]
    reached = np.isfinite(summary.time_s[:, 1])
    np.testing.assert_array_equal(reached, np.array([1.0, 5.0, 50.0, 95.0]) / 100 < arrived)
    assert np.all(np.isfinite(summary.time_s[:, 0]))


def test_stall_everywhere_gives_nan_times_not_an_exception() -> None:
    profile = Profile.from_arrays([20.0, 50.0], [18.0, -30.0], ["a", "b"], [20.0, 70.0])
    summary = run_ensemble(profile, SPEC, 100, seed=0)
    assert summary.arrival_probability[1] == 0.0
    assert np.isnan(summary.time_s[:, 1]).all()
    assert np.all(summary.speed_mps[:, 1] == 0.0)


def test_rank_correlations_equal_scipy() -> None:
    samples = draw(800, seed=5)
    run = integrate_distance(default_yard(), samples)
    speed = np.where(run.arrived, run.speed_mps, 0.0)
    ours = rank_correlations(samples, speed)
    for name in ("wind_mps", "mass_kg", "resistance_permille"):
        for k in (0, 4, 7):
            expected = spearmanr(getattr(samples, name), speed[:, k]).statistic
            assert ours[name][k] == pytest.approx(expected, abs=1e-12)
    assert "kappa" not in ours  # a fixed input has no correlation to report


def test_summary_percentiles_are_ordered_and_energies_consistent() -> None:
    summary = run_ensemble(default_yard(), SPEC, 3000, seed=6, percentiles=(5, 25, 50, 75, 95))
    assert np.all(np.diff(summary.speed_mps, axis=0) >= 0)
    arrived_all = summary.arrival_probability == 1.0
    assert np.all(np.diff(summary.time_s[:, arrived_all], axis=0) >= 0)
    assert np.all(np.diff(summary.time_s[2], axis=0)[arrived_all[1:]] > 0)
    assert set(summary.spearman) == {"speed", "time", "energy"}


def test_latin_hypercube_is_stratified_and_paired_to_independence() -> None:
    spec = EnsembleSpec(
        release_speed_mps=Uniform(0.25, 0.8),
        mass_kg=Uniform(24_000, 68_000),
        wind_mps=Triangular(-15.0, 0.0, 15.0),
        resistance_permille=Triangular(1.8, 2.5, 4.2),
    )
    n = 2000
    lhs = spec.sample(np.random.default_rng(3), n, "lhs")
    # one draw in each of n equal-probability strata, for every input
    strata = np.floor((lhs.release_speed_mps - 0.25) / 0.55 * n).astype(int)
    assert sorted(strata.tolist()) == list(range(n))
    columns = np.column_stack(
        [lhs.release_speed_mps, lhs.mass_kg, lhs.wind_mps, lhs.resistance_permille]
    )
    ranks = np.argsort(np.argsort(columns, axis=0), axis=0)
    off = np.corrcoef(ranks, rowvar=False)[~np.eye(4, dtype=bool)]
    assert np.max(np.abs(off)) < 0.01  # random draws of this size scatter by about 0.02
    plain = spec.sample(np.random.default_rng(3), n)
    raw = np.corrcoef(
        np.argsort(
            np.argsort(
                np.column_stack([plain.release_speed_mps, plain.mass_kg, plain.wind_mps]), axis=0
            ),
            axis=0,
        ),
        rowvar=False,
    )[~np.eye(3, dtype=bool)]
    assert np.max(np.abs(raw)) > np.max(np.abs(off))
    with pytest.raises(InputError, match="'random' or 'lhs'"):
        spec.sample(np.random.default_rng(3), n, "sobol")


def test_a_sample_does_not_depend_on_its_batch() -> None:
    """Chunks, threads and sub-stepping must never couple samples."""
    samples = draw(3000, seed=12)
    profile = default_yard()
    whole = integrate_distance(profile, samples)
    slow = np.flatnonzero(~whole.arrived[:, -1] | (whole.speed_mps[:, -1] < 1.0))
    assert slow.size >= 3  # sub-stepped samples, the ones a batch could couple
    for i in (0, *slow[:3]):
        alone = integrate_distance(profile, samples.take(slice(i, i + 1)))
        np.testing.assert_array_equal(alone.speed_mps[0], whole.speed_mps[i])
        np.testing.assert_array_equal(alone.time_s[0], whole.time_s[i])
