"""The engine's compiled loops (C, the default for float32 states) give the numpy path's
results bit for bit, and the numpy path stays: asked for (HUMP_PREDICTOR_KERNELS=numpy), for
float64 states, and without the library."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics import kernels
from hump_predictor.physics.backward import integrate_backward
from hump_predictor.physics.dynamics import coefficients, integrate_distance
from hump_predictor.physics.exponential import exp_nonpositive
from hump_predictor.physics.inputs import Loading, ModelLevel
from hump_predictor.physics.shift import shift_last_point
from hump_predictor.service.events import Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.routing import plan_cut
from hump_predictor.uncertainty.distributions import TruncatedNormal, Uniform
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate
from hump_predictor.uncertainty.wind_process import WindProcess

T0 = 1_800_000_000.0
N = 3000


def _both(monkeypatch: pytest.MonkeyPatch, run: Callable[[], Any]) -> tuple[Any, Any]:
    """``run()`` with the compiled loops (the default), then with the numpy path."""
    monkeypatch.delenv(kernels.ENVIRONMENT, raising=False)
    assert kernels.enabled(np.float32)  # make setup builds them: a missing build fails here
    compiled = run()
    monkeypatch.setenv(kernels.ENVIRONMENT, kernels.NUMPY)
    assert not kernels.enabled(np.float32)
    return compiled, run()


def _config() -> PredictorConfig:
    return PredictorConfig.from_parameters({**defaults(), "ensemble.samples": N})


def _plan(config: PredictorConfig, track: str = "4", free_m: float = 400.0) -> Any:
    return plan_cut(
        config.yard.route(track), free_m, 5.0, config.decision.retarder_exit_speeds_mps
    )


def _spec(release: tuple[float, float] = (0.8, 1.6)) -> EnsembleSpec:
    # wide enough that some cuts crawl and stop (refined steps, stops) and some tailwinds
    # push (signed drag)
    return EnsembleSpec(
        release_speed_mps=Uniform(*release),
        mass_kg=Uniform(20_000.0, 90_000.0),
        resistance_permille=TruncatedNormal(1.8, 0.9, 0.2, 6.0),
        wind_mps=TruncatedNormal(0.0, 5.0, -12.0, 12.0),
    )


def test_forward_runs_are_identical_with_stops_caps_and_a_wind_process(monkeypatch) -> None:
    config = _config()
    plan = _plan(config)
    process = WindProcess(sigma_mps=1.5, time_scale_s=20.0)

    def run() -> Any:
        return simulate(
            plan.profile,
            _spec(),
            N,
            (3, 4),
            speed_caps_mps=plan.speed_caps_mps,
            wind_process=process,
        )

    (inputs_a, a), (inputs_b, b) = _both(monkeypatch, run)
    np.testing.assert_array_equal(inputs_a.resistance_permille, inputs_b.resistance_permille)
    assert 0 < int(np.isfinite(a.stop_chainage_m).sum()) < N  # some stop, most do not
    for field in ("speed_mps", "time_s", "stop_chainage_m", "wind_mps"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_forward_history_and_a_start_at_a_retarder_are_identical(monkeypatch) -> None:
    config = _config()
    plan = _plan(config)
    inputs, _ = simulate(plan.profile, _spec(), N, (5, 6))
    start = plan.route.retarders[1].chainage_m

    def run() -> Any:
        return integrate_distance(
            plan.profile,
            inputs,
            keep_history=True,
            start_chainage_m=start,
            start_time_s=7.0,
            speed_caps_mps=plan.speed_caps_mps,
        )

    a, b = _both(monkeypatch, run)
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
    np.testing.assert_array_equal(a.history.speed_mps, b.history.speed_mps)
    np.testing.assert_array_equal(a.history.time_s, b.history.time_s)


def test_backward_limits_are_identical_to_common_and_own_ends_and_a_varying_wind(
    monkeypatch,
) -> None:
    config = _config()
    plan = _plan(config)
    inputs, _ = simulate(plan.profile, _spec(), N, (7, 8))
    coef = coefficients(plan.profile, inputs, ModelLevel.WIND, 9.81)
    retarders = plan.route.retarders
    targets = np.broadcast_to(np.array([1.6, 0.0])[:, None], (2, N))
    offsets = np.random.default_rng(1).normal(0.0, 8.0, N)
    # and ends all along the stretch (a track filling up): samples join interval by interval
    stretch = plan.coupling_chainage_m - retarders[-1].chainage_m
    spread = np.random.default_rng(3).uniform(-0.97 * stretch, 0.0, N)
    wind_chainage = np.array([0.0, 200.0, 300.0])
    wind = np.random.default_rng(2).normal(0.0, 4.0, (N, 3))

    def run() -> list[np.ndarray]:
        # the common end, ends near it, ends all along the stretch
        return [
            *(
                integrate_backward(
                    plan.profile,
                    coef,
                    retarders[-1].chainage_m,
                    plan.coupling_chainage_m,
                    targets,
                    end_offsets_m=ends,
                )
                for ends in (None, offsets, spread)
            ),
            integrate_backward(
                plan.profile,
                coef,
                retarders[1].chainage_m,
                retarders[2].chainage_m,
                1.0,
                wind_mps=wind,
                wind_chainage_m=wind_chainage,
            ),
        ]

    compiled, numpy_path = _both(monkeypatch, run)
    for a, b in zip(compiled, numpy_path, strict=True):
        np.testing.assert_array_equal(a, b)
    assert (compiled[0] == 0).any() and (compiled[0] > 0.3).any()  # the clip and the climb


def test_envelopes_with_advice_are_identical(monkeypatch) -> None:
    def run() -> list[Any]:
        predictor = Predictor(_config(), T0)
        for i in range(30):
            predictor.on_wind(WindSample(T0 + i, "a", 3.0, 90.0, math.nan), T0 + i)
        predictor.on_occupancy(Occupancy(T0 + 40, "4", 400.0, 10), T0 + 40)
        out = []
        for k in range(4):
            loading = (Loading.EMPTY, Loading.LOADED)[k % 2]
            mass = (22_000.0, 68_000.0)[k % 2]
            stamp = T0 + 60 + 60 * k
            cut = Release(
                stamp, f"C{k}", k + 1, 1.2, mass, 2, loading, destination_track=str(k + 3)
            )
            envelope = predictor.on_release(cut, cut.stamp_s).envelope
            assert envelope is not None
            out.append(envelope)
        return out

    compiled, numpy_path = _both(monkeypatch, run)
    for a, b in zip(compiled, numpy_path, strict=True):
        np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
        np.testing.assert_array_equal(a.time_s, b.time_s)
        np.testing.assert_array_equal(a.advice.advice_mps, b.advice.advice_mps)
        np.testing.assert_array_equal(a.advice.high_mps, b.advice.high_mps)


def test_a_shifted_coupling_point_is_identical_with_stalls_both_ways(monkeypatch) -> None:
    """shift_last_point's float64 roll: samples moved on (some stall before their point, some
    that had stopped short reach a nearer one) and back, with a tailwind and a headwind."""
    config = _config()
    plan = _plan(config)
    inputs, run = simulate(plan.profile, _spec(), N, (7, 8))
    offsets = np.random.default_rng(5).uniform(-60.0, 80.0, N)

    def shifted() -> Any:
        return shift_last_point(run, plan.profile, inputs, offsets, 9.81)

    compiled, numpy_path = _both(monkeypatch, shifted)
    for field in ("speed_mps", "time_s", "arrived", "stop_chainage_m"):
        np.testing.assert_array_equal(getattr(compiled, field), getattr(numpy_path, field))
    newly = np.isfinite(compiled.stop_chainage_m) & run.arrived[:, -1]  # stalled in the roll
    assert newly.any() and compiled.arrived[:, -1].any()
    assert (~run.arrived[:, -1] & compiled.arrived[:, -1]).any()  # a nearer point reached


def test_the_numpy_path_stays_for_float64_and_without_the_library(monkeypatch) -> None:
    monkeypatch.delenv(kernels.ENVIRONMENT, raising=False)
    assert kernels.enabled(np.float32)  # the default
    assert not kernels.enabled(np.float64)
    monkeypatch.setattr(kernels, "_library", lambda: None)
    assert not kernels.enabled(np.float32)
    config = _config()
    plan = _plan(config)
    _, run = simulate(plan.profile, _spec(), 200, (9, 9))  # runs, on numpy alone
    assert np.isfinite(run.speed_mps[:, 1]).all()


def test_a_wind_process_run_takes_one_call_per_stretch_between_retarders(monkeypatch) -> None:
    """With a wind process (or none), the compiled run crosses each stretch between
    retarders in one call, never step by step; a wind path of another kind steps here."""
    monkeypatch.delenv(kernels.ENVIRONMENT, raising=False)
    config = _config()
    plan = _plan(config)
    inputs, _ = simulate(plan.profile, _spec(), N, (3, 4))
    calls: list[tuple[int, int]] = []
    run_whole = kernels.forward_run

    def counted(state: Any, first: int, last: int, *args: Any) -> int:
        calls.append((first, last))
        return run_whole(state, first, last, *args)

    def refused(*args: Any) -> Any:
        raise AssertionError("stepped one grid step at a time")

    monkeypatch.setattr(kernels, "forward_run", counted)
    monkeypatch.setattr(kernels, "forward_step", refused)
    path = WindProcess(1.5, 20.0).path(inputs.wind_mps, np.random.default_rng(1))
    run = integrate_distance(
        plan.profile, inputs, speed_caps_mps=plan.speed_caps_mps, wind_path=path
    )
    assert len(calls) == len(plan.speed_caps_mps) + 1  # a stretch before each, and the last
    assert calls[0][0] == 0 and all(a[1] == b[0] for a, b in itertools.pairwise(calls))
    assert np.isfinite(run.speed_mps[:, -1]).any()

    class Gusts:  # a wind path that is not an OU process: the step-by-step loop
        def initial(self) -> Any:
            return inputs.wind_mps

        def advance(self, wind: Any, time_s: Any, dt_s: Any) -> Any:
            return wind + 0.1

    with pytest.raises(AssertionError, match="one grid step"):
        integrate_distance(plan.profile, inputs, wind_path=Gusts())


def test_the_wind_decay_is_the_same_number_compiled_and_in_numpy() -> None:
    x = -np.concatenate(
        [np.random.default_rng(2).exponential(2.0, 20_000), [0.0, 1e-300, 0.5 * math.log(2)]]
    )
    x = np.concatenate([x, [-0.0, -699.9, -700.0, -800.0, math.nan]])
    np.testing.assert_array_equal(kernels.exp_nonpositive(x), exp_nonpositive(x))


def test_a_loop_that_could_not_allocate_is_an_error_naming_it() -> None:
    kernels._check([0, 7], "forward run")  # counts and successes pass
    with pytest.raises(MemoryError, match="compiled forward run"):
        kernels._check([3, -1], "forward run")
