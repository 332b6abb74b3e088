"""Calibration from coasting runs with a blind validation, against a known truth, on the
default yard's route tree."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.calibration import coasting
from hump_predictor.checks import read_yaml
from hump_predictor.params.config import DEFAULT_YARD_FILE, PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.params.season import SeasonCalibration
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import Yard
from hump_predictor.synthetic.days import synth_days
from hump_predictor.synthetic.generator import default_truth
from hump_predictor.uncertainty.distributions import Gamma

START = 1_780_000_000.0
PLANTED_TRACK = "3"
PLANTED_PERMILLE = 1.0  # switch and curve resistance the survey of track 3's own part misses
LAST_SWITCH = {
    "1": "switch_3a1",
    "2": "switch_3a1",
    "3": "switch_3a2",
    "4": "switch_3a2",
    "5": "switch_3b1",
    "6": "switch_3b1",
    "7": "switch_3b2",
    "8": "switch_3b2",
}


def _calibrate(config: PredictorConfig, events):
    runs = coasting.runs_from_events(events, config, season="summer")
    split = coasting.split_runs(runs, "day", 0.5, seed=3)
    calib = [r for r in runs if r.key in set(split.calibration_ids)]
    valid = [r for r in runs if r.key in set(split.validation_ids)]
    return runs, split, calib, valid


#: The synthetic yard's retarders release every cut at exactly their exit speed (the
#: generator has no control error), so the node is told the same: with the default control
#: error (0.2/0.15/0.1 m/s) every band behind a retarder is too wide for this truth.
EXACT_RETARDERS = {"decision.retarder_control_sigma_mps": [0.0, 0.0, 0.0]}


@pytest.fixture(scope="module")
def days():
    config = PredictorConfig.from_parameters(
        {**defaults(), "ensemble.samples": 2000, **EXACT_RETARDERS}
    )
    made = synth_days(
        days=3,
        seasons=["summer"],
        seed=20,
        duration_s=2 * 3600.0,
        start_s=START,
        release_interval_s=45.0,
        config=config,
    )
    runs, split, calib, valid = _calibrate(config, made.events)
    fits, _estimates = coasting.fit_classes(calib, config)
    calibrations = coasting.calibrations_from(fits, config, "test")
    scored = coasting.validate(valid, config, calibrations, made.events)
    return config, made, runs, split, calib, valid, fits, calibrations, scored


def _planted_yard() -> Yard:
    """The default yard with more switch and curve resistance on track 3's own sections
    (after its last switch) than its survey says."""
    data = read_yaml("yard", DEFAULT_YARD_FILE)
    assert isinstance(data, dict)
    for section in data["yard"]["sections"]:
        if section["name"] in (f"entry_{PLANTED_TRACK}", f"track_{PLANTED_TRACK}"):
            extra = section.get("extra_resistance_permille", 0.0)
            section["extra_resistance_permille"] = extra + PLANTED_PERMILLE
    return Yard.from_mapping(data["yard"])


def test_split_is_by_day_seeded_disjoint_and_complete(days) -> None:
    _, _, runs, split, calib, valid, *_ = days
    assert set(split.calibration_ids).isdisjoint(split.validation_ids)
    assert len(split.calibration_ids) + len(split.validation_ids) == len(runs)
    assert {r.day for r in calib}.isdisjoint({r.day for r in valid})
    again = coasting.split_runs(runs, "day", 0.5, seed=3)
    assert again == split
    by_run = coasting.split_runs(runs, "run", 0.5, seed=3)
    assert abs(len(by_run.calibration_ids) - len(runs) / 2) <= 1


def test_runs_follow_re_routes_to_their_destination_track(days) -> None:
    config, made, runs, *_ = days
    truth = {t["cut_id"]: t for t in made.truth}
    assert len(runs) == len(truth)  # a re-route is not a run of its own
    assert not coasting.unrouted(runs, config)
    rerouted = [r for r in runs if truth[r.release.cut_id]["planned_track"] != r.track]
    assert rerouted
    for run in runs:
        cut = truth[run.release.cut_id]
        assert run.track == cut["destination_track"]
        assert run.release.stamp_s == cut["release_stamp_s"]
        assert {m.detector_id for m in run.measurements} <= set(cut["speed_mps"])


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
    """P5-P95 of each reading (the predicted speed's band widened by the detector's error,
    0.05 m/s in the synthetic yard) against the reading, on days kept blind."""
    *_, scored = days
    inside = float(np.mean([r["inside"] for r in scored.rows]))
    errors = np.array([r["error_mps"] for r in scored.rows])
    print(
        f"{len(errors)} blind readings: bias {errors.mean():+.3f} m/s, "
        f"RMSE {np.sqrt((errors**2).mean()):.3f} m/s, P5-P95 coverage {inside:.4f}"
    )
    for (detector,), m in scored.metrics("detector_id").items():
        print(f"  {detector:15} n={m.count:4d} bias {m.bias_mps:+.3f} coverage {m.coverage:.0%}")
    assert len(errors) > 500
    assert 0.85 <= inside <= 0.95
    classes = set(scored.metrics("loading", "wind_class"))
    assert {("loaded", "calm"), ("empty", "calm")} <= classes


def test_calibration_scores_at_the_fixed_exit_speeds_whatever_the_policy(days) -> None:
    """The recorded days' retarders ran at the fixed exit speeds: the blind scoring runs the
    predictor with decision.advice_policy "fixed" even when the parameters advise."""
    config, made, _, _, _, valid, _, calibrations, scored = days
    assert config.decision.advice_policy == "highest"  # the node's default advises
    assert coasting.CALIBRATION_ADVICE_POLICY == "fixed"
    fixed = PredictorConfig.from_parameters(
        {**config.values, "decision.advice_policy": "fixed"}, config.yard
    )
    again = coasting.validate(valid, fixed, calibrations, made.events)
    assert again.rows == scored.rows


def test_every_blind_reading_has_its_pit_and_crps(days) -> None:
    """PIT and CRPS of each reading against its cut's ensemble, and the per-detector scores
    of the metrics agree with the rows."""
    *_, scored = days
    pit = np.array([r["pit"] for r in scored.rows])
    crps = np.array([r["crps_mps"] for r in scored.rows])
    assert np.isfinite(pit).all() and ((pit > 0) & (pit < 1)).all()
    assert np.isfinite(crps).all() and (crps >= 0).all()
    errors = np.abs([r["error_mps"] for r in scored.rows])
    assert np.mean(crps) < np.mean(errors)  # the ensemble scores better than its P50 alone
    (total,) = scored.metrics("season").values()
    assert total.scored == len(scored.rows)
    assert total.crps_mps == pytest.approx(np.mean(crps))
    assert int(total.pit_counts.sum()) == len(scored.rows)
    master = total.by_detector["master_radar"]
    rows = [r for r in scored.rows if r["detector_id"] == "master_radar"]
    assert master.count == len(rows)
    assert master.coverage == pytest.approx(np.mean([r["inside"] for r in rows]))


def test_validation_metrics_per_route_group_and_per_loading_and_season(days) -> None:
    config, *_, scored = days
    by_group = scored.metrics("route_group")
    assert set(by_group) == {("group_retarder_a",), ("group_retarder_b",)}
    for row in scored.rows:
        behind_a = row["track"] in ("1", "2", "3", "4")
        assert row["route_group"] == ("group_retarder_a" if behind_a else "group_retarder_b")
    by_class = scored.metrics("season", "loading")
    assert {key[0] for key in by_class} == {"summer"}
    for table in (by_group, by_class):
        assert sum(m.count for m in table.values()) == len(scored.rows)
    group_a = [r for r in scored.rows if r["route_group"] == "group_retarder_a"]
    m = by_group[("group_retarder_a",)]
    assert m.count == len(group_a)
    assert m.bias_mps == pytest.approx(np.mean([r["error_mps"] for r in group_a]))
    assert m.coverage == pytest.approx(np.mean([r["inside"] for r in group_a]))
    assert config.yard.tracks  # the metrics' groups are those of the yard's routes


def test_a_true_survey_gives_no_route_warning(days) -> None:
    config, _, _, _, calib, *_ = days
    surveys = coasting.route_surveys(calib, config)
    assert [s.track for s in surveys] == list(config.yard.tracks)
    for s in surveys:
        print(f"track {s.track}: {s.offset_permille:+.3f} +/- {s.offset_se_permille:.3f} permille")
        assert s.split == LAST_SWITCH[s.track]
        assert abs(s.offset_permille) < 0.25
    assert coasting.survey_warnings(surveys) == []


def test_a_survey_error_on_one_route_is_reported_with_its_size() -> None:
    """The truth has 1 permille more extra resistance on track 3's own sections than the
    node's yard file: calibrate names that route, and roughly that size."""
    surveyed = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 500})
    true = PredictorConfig.from_parameters(defaults(), _planted_yard())
    made = synth_days(
        days=2,
        seasons=["summer"],
        seed=31,
        duration_s=3 * 3600.0,
        start_s=START,
        release_interval_s=30.0,
        config=true,
    )
    runs = coasting.runs_from_events(made.events, surveyed, season="summer")
    surveys = {s.track: s for s in coasting.route_surveys(runs, surveyed)}
    for s in surveys.values():
        print(f"track {s.track}: {s.offset_permille:+.3f} +/- {s.offset_se_permille:.3f} permille")
    planted = surveys[PLANTED_TRACK]
    assert planted.significant
    assert abs(planted.offset_permille - PLANTED_PERMILLE) < 0.3
    flagged = [s.track for s in surveys.values() if s.significant]
    assert flagged == [PLANTED_TRACK]
    (warning,) = coasting.survey_warnings(list(surveys.values()))
    assert warning.startswith(f"track {PLANTED_TRACK}: beyond {planted.split}")
    assert f"{planted.offset_permille:+.2f} permille" in warning


def test_champion_challenger(days) -> None:
    config, made, _, _, _, valid, _, _calibrations, scored = days
    bad = {"summer": SeasonCalibration("summer", "bad", Gamma(3.2, 0.6), Gamma(2.4, 0.4))}
    champion = coasting.validate(valid, config, bad, made.events)
    verdict = coasting.compare(champion, scored)
    assert verdict.swap and verdict.challenger_rmse_mps < verdict.champion_rmse_mps
    # decided on the CRPS of the whole ensemble; bias and MAE reported beside it
    assert verdict.challenger_crps_mps < verdict.champion_crps_mps
    assert verdict.reason.startswith("challenger CRPS")
    assert abs(verdict.challenger_bias_mps) < abs(verdict.champion_bias_mps)
    assert verdict.challenger_mae_mps < verdict.champion_mae_mps
    assert not coasting.compare(scored, champion).swap
    assert not coasting.compare(scored, scored).swap  # a tie keeps the calibration in force
