"""Backward integration: the inverse of the forward engine, and the windows built on it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.backward import backward_grid, integrate_backward
from hump_predictor.physics.dynamics import coefficients, integrate_distance
from hump_predictor.physics.inputs import ModelLevel, SampleSet
from hump_predictor.physics.profile import Profile
from hump_predictor.service.advice import Advisor
from hump_predictor.service.routing import CutPlan, plan_cut
from hump_predictor.uncertainty.distributions import Fixed, TruncatedNormal, Uniform
from hump_predictor.uncertainty.ensemble import EnsembleSpec

G = 9.81
TOLERANCE_MPS = 0.01  # the bar for the inverse against forward bisection


def _config(**changes: object) -> PredictorConfig:
    return PredictorConfig.from_parameters({**defaults(), **changes})


def _plan(config: PredictorConfig, track: str = "4", free_m: float = 300.0) -> CutPlan:
    return plan_cut(
        config.yard.route(track), free_m, 5.0, config.decision.retarder_exit_speeds_mps
    )


def _samples(n: int, seed: int = 3, drag: bool = True) -> SampleSet:
    spec = EnsembleSpec(
        release_speed_mps=Uniform(0.8, 1.6),
        mass_kg=Uniform(20_000.0, 90_000.0),
        resistance_permille=TruncatedNormal(1.6, 0.6, 0.3, 4.0),
        gradient_offset_permille=TruncatedNormal(0.0, 0.2, -1.0, 1.0),
        wind_mps=TruncatedNormal(0.0, 3.0, -8.0, 8.0),
        frontal_area_m2=Uniform(8.0, 10.0) if drag else Fixed(0.0),
    )
    return spec.sample(np.random.default_rng(seed), n)


def _bisect_start_speed(
    profile: Profile,
    samples: SampleSet,
    start_m: float,
    end_index: int,
    target_mps: float,
    iterations: int = 22,
) -> np.ndarray:
    """Per sample, the start speed [m/s] at which the forward engine (float64) meets the
    target at ``end_index``: above ``target_mps`` (or arriving, for 0) on one side."""
    low = np.zeros(samples.size)
    high = np.full(samples.size, 9.0)
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        run = integrate_distance(
            profile,
            replace(samples, release_speed_mps=np.maximum(mid, 1e-4)),
            start_chainage_m=start_m,
            state_dtype=np.float64,
        )
        end = run.speed_mps[:, end_index]
        over = np.isfinite(end) & ((end > target_mps) if target_mps > 0 else True)
        high = np.where(over, mid, high)
        low = np.where(over, low, mid)
    return 0.5 * (low + high)


def test_grid_is_the_engines_graded_towards_the_target_end() -> None:
    plan = _plan(_config())
    start, end = 345.0, plan.coupling_chainage_m
    nodes, section = backward_grid(plan.profile, 20.0, start, end)
    assert nodes[0] == start and nodes[-1] == end
    steps = np.diff(nodes)
    assert steps.max() <= 20.0 + 1e-9 and section.size == steps.size
    # the last interval in pieces h/2, h/4, h/8, h/16, h/16
    h = steps[-5:].sum()
    assert steps[-5:] == pytest.approx(h * np.array([1 / 2, 1 / 4, 1 / 8, 1 / 16, 1 / 16]))


def test_constant_gradient_without_drag_is_exact() -> None:
    # w is linear in s: w(start) = max(w(end) - 2 a L, 0), and the clip holds at every step
    profile = Profile.from_arrays([400.0], [2.0], ["a", "b"], [50.0, 350.0])
    samples = _samples(200, drag=False)
    coef = coefficients(profile, samples, ModelLevel.CONSTANT, G)
    a = coef.a_static[:, 0]
    for target in (0.0, 1.5, 3.0):
        expected = np.sqrt(np.maximum(target**2 - 2.0 * a * 300.0, 0.0))
        exact = integrate_backward(profile, coef, 50.0, 350.0, target, state_dtype=np.float64)
        np.testing.assert_allclose(exact, expected, rtol=1e-10, atol=1e-10)
        # the default float32 state: its rounding only, 10 times below the 1e-4 m/s target
        # (w = v^2 rounds to ~1e-6 m^2/s^2 over the steps; sqrt(w) is steep near 0)
        got = integrate_backward(profile, coef, 50.0, 350.0, target)
        moving = expected >= 0.3
        np.testing.assert_allclose(got[moving], expected[moving], rtol=0, atol=1e-5)
        np.testing.assert_allclose(got, expected, rtol=0, atol=2e-5)
    assert (a > 0).any() and (a < 0).any()  # both the clip and the climb are exercised


@pytest.mark.parametrize("target_mps", [1.5, 0.0])
def test_inverse_meets_forward_bisection_sample_by_sample(target_mps: float) -> None:
    plan = _plan(_config())
    profile, end = plan.profile, plan.coupling_index
    start = plan.route.point("track_retarder_4").chainage_m
    samples = _samples(300)
    coef = coefficients(profile, samples, ModelLevel.WIND, G)
    inverse = integrate_backward(profile, coef, start, plan.coupling_chainage_m, target_mps)
    brute = _bisect_start_speed(profile, samples, start, end, target_mps)
    pushed = inverse == 0.0  # any speed meets the target: the bisection finds ~0 too
    assert (~pushed).sum() > 200
    np.testing.assert_allclose(inverse, brute, atol=TOLERANCE_MPS)
    # and the forward engine started at the inverse's speed meets the target
    moving = ~pushed
    run = integrate_distance(
        profile,
        replace(samples.take(moving), release_speed_mps=inverse[moving]),
        start_chainage_m=start,
        state_dtype=np.float64,
    )
    if target_mps > 0:
        np.testing.assert_allclose(run.speed_mps[:, end], target_mps, atol=1e-4)


def test_inverse_with_a_wind_varying_along_the_route() -> None:
    # a wind given by chainage: constant columns give the constant-wind answer exactly, and
    # a stronger headwind over the second half needs a faster start, sample by sample
    plan = _plan(_config())
    profile, start, end = plan.profile, 345.0, plan.coupling_chainage_m
    samples = _samples(200)
    coef = coefficients(profile, samples, ModelLevel.WIND, G)
    chainage = np.array([start, 0.5 * (start + end)])
    same = np.column_stack((samples.wind_mps, samples.wind_mps))
    base = integrate_backward(profile, coef, start, end, 1.5)
    np.testing.assert_array_equal(
        integrate_backward(
            profile, coef, start, end, 1.5, wind_mps=same, wind_chainage_m=chainage
        ),
        base,
    )
    headwind = same - np.array([0.0, 4.0])
    harder = integrate_backward(
        profile, coef, start, end, 1.5, wind_mps=headwind, wind_chainage_m=chainage
    )
    assert np.all(harder >= base) and np.mean(harder > base) > 0.9


def test_window_ends_meet_forward_bisection_of_the_chance_constraints() -> None:
    # the window's upper end is the largest advice with P(coupling speed > limit) <= bound, the
    # lower one the smallest with P(stopping short) <= bound, the control error drawn per sample;
    # checked against bisection on the advice with forward ensembles
    config = _config(
        **{
            "decision.retarder_min_exit_speed_mps": [0.0, 0.0, 0.0],
            "decision.retarder_max_exit_speed_mps": [15.0, 15.0, 15.0],
            "decision.max_overspeed_probability": 0.05,
            "decision.max_stall_probability": 0.05,
        }
    )
    plan = _plan(config, free_m=80.0)  # a near coupling point: the window is open
    samples = _samples(2000)
    advisor = Advisor(plan, samples, config.decision, (7, 1))
    last = len(plan.route.retarders) - 1
    window = advisor.windows[last]
    error = advisor.control_error_mps[last]
    start = plan.route.retarders[last].chainage_m
    end = plan.coupling_index
    limit = config.decision.max_coupling_speed_mps

    def shares(advice: float) -> tuple[float, float]:
        run = integrate_distance(
            plan.profile,
            replace(samples, release_speed_mps=np.maximum(advice + error, 1e-4)),
            start_chainage_m=start,
            state_dtype=np.float64,
        )
        speed = run.speed_mps[:, end]
        return float(np.mean(speed > limit)), float(np.mean(~np.isfinite(speed)))

    def bisect(ok: object, low: float, high: float) -> float:
        for _ in range(14):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if ok(mid) else (low, mid)  # type: ignore[operator]
        return 0.5 * (low + high)

    high = bisect(lambda a: shares(a)[0] <= 0.05, 0.0, 8.0)
    low = bisect(lambda a: shares(a)[1] > 0.05, 0.0, 8.0)
    assert window.high_mps == pytest.approx(high, abs=TOLERANCE_MPS)
    assert window.low_mps == pytest.approx(low, abs=TOLERANCE_MPS)


@pytest.mark.parametrize("target_mps", [0.0, 1.5])
def test_each_sample_ending_at_its_own_coupling_point(target_mps: float) -> None:
    """Per-sample ends (the coupling point's offsets) give each sample the speed the common
    end would give it at its own end, and the forward engine from that speed meets the
    target there."""
    plan = _plan(_config())
    profile = plan.profile
    start = plan.route.point("track_retarder_4").chainage_m
    samples = _samples(240)
    coef = coefficients(profile, samples, ModelLevel.WIND, G)
    offsets = np.repeat([-37.3, -4.1, 0.0, 6.6, 41.9, 120.2], 40)
    per_sample = integrate_backward(
        profile, coef, start, plan.coupling_chainage_m, target_mps, end_offsets_m=offsets
    )
    for offset in np.unique(offsets):
        one = offsets == offset
        to = plan.coupling_chainage_m + offset
        common = integrate_backward(plan.route.profile(to), coef, start, to, target_mps)
        np.testing.assert_allclose(per_sample[one], common[one], atol=2e-3)
    moving = per_sample > 0.3
    far = offsets == 41.9
    ends = plan.route.profile(plan.coupling_chainage_m + 41.9)
    run = integrate_distance(
        ends,
        replace(samples.take(moving & far), release_speed_mps=per_sample[moving & far]),
        start_chainage_m=start,
        state_dtype=np.float64,
    )
    if target_mps > 0:
        np.testing.assert_allclose(run.speed_mps[:, -1], target_mps, atol=2e-3)
    else:  # it just gets there (or nearly stops at it)
        assert np.all(np.nan_to_num(run.speed_mps[:, -1], nan=0.0) < 0.1)
    with pytest.raises(InputError, match="end_offsets_m"):
        integrate_backward(
            profile, coef, start, plan.coupling_chainage_m, 1.5, end_offsets_m=offsets[:-1]
        )
    with pytest.raises(InputError, match="end_offsets_m"):
        integrate_backward(
            profile,
            coef,
            start,
            plan.coupling_chainage_m,
            1.5,
            end_offsets_m=np.full(offsets.size, start - plan.coupling_chainage_m - 1.0),
        )


def test_a_cut_that_crawls_within_a_step_meets_the_converged_reference(monkeypatch) -> None:
    """An adverse section the cuts climb nearly to a stop, then a falling one: the limit
    that just reaches the end is the speed that just gets over the climb (w = 0 at its top),
    and sqrt(w) is not smooth there.  Where, forwards, w falls to a fraction of itself in a
    step (or to 0), the backward step is refined as the forward engine's, and every limit of
    a sample moving at >= 0.3 m/s is within the issue's 1e-4 m/s of a float64 run at 0.25 m.
    Without the refinement it is 2e-3 (the test can fail)."""
    from hump_predictor.physics import backward, kernels

    profile = Profile.from_arrays([40.0, 40.0, 60.0], [0.0, -12.0, 8.0], ["s", "e"], [10.0, 140.0])
    samples = _samples(4_000, seed=11)
    coef = coefficients(profile, samples, ModelLevel.WIND, G)
    target = np.broadcast_to(np.array([[1.5], [0.0]]), (2, samples.size))

    def worst() -> float:
        engine = integrate_backward(profile, coef, 10.0, 140.0, target, step_m=20.0)
        reference = integrate_backward(
            profile, coef, 10.0, 140.0, target, step_m=0.25, state_dtype=np.float64
        )
        moving = reference >= 0.3
        assert moving.sum() > 1_000
        return float(np.max(np.abs(engine - reference)[moving]))

    assert worst() <= 1e-4
    # without the refinement, on the numpy path (the compiled loops give its results)
    monkeypatch.setenv(kernels.ENVIRONMENT, kernels.NUMPY)
    monkeypatch.setattr(backward, "_refined", lambda w, w_step, *args: w_step)  # none
    assert worst() > 1e-4
