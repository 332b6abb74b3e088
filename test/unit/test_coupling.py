"""The coupling chainage's error (service/coupling.py) and its reach into the envelope."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers.releases import release
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.service.coupling import CouplingError
from hump_predictor.service.events import Measurement
from hump_predictor.service.predictor import Predictor

T0 = 1_800_000_000.0


def track_config(**overrides: object) -> PredictorConfig:
    # the fixed exit speeds: most cuts reach their coupling point, so its speeds are not 0
    return PredictorConfig.from_parameters(
        {
            **defaults(),
            "ensemble.samples": 2000,
            "decision.advice_policy": "fixed",
            **{f"track.{k}": v for k, v in overrides.items()},
        }
    )


def test_the_prior_then_the_readings() -> None:
    error = CouplingError(track_config(coupling_sigma_m=10.0, coupling_prior_readings=4).track)
    assert (error.mean_m, error.sigma_m, error.readings) == (0.0, 10.0, 0)
    for e in (20.0, 24.0, 16.0, 20.0):
        error.add(e)
    error.add(math.nan)  # not a reading
    assert error.readings == 4
    # the mean is shrunk half way (4 readings against a prior worth 4)
    assert error.mean_m == pytest.approx(10.0)
    spread = sum((e - 10.0) ** 2 for e in (20.0, 24.0, 16.0, 20.0))
    assert error.sigma_m == pytest.approx(math.sqrt((4 * 100.0 + spread) / 8))


def test_the_window_keeps_the_latest_readings() -> None:
    error = CouplingError(track_config(coupling_prior_readings=0, coupling_error_window=2).track)
    for e in (100.0, 5.0, 7.0):
        error.add(e)
    assert error.readings == 2 and error.mean_m == pytest.approx(6.0)
    assert error.sigma_m == pytest.approx(1.0)
    error.configure(track_config(coupling_prior_readings=0, coupling_error_window=1).track)
    assert error.readings == 1 and error.mean_m == 7.0


def test_offsets_stay_on_the_track_and_are_seeded() -> None:
    error = CouplingError(track_config(coupling_sigma_m=50.0).track)
    a = error.offsets(5000, np.random.default_rng(1), -20.0, 30.0)
    b = error.offsets(5000, np.random.default_rng(1), -20.0, 30.0)
    assert np.array_equal(a, b)
    assert a.min() == -20.0 and a.max() == 30.0  # clipped at both ends
    assert 0.2 < np.mean(a == 30.0) < 0.35  # P(N(0, 50) > 30) = 0.27
    none = CouplingError(track_config(coupling_sigma_m=0.0).track)
    assert not none.offsets(10, np.random.default_rng(1), -20.0, 30.0).any()


def _coupling_band(
    config: PredictorConfig, offsets_m: tuple[float, ...]
) -> tuple[float, float, float]:
    """P5, P50, P95 [m/s] at the coupling point of a cut released after cuts that coupled
    ``offsets_m`` from their predicted coupling points."""
    p = Predictor(config, T0)
    for i, offset_m in enumerate(offsets_m, start=1):
        env = p.on_release(release(i, T0 + i), T0 + i).envelope
        assert env is not None
        reading = Measurement(
            T0 + 90.0 + i, f"C{i}", "coupling_point", float(env.chainage_m[-1]) + offset_m, 1.0
        )
        assert p.on_measurement(reading, reading.stamp_s).rejected is None
    n = len(offsets_m) + 1
    env = p.on_release(release(n, T0 + 100.0), T0 + 100.0).envelope
    assert env is not None
    p05, p50, p95 = (float(env.speed_mps[i][-1]) for i in range(3))
    return p05, p50, p95


def test_the_coupling_band_carries_the_learned_error() -> None:
    """No error: the physics' band.  Cuts that all coupled 40 m further on lower the next
    cut's P50 (it rolls further on a falling speed), 40 m nearer raise it; cuts +-40 m off
    give a P50 between those two (the samples couple 40 m or more either side)."""
    exact = track_config(coupling_sigma_m=0.0, coupling_prior_readings=0)
    _, p50_0, _ = _coupling_band(exact, (0.0, 0.0, 0.0, 0.0))
    _, p50_spread, _ = _coupling_band(exact, (40.0, -40.0, 40.0, -40.0))
    _, p50_far, _ = _coupling_band(exact, (40.0, 40.0, 40.0, 40.0))
    _, p50_near, _ = _coupling_band(exact, (-40.0, -40.0, -40.0, -40.0))
    assert p50_far < p50_0 - 0.05 < p50_0 + 0.05 < p50_near
    assert p50_far < p50_spread < p50_near
