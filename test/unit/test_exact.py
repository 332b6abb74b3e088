"""The integrators against exact solutions (tier 1: closed forms and a converged reference)."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.physics import exact
from hump_predictor.physics.dynamics import coefficients, integrate_distance, integrate_time
from hump_predictor.physics.inputs import Cut, Environment, ModelLevel, SampleSet, Scenario
from hump_predictor.physics.profile import Profile, default_yard, paper_profile
from reference import reference_run

ACCURATE_TOL_MPS = 1e-4  # the bar for the accurate method
TIME_TOL_S = 1e-3
# Where the method is exact (constant acceleration), only rounding is left: the accurate
# method carries its state in float32 (~6e-8 relative), and sums times in float64.
ROUNDING_MPS = 1e-6
ROUNDING_S = 1e-5


def one(mass_kg: float = 68_000.0, wind_mps: float = 0.0, v0: float = 0.5, **cut) -> SampleSet:
    return SampleSet.from_scenario(
        Scenario(
            cut=Cut(mass_kg=mass_kg, **cut),
            environment=Environment(wind_mps=wind_mps),
            release_speed_mps=v0,
        )
    )


def yard_cuts(n: int, min_speed_mps: float, wind_mps: float, seed: int) -> SampleSet:
    """``n`` cuts released at [min_speed_mps, 2) m/s into ``wind_mps``, light to heavy."""
    rng = np.random.default_rng(seed)
    return SampleSet(
        release_speed_mps=rng.uniform(min_speed_mps, 2.0, n),
        mass_kg=rng.uniform(24_000, 90_000, n),
        kappa=0.06,
        frontal_area_m2=9.5,
        drag_coefficient=1.2,
        resistance_permille=rng.uniform(1.0, 2.0, n),
        gradient_offset_permille=0.0,
        wind_mps=wind_mps,
        air_density_kgpm3=1.225,
    )


def test_eq5_zero_drag_single_section() -> None:
    run = integrate_distance(paper_profile(), one(drag_coefficient=0.0))
    expected = exact.eq5_speed(0.5, 0.018, 0.0025, 0.06, 60.0)
    assert expected == pytest.approx(4.178968, abs=5e-7)
    assert run.speed_mps[0, 0] == pytest.approx(expected, abs=ROUNDING_MPS)
    accel = 9.81 * (0.018 - 0.0025) / 1.06
    assert run.time_s[0, 0] == pytest.approx(exact.eq5_time(0.5, expected, accel), abs=ROUNDING_S)


def test_eq5_zero_drag_every_chainage_of_a_multisection_profile() -> None:
    profile = Profile.from_arrays(
        [40.0, 70.0, 90.0],
        [35.0, 10.0, -4.0],
        ["a", "b", "c", "d"],
        [25.0, 40.0, 150.0, 200.0],
        [0.0, 0.6, 0.0],
    )
    run = integrate_distance(profile, one(drag_coefficient=0.0, v0=1.2))
    v, t = 1.2, 0.0
    expected_v, expected_t = [], []
    start = 0.0
    bounds = profile.boundaries_m
    for k, section in enumerate(profile.sections):
        net_permille = section.gradient_permille - 2.5 - section.extra_resistance_permille
        accel = 9.81 * net_permille / 1000 / 1.06
        for c in profile.chainage_m:
            if bounds[k] < c <= bounds[k + 1]:
                vc = np.sqrt(v**2 + 2 * accel * (c - start))
                expected_v.append(vc)
                expected_t.append(t + exact.eq5_time(v, vc, accel))
        v_end = np.sqrt(v**2 + 2 * accel * (bounds[k + 1] - start))
        t += exact.eq5_time(v, v_end, accel)
        v, start = v_end, bounds[k + 1]
    np.testing.assert_allclose(run.speed_mps[0], expected_v, rtol=0, atol=ROUNDING_MPS)
    np.testing.assert_allclose(run.time_s[0], expected_t, rtol=0, atol=ROUNDING_S)


@pytest.mark.parametrize("mass_kg", [24_000.0, 68_000.0])
@pytest.mark.parametrize("wind_mps", [-15.0, -12.0, 0.0, 3.0, 12.0, 15.0])
def test_drag_closed_form_single_section(mass_kg: float, wind_mps: float) -> None:
    """Covers a tailwind faster than the cut: the relative speed changes sign mid-run."""
    samples = one(mass_kg=mass_kg, wind_mps=wind_mps)
    profile = paper_profile()
    coef = coefficients(profile, samples, ModelLevel.WIND, 9.81)
    v, t = exact.section_speed(0.5, 60.0, coef.a_static[0, 0], coef.drag[0], wind_mps)
    run = integrate_distance(profile, samples)
    print(f"m={mass_kg:.0f} u={wind_mps:+.0f}: ours {run.speed_mps[0, 0]:.7f} exact {v:.7f}")
    assert abs(run.speed_mps[0, 0] - v) < ACCURATE_TOL_MPS / 3
    assert abs(run.time_s[0, 0] - t) < TIME_TOL_S


def test_closed_form_chained_over_long_descending_profile_with_tailwind_faster_than_cut() -> None:
    profile = Profile.from_arrays(
        [60.0, 200.0, 300.0, 400.0],
        [18.0, 8.0, 5.0, 3.0],
        [f"p{i}" for i in range(8)],
        [30.0, 60.0, 100.0, 260.0, 400.0, 560.0, 800.0, 960.0],
    )
    samples = one(mass_kg=24_000.0, wind_mps=15.0)
    coef = coefficients(profile, samples, ModelLevel.WIND, 9.81)
    run = integrate_distance(profile, samples)
    bounds = profile.boundaries_m
    v_start, t_start = 0.5, 0.0
    for k in range(len(profile.sections)):
        a, d = coef.a_static[0, k], coef.drag[0]
        for j, c in enumerate(profile.chainage_m):
            if bounds[k] < c <= bounds[k + 1]:
                vc, tc = exact.section_speed(v_start, c - bounds[k], a, d, 15.0)
                assert abs(run.speed_mps[0, j] - vc) < ACCURATE_TOL_MPS / 10, profile.chainages[j]
                assert abs(run.time_s[0, j] - (t_start + tc)) < TIME_TOL_S
        v_end, t_sec = exact.section_speed(v_start, bounds[k + 1] - bounds[k], a, d, 15.0)
        v_start, t_start = v_end, t_start + t_sec
    # the wind outruns the cut over the whole profile: the q < 0 branch is what is tested
    assert np.all(run.speed_mps[0] < 15.0)


@pytest.mark.parametrize("wind_mps", [-15.0, 0.0, 15.0])
def test_accurate_within_1e4_of_converged_reference_on_default_yard(wind_mps: float) -> None:
    samples = yard_cuts(6, 0.25, wind_mps, seed=7)
    profile = default_yard()
    run = integrate_distance(profile, samples)
    for i in range(samples.size):
        speeds, times = reference_run(profile, samples, i)
        np.testing.assert_array_equal(np.isnan(speeds), ~run.arrived[i])
        ok = ~np.isnan(speeds)
        assert np.max(np.abs(run.speed_mps[i, ok] - speeds[ok]), initial=0) < ACCURATE_TOL_MPS
        assert np.max(np.abs(run.time_s[i, ok] - times[ok]), initial=0) < TIME_TOL_S


@pytest.mark.parametrize("wind_mps", [-15.0, 15.0])
def test_fine_step_float64_engine_is_a_converged_reference(wind_mps: float) -> None:
    """The benchmark's reference (0.25 m steps, float64) against DOP853 at rtol 1e-12."""
    samples = yard_cuts(4, 0.3, wind_mps, seed=11)
    profile = default_yard()
    run = integrate_distance(profile, samples, step_m=0.25, state_dtype=np.float64)
    for i in range(samples.size):
        speeds, times = reference_run(profile, samples, i)
        ok = ~np.isnan(speeds)
        moving = ok & (speeds >= 0.3)
        np.testing.assert_array_equal(ok, run.arrived[i])
        assert np.max(np.abs(run.speed_mps[i, moving] - speeds[moving]), initial=0) < 1e-6
        assert np.max(np.abs(run.time_s[i, ok] - times[ok]), initial=0) < 1e-4


def test_state_precision_is_checked() -> None:
    with pytest.raises(InputError, match="state_dtype"):
        integrate_distance(paper_profile(), one(), state_dtype=np.float16)


def test_paper_method_converges_to_reference_at_first_order() -> None:
    samples = one(mass_kg=24_000.0, wind_mps=-12.0)
    profile = paper_profile()
    reference = reference_run(profile, samples, 0)[0][0]
    errors = [
        abs(integrate_time(profile, samples, dt_s=dt).speed_mps[0, 0] - reference)
        for dt in (0.02, 0.01, 0.005)
    ]
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.25)
