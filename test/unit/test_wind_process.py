"""The wind as a random process in the ensemble: the integrator's wind paths, the ensemble's
Ornstein-Uhlenbeck fluctuation, and its fit to the anemometer's recent samples."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.profile import default_yard
from hump_predictor.service.events import WindSample
from hump_predictor.service.wind import CONSTANT, WindEstimator
from hump_predictor.uncertainty.distributions import Fixed, Gamma, Normal
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate
from hump_predictor.uncertainty.wind_process import WindProcess, fit_series

PROFILE = default_yard()
T0 = 1_800_000_000.0


def samples(n: int, wind_mps: float | np.ndarray = 0.0) -> SampleSet:
    rng = np.random.default_rng(3)
    return SampleSet(
        release_speed_mps=rng.uniform(1.0, 2.0, n),
        mass_kg=rng.uniform(25_000.0, 90_000.0, n),
        kappa=0.05,
        frontal_area_m2=9.0,
        drag_coefficient=1.3,
        resistance_permille=rng.uniform(1.0, 3.0, n),
        gradient_offset_permille=0.0,
        wind_mps=wind_mps,
        air_density_kgpm3=1.225,
    )


class Steady:
    """A wind path that keeps each sample's wind: the constant-wind run."""

    def __init__(self, wind_mps: np.ndarray) -> None:
        self.wind_mps = wind_mps

    def initial(self) -> np.ndarray:
        return self.wind_mps

    def advance(self, wind_mps: np.ndarray, time_s: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        return wind_mps


class Switch:
    """A wind that turns from ``before_mps`` to ``after_mps`` at ``at_s`` after release."""

    def __init__(self, n: int, before_mps: float, after_mps: float, at_s: float) -> None:
        self.n, self.before, self.after, self.at_s = n, before_mps, after_mps, at_s

    def initial(self) -> np.ndarray:
        return np.full(self.n, self.before)

    def advance(self, wind_mps: np.ndarray, time_s: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        return np.where(time_s >= self.at_s, self.after, self.before)


def test_a_steady_wind_path_is_the_constant_wind_run() -> None:
    wind = np.linspace(-8.0, 8.0, 64)
    plain = integrate_distance(PROFILE, samples(64, wind))
    steady = integrate_distance(PROFILE, samples(64, wind), wind_path=Steady(wind))
    np.testing.assert_array_equal(plain.speed_mps, steady.speed_mps)
    np.testing.assert_array_equal(plain.time_s, steady.time_s)
    assert plain.wind_mps is None
    assert steady.wind_mps is not None
    arrived = np.isfinite(steady.speed_mps)
    np.testing.assert_allclose(  # recorded in the state's precision (float32)
        steady.wind_mps[arrived], np.broadcast_to(wind[:, None], arrived.shape)[arrived], rtol=1e-7
    )


def test_a_headwind_that_sets_in_during_the_roll_slows_the_cut_in_between() -> None:
    """A headwind from 20 s on: the cut ends slower than in calm air and faster than in that
    headwind all the way, and is unchanged at chainages it passed before 20 s."""
    n = 32
    calm = integrate_distance(PROFILE, samples(n, 0.0))
    head = integrate_distance(PROFILE, samples(n, -10.0))
    turned = integrate_distance(PROFILE, samples(n, 0.0), wind_path=Switch(n, 0.0, -10.0, 20.0))
    last = np.isfinite(head.speed_mps[:, -1])
    assert last.any()
    assert np.all(turned.speed_mps[last, -1] < calm.speed_mps[last, -1])
    assert np.all(turned.speed_mps[last, -1] > head.speed_mps[last, -1])
    early = calm.time_s < 20.0 - 5.0  # well before the turn (the wind is held over a step)
    np.testing.assert_array_equal(turned.speed_mps[early], calm.speed_mps[early])
    assert turned.wind_mps is not None
    assert np.all(turned.wind_mps[np.isfinite(turned.time_s) & (turned.time_s > 30.0)] == -10.0)


def spec(wind_sigma_mps: float = 1.0) -> EnsembleSpec:
    return EnsembleSpec(
        release_speed_mps=Normal(1.5, 0.03),
        mass_kg=Normal(70_000.0, 700.0),
        kappa=Fixed(0.05),
        frontal_area_m2=Fixed(9.0),
        drag_coefficient=Fixed(1.3),
        resistance_permille=Gamma(1.8, 0.4),
        gradient_offset_permille=Fixed(0.0),
        wind_mps=Normal(-3.0, wind_sigma_mps),
        air_density_kgpm3=Fixed(1.225),
    )


def test_the_process_leaves_the_inputs_and_a_zero_process_leaves_the_run() -> None:
    plain_in, plain = simulate(PROFILE, spec(), 3000, (1, 2))
    _, zero = simulate(PROFILE, spec(), 3000, (1, 2), wind_process=WindProcess(0.0, 10.0))
    gusty_in, gusty = simulate(PROFILE, spec(), 3000, (1, 2), wind_process=WindProcess(2.0, 20.0))
    for field in dataclasses.fields(SampleSet):
        np.testing.assert_array_equal(
            getattr(plain_in, field.name), getattr(gusty_in, field.name), err_msg=field.name
        )
    np.testing.assert_array_equal(plain.speed_mps, zero.speed_mps)
    assert zero.wind_mps is None
    assert gusty.wind_mps is not None
    # the fluctuation adds spread to the wind met at each chainage, and to the speeds late
    met = gusty.wind_mps[:, -2] - gusty_in.wind_mps
    assert np.nanstd(met) == pytest.approx(2.0, rel=0.1)
    assert np.nanstd(gusty.speed_mps[:, -2]) > np.nanstd(plain.speed_mps[:, -2])


def test_the_chunks_draw_one_process() -> None:
    """Chunked or not, each sample's inputs are the same and its wind is the same process."""
    one_in, one = simulate(PROFILE, spec(), 2000, (5, 6), wind_process=WindProcess(1.5, 15.0))
    many_in, many = simulate(
        PROFILE, spec(), 2000, (5, 6), chunk=500, wind_process=WindProcess(1.5, 15.0)
    )
    np.testing.assert_array_equal(one_in.resistance_permille, many_in.resistance_permille)
    assert many.wind_mps is not None and many.wind_mps.shape == one.speed_mps.shape
    assert np.nanstd(many.wind_mps[:, -2] - many_in.wind_mps) == pytest.approx(1.5, rel=0.1)


def test_wind_process_refuses_bad_parameters() -> None:
    with pytest.raises(InputError, match="sigma_mps"):
        WindProcess(-1.0, 10.0)
    with pytest.raises(InputError, match="time_scale_s"):
        WindProcess(1.0, 0.0)
    with pytest.raises(InputError, match="start_mps"):
        WindProcess(1.0, 5.0).path(np.zeros(3), np.random.default_rng(0), np.zeros(2))


def test_fit_series_edge_cases() -> None:
    assert fit_series(np.array([1.0, 2.0]), 1.0, 120.0).sigma_mps == 0.0
    assert fit_series(np.full(50, 3.0), 1.0, 120.0).sigma_mps == 0.0
    # a constant series whose mean leaves round-off (var ~1e-30 m^2/s^2): no fluctuation,
    # so no wind path (the node fed a steady wind must not pay for one of 1e-15 m/s)
    steady = np.full(30, -3.7)
    assert float(np.var(steady)) > 0.0
    assert fit_series(steady, 1.0, 120.0).sigma_mps == 0.0
    # a real fluctuation however small stays one
    tiny = -3.7 + 1e-6 * np.random.default_rng(1).standard_normal(30)
    assert fit_series(tiny, 1.0, 120.0).sigma_mps == pytest.approx(np.std(tiny))
    white = np.random.default_rng(0).standard_normal(5000)
    fit = fit_series(white, 1.0, 120.0)
    assert fit.time_scale_s == pytest.approx(1.0)  # the shortest the samples resolve
    ramp = fit_series(np.linspace(0.0, 5.0, 2000), 1.0, 120.0)
    assert ramp.time_scale_s == 120.0  # no decorrelation within the series: the longest
    with pytest.raises(InputError, match="period_s"):
        fit_series(white, 0.0, 120.0)


def estimator(**settings: float) -> WindEstimator:
    cfg = PredictorConfig.from_parameters({**defaults(), **settings}).wind
    return WindEstimator(cfg, 90.0)  # the track runs east: wind from the west is a tailwind


def feed(est: WindEstimator, along_mps: np.ndarray) -> float:
    """Samples every second blowing from the west at ``along_mps``; returns the last stamp."""
    for i, u in enumerate(along_mps):
        stamp = T0 + i
        assert est.add(WindSample(stamp, "a", float(u), 270.0, math.nan), stamp) is None
    return T0 + len(along_mps) - 1


def test_the_estimator_fits_the_process_to_the_recent_samples() -> None:
    """An OU series of sigma 1.2 m/s and tau 8 s around 5 m/s: the estimate's process has
    them (within sampling error of 300 s), and its constant part the error of the window
    mean, not the series' whole spread."""
    rng = np.random.default_rng(7)
    path = WindProcess(1.2, 8.0).path(np.full(1, 5.0), rng)
    x, wind = [], path.initial()
    for i in range(600):
        x.append(float(wind[0]))
        wind = path.advance(wind, np.full(1, float(i)), np.ones(1))
    est = estimator()
    now = feed(est, np.maximum(np.array(x), 0.0))
    estimate = est.estimate(now)
    cfg = est.config
    assert estimate.process.sigma_mps == pytest.approx(1.2, rel=0.2)
    assert estimate.process.time_scale_s == pytest.approx(8.0, rel=0.35)
    mean_error = estimate.process.sigma_mps * math.sqrt(
        min(1.0, 2.0 * estimate.process.time_scale_s / cfg.window_s)
    )
    assert estimate.sigma_mps == pytest.approx(max(cfg.sigma_floor_mps, mean_error))
    # the longest time scale is capped, and a zero window is the constant wind
    capped = estimator(**{"wind.process_max_time_s": 3.0})
    assert capped.estimate(feed(capped, np.maximum(np.array(x), 0.0))).process.time_scale_s == 3.0
    constant = estimator(**{"wind.process_window_s": 0.0})
    still = constant.estimate(feed(constant, np.maximum(np.array(x), 0.0)))
    assert still.process == CONSTANT
    window = np.maximum(np.array(x), 0.0)[-int(cfg.window_s) - 1 :]  # both ends inclusive
    assert still.sigma_mps == pytest.approx(max(cfg.sigma_floor_mps, float(np.std(window))))
