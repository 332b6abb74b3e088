"""The class spread with the identification noise removed, on simulated estimates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hump_predictor.calibration.hierarchy import class_spread

MEAN, SPREAD = 1.6, 0.45  # permille: the empty class of the issue


def _simulated(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    noise = rng.uniform(0.2, 0.7, n)  # per-cut identification error [permille], known
    truth = MEAN + SPREAD * rng.standard_normal(n)
    return truth + noise * rng.standard_normal(n), noise


def test_recovers_a_known_spread_that_the_plain_std_overstates() -> None:
    rng = np.random.default_rng(14)
    values, noise = _simulated(rng, 400)
    fit = class_spread(values, noise)
    assert fit.runs == 400
    assert abs(fit.mean_permille - MEAN) < 0.2 * 0.5  # well inside the 0.2 permille target
    assert abs(fit.spread_permille / SPREAD - 1) < 0.1
    assert fit.raw_std_permille > 1.3 * SPREAD  # the noise inflates the plain estimate
    # the fitted parameters' errors cover the truth
    assert abs(fit.mean_permille - MEAN) < 3 * fit.mean_se_permille
    assert abs(fit.spread_permille - SPREAD) < 3 * fit.spread_se_permille
    assert fit.predictive_std_permille == pytest.approx(
        math.hypot(fit.spread_permille, fit.mean_se_permille)
    )


def test_standard_errors_match_the_spread_over_repeats() -> None:
    rng = np.random.default_rng(15)
    fits = [class_spread(*_simulated(rng, 60)) for _ in range(300)]
    means = np.array([f.mean_permille for f in fits])
    spreads = np.array([f.spread_permille for f in fits])
    mean_se = np.mean([f.mean_se_permille for f in fits])
    spread_se = np.median([f.spread_se_permille for f in fits])
    assert abs(means.mean() - MEAN) < 0.02
    assert abs(spreads.mean() / SPREAD - 1) < 0.05  # REML: nearly unbiased at 60 runs
    assert mean_se == pytest.approx(means.std(), rel=0.15)
    assert spread_se == pytest.approx(spreads.std(), rel=0.25)


def test_no_spread_beyond_the_noise_gives_zero() -> None:
    rng = np.random.default_rng(16)
    noise = np.full(200, 0.5)
    values = MEAN + noise * rng.standard_normal(200)
    fit = class_spread(values, noise)
    assert fit.spread_permille < 2 * fit.spread_se_permille  # consistent with none
    assert fit.spread_permille < 0.25 * fit.raw_std_permille
    assert fit.mean_se_permille == pytest.approx(
        1 / math.sqrt(np.sum(1 / (fit.spread_permille**2 + noise**2)))
    )


def test_without_noise_it_is_the_sample_spread() -> None:
    values = np.array([1.0, 2.0, 3.0, 4.0])
    fit = class_spread(values, np.zeros(4))
    assert fit.mean_permille == pytest.approx(2.5)
    # REML without noise: the unbiased (ddof=1) standard deviation
    assert fit.spread_permille == pytest.approx(np.std(values, ddof=1), rel=1e-4)
    assert fit.mean_se_permille == pytest.approx(fit.spread_permille / 2, rel=1e-4)


def test_rejects_too_few_estimates() -> None:
    with pytest.raises(ValueError, match="n >= 2"):
        class_spread(np.array([1.0]), np.array([0.1]))


def test_a_class_of_few_runs_is_predicted_wider() -> None:
    from hump_predictor.calibration.coasting import ClassFit, calibrations_from
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults

    config = PredictorConfig.from_parameters(defaults())
    rng = np.random.default_rng(17)
    few = class_spread(*_simulated(rng, 4))
    many = class_spread(*_simulated(rng, 400))
    fits = [
        ClassFit(
            "summer",
            "empty",
            few.runs,
            few.mean_permille,
            few.spread_permille,
            few.mean_se_permille,
        ),
        ClassFit(
            "summer",
            "loaded",
            many.runs,
            many.mean_permille,
            many.spread_permille,
            many.mean_se_permille,
        ),
    ]
    summer = calibrations_from(fits, config, "t")["summer"]
    # the prior is the predictive distribution: the spread and the mean's error together
    assert summer.empty.std == pytest.approx(max(few.predictive_std_permille, 0.05))
    assert few.mean_se_permille > 0.1 and few.predictive_std_permille > few.spread_permille
    assert summer.loaded.std == pytest.approx(many.predictive_std_permille)
    assert many.predictive_std_permille / many.spread_permille < 1.01


def test_on_the_synthetic_yard_the_fit_matches_the_realised_truth() -> None:
    """The yard's own identification: each class's mean and spread against those of the cuts'
    true f_eq, and each cut's predicted identification noise against its actual error."""
    from hump_predictor.calibration import coasting
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.physics.inputs import Loading
    from hump_predictor.synthetic.days import synth_days

    config = PredictorConfig.from_parameters(defaults())
    made = synth_days(
        days=2,
        seasons=["summer"],
        seed=21,
        duration_s=2 * 3600.0,
        start_s=1_780_000_000.0,
        release_interval_s=45.0,
    )
    runs = coasting.runs_from_events(made.events, config, season="summer")
    fits, estimates = coasting.fit_classes(runs, config)
    assert {f.loading for f in fits} == {"empty", "loaded"}
    truth = {t["cut_id"]: t["resistance_permille"] for t in made.truth}
    by_key = {r.key: r for r in runs}
    sigma = config.update.detector_sigma_mps
    for fit in fits:
        keys = [k for k in estimates if Loading(by_key[k].release.loading).label == fit.loading]
        true = np.array([truth[by_key[k].release.cut_id] for k in keys])
        error = np.array([estimates[k] for k in keys]) - true
        noise = np.array(
            [coasting.identification_noise(by_key[k], estimates[k], config, sigma) for k in keys]
        )
        z = error / noise
        print(
            f"{fit.loading}: mean {fit.mean_permille:.3f} +/- {fit.mean_se_permille:.3f} (true "
            f"{true.mean():.3f}), spread {fit.std_permille:.3f} +/- {fit.std_se_permille:.3f} "
            f"(true {true.std(ddof=1):.3f}, raw {fit.raw_std_permille:.3f}), std of error / "
            f"predicted noise {z.std():.2f}, {fit.runs} runs"
        )
        assert abs(fit.mean_permille - true.mean()) < 0.2
        assert abs(fit.std_permille / true.std(ddof=1) - 1) < 0.25
        assert fit.raw_std_permille > fit.std_permille
        assert 0.75 < z.std() < 1.3  # the noise model is neither too wide nor too narrow


