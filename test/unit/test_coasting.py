"""Calibration from coasting runs with a blind validation, against a known truth."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.calibration import coasting
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.params.season import SeasonCalibration
from hump_predictor.physics.inputs import Loading
from hump_predictor.synthetic.generator import default_truth, generate_stream
from hump_predictor.uncertainty.distributions import Gamma

START = 1_780_000_000.0


@pytest.fixture(scope="module")
def days():
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 2000})
    events = []
    for day in range(3):
        events += generate_stream(
            START + day * 86_400.0,
            2 * 3600.0,
            seed=20 + day,
            release_interval_s=45.0,
            season="summer",
        ).events
    runs = coasting.runs_from_events(events, config, season="summer")
    split = coasting.split_runs(runs, "day", 0.5, seed=3)
    calib = [r for r in runs if r.key in set(split.calibration_ids)]
    valid = [r for r in runs if r.key in set(split.validation_ids)]
    fits, _estimates = coasting.fit_classes(calib, config)
    calibrations = coasting.calibrations_from(fits, config, "test")
    scored = coasting.validate(valid, config, calibrations, events)
    return config, events, runs, split, calib, valid, fits, calibrations, scored


def test_split_is_by_day_seeded_disjoint_and_complete(days) -> None:
    _, _, runs, split, calib, valid, *_ = days
    assert set(split.calibration_ids).isdisjoint(split.validation_ids)
    assert len(split.calibration_ids) + len(split.validation_ids) == len(runs)
    assert {r.day for r in calib}.isdisjoint({r.day for r in valid})
    again = coasting.split_runs(runs, "day", 0.5, seed=3)
    assert again == split
    by_run = coasting.split_runs(runs, "run", 0.5, seed=3)
    assert abs(len(by_run.calibration_ids) - len(runs) / 2) <= 1


def test_calibration_recovers_each_class_mean_within_02_permille(days) -> None:
    *_, fits, _, _ = days
    truth = default_truth()
    found = {f.loading: f for f in fits}
    for loading in (Loading.EMPTY, Loading.LOADED):
        true = truth.distribution("summer", loading)
        fit = found[loading.label]
        print(
            f"{loading.label}: fitted {fit.mean_permille:.3f} +/- {fit.std_permille:.3f}, "
            f"truth {true.mean:.3f} +/- {true.std:.3f} permille ({fit.runs} runs)"
        )
        assert abs(fit.mean_permille - true.mean) < 0.2
        assert abs(fit.std_permille - true.std) < 0.15


def test_blind_validation_coverage_is_85_to_95_percent(days) -> None:
    *_, scored = days
    inside = float(np.mean([r["inside"] for r in scored.rows]))
    errors = np.array([r["error_mps"] for r in scored.rows])
    print(
        f"{len(errors)} blind readings: bias {errors.mean():+.3f} m/s, "
        f"RMSE {np.sqrt((errors**2).mean()):.3f} m/s, P5-P95 coverage {inside:.4f}"
    )
    assert len(errors) > 100
    assert 0.85 <= inside <= 0.95
    classes = set(scored.by_class)
    assert {("loaded", "calm"), ("empty", "calm")} <= classes


def test_survey_error_is_flagged_and_a_true_profile_is_not(days) -> None:
    config, _, runs, *_ = days
    clean = coasting.identifiability_warnings(coasting.profile_consistency(runs, config))
    assert clean == []
    gradient = [s.gradient_permille for s in config.profile.sections]
    gradient[4] += 1.0  # the survey is 1 permille off on two late sections
    gradient[5] += 1.0
    wrong = PredictorConfig.from_parameters(
        {**config.values, "profile.section_gradient_permille": gradient}
    )
    warnings = coasting.identifiability_warnings(coasting.profile_consistency(runs, wrong))
    assert warnings and all("gradient (survey) error" in w for w in warnings)


def test_champion_challenger(days) -> None:
    config, events, _, _, _, valid, _, _calibrations, scored = days
    bad = {"summer": SeasonCalibration("summer", "bad", Gamma(3.2, 0.6), Gamma(2.4, 0.4))}
    champion = coasting.validate(valid, config, bad, events)
    verdict = coasting.compare(champion, scored)
    assert verdict.swap and verdict.challenger_rmse_mps < verdict.champion_rmse_mps
    assert not coasting.compare(scored, champion).swap
    assert not coasting.compare(scored, scored).swap  # a tie keeps the calibration in force
