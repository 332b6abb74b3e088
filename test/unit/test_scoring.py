"""Scores of probabilistic predictions: hand-built cases of known answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hump_predictor.service.metrics import RunningMetrics, reading_scores
from hump_predictor.uncertainty.scoring import (
    coverage_by_detector,
    crps,
    histogram,
    pit,
    scores,
    uniformity,
    with_noise,
)


def test_crps_of_a_point_ensemble_is_the_absolute_error() -> None:
    ensemble = np.array([[2.0], [5.0], [-1.0]])
    observed = np.array([3.5, 5.0, 1.0])
    np.testing.assert_allclose(crps(ensemble, observed), [1.5, 0.0, 2.0], atol=1e-15)


def test_crps_equals_the_integral_of_the_squared_cdf_difference() -> None:
    members = np.array([[0.3, 1.7, 1.0, 2.4]])
    y = 1.2
    x = np.linspace(-2.0, 5.0, 700_001)
    cdf = np.mean(members[0][:, None] <= x[None, :], axis=0)
    integrand = (cdf - (x >= y)) ** 2
    integral = float(np.sum(integrand[:-1] * np.diff(x)))
    assert crps(members, np.array([y]))[0] == pytest.approx(integral, abs=2e-5)


def test_crps_of_a_normal_ensemble_matches_the_closed_form() -> None:
    # CRPS(N(mu, s), y) = s * (z (2 Phi(z) - 1) + 2 phi(z) - 1 / sqrt(pi)), z = (y - mu) / s
    mu, s = 1.0, 0.5
    m = 20_000
    quantiles = mu + s * np.sqrt(2) * _erfinv(2 * (np.arange(m) + 0.5) / m - 1)
    ys = np.array([1.0, 1.4, 0.2, 2.5])
    z = (ys - mu) / s
    phi = np.exp(-(z**2) / 2) / math.sqrt(2 * math.pi)
    cdf = 0.5 * (1 + np.vectorize(math.erf)(z / math.sqrt(2)))
    exact = s * (z * (2 * cdf - 1) + 2 * phi - 1 / math.sqrt(math.pi))
    got = crps(np.tile(quantiles, (ys.size, 1)), ys)
    np.testing.assert_allclose(got, exact, rtol=1e-3)


def _erfinv(values: np.ndarray) -> np.ndarray:
    from scipy.special import erfinv

    return np.asarray(erfinv(values))


def test_crps_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError, match="expected"):
        crps(np.zeros((3, 2)), np.zeros(2))


def test_pit_is_the_rank_of_the_observation() -> None:
    rng = np.random.default_rng(1)
    ensemble = np.tile(np.arange(1.0, 10.0), (4, 1))  # 9 members: 1..9
    observed = np.array([0.5, 9.5, 4.5, 2.5])  # ranks 0, 9, 4, 2 of 10
    values = pit(ensemble, observed, rng)
    ranks = np.floor(values * 10)
    np.testing.assert_array_equal(ranks, [0, 9, 4, 2])


def test_pit_shares_ties_at_random_and_is_uniform_when_calibrated() -> None:
    rng = np.random.default_rng(2)
    # every member equals the observation: the rank is uniform over 0..m
    ties = pit(np.ones((20_000, 4)), np.ones(20_000), rng)
    counts = histogram(ties, 5)
    assert np.all(np.abs(counts / ties.size - 0.2) < 0.01)
    # observation exchangeable with the members
    draws = rng.normal(size=(2_000, 31))
    calibrated = uniformity(pit(draws[:, 1:], draws[:, 0], rng))
    assert calibrated.n == 2_000 and calibrated.dof == 9
    assert calibrated.p_value > 0.01 and calibrated.ks_p_value > 0.01


def test_an_overconfident_ensemble_is_rejected() -> None:
    rng = np.random.default_rng(3)
    observed = rng.normal(size=1_000)
    narrow = rng.normal(scale=0.6, size=(1_000, 50))
    result = uniformity(pit(narrow, observed, rng))
    assert result.p_value < 1e-6 and result.ks_p_value < 1e-6
    # U-shaped: the outer bins hold the most
    assert result.counts[0] > 2 * result.counts[5] and result.counts[-1] > 2 * result.counts[5]
    np.testing.assert_allclose(result.density.mean(), 1.0)


def test_uniformity_of_a_known_histogram() -> None:
    # 10 values in bins 0..4 twice each: chi2 = sum (2-2)^2/2 = 0
    values = np.repeat(np.array([0.1, 0.3, 0.5, 0.7, 0.9]), 2)
    result = uniformity(values, bins=5)
    np.testing.assert_array_equal(result.counts, [2, 2, 2, 2, 2])
    assert result.chi2 == 0.0 and result.p_value == pytest.approx(1.0)
    # all in one bin of 5: chi2 = (8^2 + 4 * 2^2) / 2 = 40
    skewed = uniformity(np.full(10, 0.05), bins=5)
    assert skewed.chi2 == pytest.approx(40.0)
    assert math.isnan(uniformity(np.array([np.nan]), bins=5).p_value)


def test_coverage_by_detector_in_chainage_order() -> None:
    detector = ["b", "a", "b", "b", "cp", "a"]
    chainage = np.array([130.0, 60.0, 130.0, 130.0, 300.0, 60.0])
    inside = np.array([True, True, True, False, True, False])
    widths = np.array([2.0, 1.0, 2.0, 2.0, 4.0, 3.0])
    result = coverage_by_detector(detector, chainage, inside, widths)
    assert result.detector == ("a", "b", "cp")
    np.testing.assert_allclose(result.chainage_m, [60.0, 130.0, 300.0])
    np.testing.assert_array_equal(result.count, [2, 3, 1])
    np.testing.assert_allclose(result.coverage, [0.5, 2 / 3, 1.0])
    np.testing.assert_allclose(result.width_mps, [2.0, 2.0, 4.0])
    assert np.isnan(coverage_by_detector(detector, chainage, inside).width_mps).all()


def test_scores_summarise_and_noise_widens() -> None:
    rng = np.random.default_rng(4)
    chainage = np.array([10.0, 10.0, 20.0, 20.0])
    result = scores(
        ["x", "x", "y", "y"],
        chainage,
        np.array([True, False, True, True]),
        np.array([0.05, 0.97, 0.5, np.nan]),
        np.array([0.1, 0.3, np.nan, 0.2]),
        bins=2,
    )
    assert result.n == 4 and result.coverage == 0.75
    np.testing.assert_allclose(result.by_detector.coverage, [0.5, 1.0])
    assert result.crps_mps == pytest.approx(0.2)
    np.testing.assert_array_equal(result.uniformity.counts, [1, 2])
    noisy = with_noise(np.zeros((1, 100_000)), 0.2, rng)
    assert noisy.std() == pytest.approx(0.2, rel=0.02)
    np.testing.assert_array_equal(with_noise(np.ones((2, 3)), 0.0, rng), np.ones((2, 3)))


def test_running_metrics_keep_pit_crps_and_detectors() -> None:
    metrics = RunningMetrics()
    metrics.add(0.1, True, 0.55, 0.2, "d60")
    metrics.add(-0.3, False, 0.99, 0.4, "d60")
    metrics.add(0.0, True, detector="d130")  # no ensemble: coverage only
    assert metrics.count == 3 and metrics.scored == 2
    assert metrics.crps_mps == pytest.approx(0.3)
    np.testing.assert_array_equal(np.flatnonzero(metrics.pit_counts), [5, 9])
    assert metrics.uniformity().n == 2
    assert metrics.by_detector["d60"].coverage == 0.5
    assert metrics.by_detector["d130"].count == 1
    assert math.isnan(metrics.by_detector["d130"].crps_mps)


def test_reading_scores_interpolate_the_members() -> None:
    # members 1..99 m/s at 0 m and twice that at 100 m: at 50 m, 1.5 x; one did not arrive
    base = np.arange(1.0, 100.0)
    speed = np.stack([base, 2 * base], axis=1)
    arrived = np.ones_like(speed, dtype=bool)
    arrived[0, 1] = False  # the 1 m/s member stops before 100 m: 0 m/s there
    speed[0, 1] = np.nan
    chainage = np.array([0.0, 100.0])
    pit_value, crps_mps = reading_scores(speed, arrived, chainage, 50.0, 75.1, 0.0, 1)
    members = 1.5 * base
    members[0] = 0.5
    assert int(pit_value * 100) == int(np.sum(members < 75.1))
    assert crps_mps == pytest.approx(float(crps(members[None, :], np.array([75.1]))[0]))
    # the same reading, the same scores
    assert reading_scores(speed, arrived, chainage, 50.0, 75.1, 0.3, 7) == reading_scores(
        speed, arrived, chainage, 50.0, 75.1, 0.3, 7
    )


def test_the_validation_diagnostics_show_the_scores_and_warn_on_a_skewed_pit() -> None:
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.service.predictor import Predictor

    predictor = Predictor(PredictorConfig.from_parameters(defaults()), 0.0)
    calibrated = RunningMetrics()
    for i in range(300):  # 30 per bin: flat
        calibrated.add(0.0, True, (i + 0.5) / 300, 0.1, "master_radar" if i % 3 else "cp")
    predictor.metrics[("loaded", "summer")] = calibrated

    def validation() -> tuple[str, dict[str, str]]:
        (report,) = [r for r in predictor.diagnostics(10.0) if r.name == "validation"]
        return report.level, report.values

    level, values = validation()
    assert level == "OK"
    assert values["summer.loaded.crps_mps"] == "0.1000"
    assert values["summer.loaded.pit_counts"] == " ".join(["30"] * 10)
    assert float(values["summer.loaded.pit_uniformity_p"]) == pytest.approx(1.0)
    assert values["summer.loaded.detector.master_radar.readings"] == "200"
    assert values["summer.loaded.detector.cp.coverage_p05_p95"] == "1.000"
    skewed = RunningMetrics()
    for i in range(300):
        skewed.add(0.5, i % 2 == 0, 0.99 if i % 2 else (i + 0.5) / 300, 0.3)
    predictor.metrics[("empty", "summer")] = skewed
    level, values = validation()
    assert level == "WARN"
    assert float(values["summer.empty.pit_uniformity_p"]) < 0.01