def test_the_class_means_uncertainty_widens_the_envelope() -> None:
    """Fits of the empty class with the same mean and true spread, and a standard error of
    the mean from small (many runs) to large (few runs): the season file's prior is the
    predictive one, and the envelope of an empty cut widens with it at every chainage but the
    retarders'."""
    from hump_predictor.calibration.coasting import ClassFit, calibrations_from
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.physics.inputs import Loading
    from hump_predictor.service.events import Release
    from hump_predictor.service.predictor import Predictor

    base = PredictorConfig.from_parameters(
        {**defaults(), "ensemble.samples": 4000, "decision.advice_policy": "fixed"}
    )
    track = base.yard.tracks[0]
    widths = {}
    for label, mean_se in (("many", 0.02), ("few", 0.4), ("two", 1.0)):
        fit = ClassFit("summer", "empty", 5, MEAN, SPREAD, mean_se)
        (summer,) = calibrations_from([fit], base, label).values()
        assert summer.empty.std == pytest.approx(math.hypot(SPREAD, mean_se))
        config = PredictorConfig.from_parameters(
            {**base.values, **summer.as_parameters()}, base.yard
        )
        cut = Release(1000.0, "E1", 1, 1.2, 24_000.0, 1, Loading.EMPTY, destination_track=track)
        envelope = Predictor(config, 0.0).on_release(cut, 1000.0).envelope
        assert envelope is not None and envelope.calibration_id == f"{label}-summer"
        widths[label] = envelope.speed_mps[2] - envelope.speed_mps[0]
        chainage, names = envelope.chainage_m, list(envelope.chainage_name)
    # at a retarder the exit speed caps the faster samples: its band is not monotone in f_eq's
    retarders = {r.name for r in base.yard.route(track).retarders}
    moving = (chainage > 0.0) & np.array([n not in retarders for n in names])
    assert (widths["few"][moving] > widths["many"][moving]).all()
    assert (widths["two"][moving] > widths["few"][moving]).all()
