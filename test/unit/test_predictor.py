"""The pure prediction service: wind handling, release accounting, decisions, metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers.releases import release
from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.service import predictor as predictor_module
from hump_predictor.service.envelope import Status, guard
from hump_predictor.service.events import Measurement, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.wind import WindStatus, along_track_mps

T0 = 1_800_000_000.0


def make(**changes: object) -> Predictor:
    values = {**defaults(), "ensemble.samples": 2000, **changes}
    return Predictor(PredictorConfig.from_parameters(values), T0)


def feed_wind(
    p: Predictor,
    speed: float,
    direction: float,
    gust: float = math.nan,
    n: int = 30,
    start: float = T0 + 70,
) -> None:
    for i in range(n):
        assert p.on_wind(WindSample(start + i, "a", speed, direction, gust), start + i) is None


@pytest.mark.parametrize(
    ("direction", "expected"), [(0.0, 5.0), (180.0, -5.0), (90.0, 0.0), (270.0, 0.0), (60.0, 2.5)]
)
def test_projection_onto_a_southbound_track(direction: float, expected: float) -> None:
    assert along_track_mps(5.0, direction, 180.0) == pytest.approx(expected, abs=1e-12)


def test_wind_window_mean_and_gust_spread() -> None:
    p = make()
    feed_wind(p, 6.0, 0.0, gust=12.0)  # from the north onto a southbound track: tailwind
    est = p.wind.estimate(T0 + 100)
    assert est.status is WindStatus.OK and est.samples == 30
    assert est.mean_mps == pytest.approx(6.0)
    assert est.sigma_mps == pytest.approx(0.5 * 6.0)  # gust factor x mean gust excess
    calm = make()
    feed_wind(calm, 0.0, 0.0)
    assert calm.wind.estimate(T0 + 100).sigma_mps == pytest.approx(0.5)  # the floor


def test_wind_rejections_by_reason() -> None:
    p = make()
    t = T0 + 10
    cases = [
        (WindSample(t, "a", math.nan, 0.0), "non_finite"),
        (WindSample(t, "a", -1.0, 0.0), "negative_speed"),
        (WindSample(t, "a", 90.0, 0.0), "implausible_speed"),
        (WindSample(t, "a", 5.0, 0.0, 3.0), "bad_gust"),
        (WindSample(t, "a", 5.0, 1e9), "bad_direction"),
        (WindSample(t + 60, "a", 5.0, 0.0), "future_stamp"),
    ]
    for sample, reason in cases:
        assert p.on_wind(sample, t) == reason
    assert p.on_wind(WindSample(t, "a", 5.0, 0.0), t) is None
    assert p.on_wind(WindSample(t - 1, "a", 5.0, 0.0), t) == "out_of_order"
    assert p.counters["wind_rejected.out_of_order"] == 1
    assert sum(v for k, v in p.counters.items() if k.startswith("wind_rejected")) == len(cases) + 1


def test_stale_and_missing_wind_use_the_wide_fallback_never_calm() -> None:
    p = make()
    missing = p.on_release(release(1, T0 + 100), T0 + 100).envelope
    assert missing.status & Status.WIND_MISSING
    feed_wind(p, 3.0, 0.0, start=T0)
    stale = p.wind.estimate(T0 + 100)
    assert stale.status is WindStatus.STALE and stale.sigma_mps > 5.0
    calm = make()
    feed_wind(calm, 0.0, 90.0)
    measured = calm.on_release(release(1, T0 + 100), T0 + 100).envelope
    spread = missing.speed_mps[2, 4] - missing.speed_mps[0, 4]
    assert spread > 1.3 * (measured.speed_mps[2, 4] - measured.speed_mps[0, 4])


def test_duplicates_gaps_and_out_of_order_are_counted() -> None:
    p = make()
    assert p.on_release(release(1, T0 + 100), T0 + 100).envelope is not None
    assert p.on_release(release(1, T0 + 100, cut_id="OTHER"), T0 + 100).rejected == "duplicate"
    assert p.on_release(release(2, T0 + 100, cut_id="C1"), T0 + 100).rejected == "duplicate"
    assert p.on_release(release(5, T0 + 100), T0 + 100).envelope is not None
    assert p.on_release(release(4, T0 + 100), T0 + 100).envelope is not None
    assert p.counters["release_rejected.duplicate"] == 2
    assert p.counters["sequence_gaps"] == 1 and p.counters["sequence_missing"] == 3
    assert p.counters["sequence_out_of_order"] == 1
    levels = {d.name: d.level for d in p.diagnostics(T0 + 110)}
    assert levels["releases"] == "WARN"


@pytest.mark.parametrize(
    ("field", "value", "reason"),
    [
        ("speed_mps", 0.0, "bad_speed"),
        ("speed_mps", math.inf, "non_finite"),
        ("mass_kg", 68.0, "bad_mass"),
        ("cut_id", "", "bad_cut_id"),
        ("cut_id", "x" * 65, "bad_cut_id"),
        ("cut_id", "bad\nid", "bad_cut_id"),
        ("frontal_area_m2", 0.0, "bad_frontal_area"),
        ("drag_coefficient", 9.0, "bad_drag_coefficient"),
        ("stamp_s", T0 + 1000, "future_stamp"),
        ("stamp_s", math.nan, "non_finite"),
        ("stamp_s", -5.0, "non_finite"),
        ("stamp_s", T0 + 100 - 61, "old_stamp"),
        ("loading", 7, "bad_loading_state"),
    ],
)
def test_bad_releases_are_rejected_by_reason(field: str, value: object, reason: str) -> None:
    p = make()
    outcome = p.on_release(release(1, T0 + 100, **{field: value}), T0 + 100)
    assert outcome.envelope is None and outcome.rejected == reason
    assert p.counters[f"release_rejected.{reason}"] == 1


@pytest.mark.parametrize(
    ("field", "value", "fragments"),
    [
        ("mass_kg", 68.0, ("mass = 68 kg", "[5000, 5e+06] kg", "tonnes given as kg")),
        ("speed_mps", 45.0, ("speed = 45 m/s", "(0, 30] m/s")),
        ("speed_mps", math.nan, ("speed = nan m/s", "finite")),
        ("frontal_area_m2", 0.5, ("frontal_area = 0.5 m^2", "[1, 30] m^2")),
        ("stamp_s", T0 + 1000, ("900.000 s ahead", "release.future_tolerance_s = 5 s")),
        ("stamp_s", T0 + 100 - 61, ("61.000 s old", "release.max_age_s = 60 s")),
        ("loading", 7, ("loading_state = 7", "2 (loaded)")),
        ("cut_id", "x" * 500, ("... (500 characters)", "1-64 printable characters")),
    ],
)
def test_a_rejected_release_says_which_field_which_value_and_the_unit(
    field: str, value: object, fragments: tuple[str, ...]
) -> None:
    outcome = make().on_release(release(1, T0 + 100, **{field: value}), T0 + 100)
    assert outcome.envelope is None
    for fragment in fragments:
        assert fragment in outcome.detail, outcome.detail
    assert len(outcome.detail) < 200  # a huge id is cut short in the log line


def test_a_rejected_measurement_says_which_field_which_value_and_the_unit() -> None:
    p = make()
    assert p.on_release(release(1, T0 + 100), T0 + 100).envelope is not None
    cases = [
        # the longest route of the default yard: track 4 or 5, 1180 m
        (Measurement(T0, "C1", "r", 9e9, 4.0), "chainage = 9e+09 m: expected (0, 1180] m"),
        (Measurement(T0, "C1", "r", 130.0, -1.0), "speed = -1 m/s: expected [0, 30] m/s"),
        (Measurement(T0, "C1", "", 130.0, 4.0), "detector_id = ''"),
        (Measurement(T0, "C9", "r", 130.0, 4.0), "cut_id 'C9': no recent release"),
        (Measurement(T0, "C1", "r", 10.0, 4.0), "chainage = 10 m: expected [50, "),
    ]
    for m, fragment in cases:
        outcome = p.on_measurement(m, T0 + 101)
        assert outcome.rejected and fragment in outcome.detail, outcome.detail


def test_release_age_limit_can_be_switched_off_for_recorded_days() -> None:
    p = make(**{"release.max_age_s": 0.0})
    assert p.on_release(release(1, T0 - 86_400), T0 + 100).envelope is not None
    with pytest.raises(InputError, match="or at least 1 s"):
        make(**{"release.max_age_s": 0.001})


def test_message_conversion_keeps_bad_loading_states_and_stamps_visible() -> None:
    from types import SimpleNamespace as Msg

    from hump_predictor.interface import release_from_msg, stamp_to_s

    assert math.isnan(stamp_to_s(Msg(sec=5, nanosec=1_000_000_000)))
    assert stamp_to_s(Msg(sec=5, nanosec=500_000_000)) == 5.5
    msg = Msg(
        header=Msg(stamp=Msg(sec=1, nanosec=0)),
        cut_id="C1",
        sequence=1,
        speed=1.0,
        mass=60_000.0,
        wagon_count=1,
        loading_state=9,
        frontal_area=math.nan,
        drag_coefficient=math.nan,
        destination_track="3",
    )
    assert release_from_msg(msg).loading == 9
    assert release_from_msg(Msg(**{**vars(msg), "loading_state": 1})).loading is Loading.EMPTY


def test_computation_failure_is_counted_and_nothing_is_published(monkeypatch) -> None:
    p = make()

    def broken(*args, **kwargs):
        raise FloatingPointError("synthetic failure")

    monkeypatch.setattr(predictor_module, "simulate", broken)
    outcome = p.on_release(release(1, T0 + 100), T0 + 100)
    assert outcome.envelope is None and "synthetic failure" in outcome.problems[0]
    assert p.counters["computation_failures"] == 1
    report = {d.name: d for d in p.diagnostics(T0 + 101)}["releases"]
    assert report.level == "ERROR" and "C1" in report.message


def test_guard_failure_is_counted_not_published(monkeypatch) -> None:
    p = make()
    monkeypatch.setattr(predictor_module, "guard", lambda e: ["speed not finite"])
    outcome = p.on_release(release(1, T0 + 100), T0 + 100)
    assert outcome.envelope is None and p.counters["guard_failures"] == 1


def test_guard_finds_each_defect() -> None:
    good = make().on_release(release(1, T0 + 100), T0 + 100).envelope
    assert guard(good) == []
    from dataclasses import replace

    swapped = good.speed_mps.copy()
    swapped[[0, 2]] = swapped[[2, 0]]
    assert "speed percentiles not ordered" in guard(replace(good, speed_mps=swapped))
    nan_speed = good.speed_mps.copy()
    nan_speed[1, 3] = np.nan
    assert "speed not finite" in guard(replace(good, speed_mps=nan_speed))
    times = good.time_s.copy()
    times[:, 5] = times[:, 4] - 1
    assert any("time" in p for p in guard(replace(good, time_s=times)))
    assert any(
        "arrival" in p
        for p in guard(replace(good, arrival_probability=good.arrival_probability + 0.5))
    )
    assert any("outside [0, 30]" in p for p in guard(replace(good, speed_mps=good.speed_mps + 40)))


def test_unknown_loading_is_wider_than_either_known_loading() -> None:
    p = make()
    feed_wind(p, 0.0, 90.0)
    width = {}
    for seq, loading in enumerate((Loading.EMPTY, Loading.LOADED, Loading.UNKNOWN), 1):
        env = p.on_release(
            release(seq, T0 + 100, loading=loading, mass_kg=40_000.0), T0 + 100
        ).envelope
        # at the first retarder's entry: downstream of it, each ensemble's own advice shapes
        # the spread (the retarders adapt to the prior), upstream only the prior does
        j = env.chainage_name.index("master_retarder")
        width[loading] = env.speed_mps[2, j] - env.speed_mps[0, j]
        assert bool(env.status & Status.LOADING_UNKNOWN_PRIOR) == (loading is Loading.UNKNOWN)
    assert width[Loading.UNKNOWN] > max(width[Loading.EMPTY], width[Loading.LOADED])


FIXED = {"decision.advice_policy": "fixed"}  # the retarders brake to the configured speeds


def test_retarder_energy_and_overspeed_probability() -> None:
    p = make(**{"decision.max_coupling_speed_mps": 0.5, **FIXED})
    feed_wind(p, 0.0, 90.0)
    env = p.on_release(release(1, T0 + 100), T0 + 100).envelope
    v_entry = env.speed_mps[1, env.chainage_name.index("master_retarder")]
    v_exit = 3.5  # decision.retarder_exit_speeds_mps, master position
    expected = 0.5 * 68_000 * 1.06 * (v_entry**2 - v_exit**2)
    assert env.retarder_energy_p50_j == pytest.approx(expected, rel=0.03)
    assert env.retarder_energy_p95_j >= env.retarder_energy_p50_j
    assert env.coupling_overspeed_probability > 0.5 and env.status & Status.OVERSPEED_RISK
    strict = make(**{"decision.max_coupling_speed_mps": 9.0, **FIXED})
    env2 = strict.on_release(release(1, T0 + 100), T0 + 100).envelope
    assert env2.coupling_overspeed_probability == 0.0 and not env2.status & Status.OVERSPEED_RISK


def test_retarder_exit_speed_caps_the_downstream_prediction() -> None:
    capped = make(**FIXED).on_release(release(1, T0 + 100), T0 + 100).envelope
    free = (
        make(**{"decision.retarder_exit_speeds_mps": [3.5, 3.0, 15.0], **FIXED})
        .on_release(release(1, T0 + 100), T0 + 100)
        .envelope
    )
    k = capped.chainage_name.index("track_retarder_3")
    # the speed reported at a retarder is its entry speed: the same with or without braking
    np.testing.assert_array_equal(capped.speed_mps[:, k], free.speed_mps[:, k])
    assert capped.speed_mps[2, k] > 2.5  # the faster cuts enter above the 2.5 m/s exit speed
    # ... and couple slower when the track retarder brakes them to it
    assert capped.speed_mps[2, -1] < free.speed_mps[2, -1] - 0.1


def test_catch_up_risk_for_cuts_released_too_close() -> None:
    p = make()
    feed_wind(p, 0.0, 90.0)
    first = p.on_release(release(1, T0 + 100), T0 + 100).envelope
    assert math.isnan(first.catch_up_gap_p05_s)
    # to track 7: the routes part at switch_1
    close = p.on_release(
        release(2, T0 + 101, loading=Loading.EMPTY, mass_kg=24_000.0, destination_track="7"),
        T0 + 101,
    ).envelope
    assert close.catch_up_switch == "switch_1"
    assert close.catch_up_gap_p05_s < 2.0 and close.status & Status.CATCH_UP_RISK
    far = p.on_release(release(3, T0 + 200, destination_track="1"), T0 + 200).envelope
    assert far.catch_up_switch == "switch_1"
    assert far.catch_up_gap_p05_s > 60 and not far.status & Status.CATCH_UP_RISK


def test_stall_flags_for_a_heavy_headwind_on_an_empty_cut() -> None:
    p = make(**{"calibration.summer.empty_resistance_mean_permille": 4.0})
    feed_wind(p, 15.0, 180.0)  # from the south: a 15 m/s headwind
    env = p.on_release(
        release(1, T0 + 100, loading=Loading.EMPTY, mass_kg=22_000.0), T0 + 100
    ).envelope
    assert env.arrival_probability[-1] < 0.95
    assert env.status & Status.STALL_RISK and env.status & Status.LOW_ARRIVAL_PROBABILITY
    assert not env.status & Status.OVERSPEED_RISK  # the two hazards stay separate
    assert env.speed_mps[0, -1] == 0.0  # non-arrivals count as standing still


def test_measurements_are_matched_interpolated_and_scored() -> None:
    p = make()
    env = p.on_release(release(1, T0 + 100), T0 + 100).envelope
    mid = 0.5 * (env.chainage_m[2] + env.chainage_m[3])
    expected_p50 = 0.5 * (env.speed_mps[1, 2] + env.speed_mps[1, 3])
    outcome = p.on_measurement(
        Measurement(T0 + 130, "C1", "radar_1", mid, expected_p50 + 0.1), T0 + 130
    )
    assert outcome.rejected is None
    assert outcome.predicted_mps[1] == pytest.approx(expected_p50)
    assert outcome.error_mps == pytest.approx(0.1)
    dup = p.on_measurement(Measurement(T0 + 131, "C1", "radar_1", mid, 4.0), T0 + 131)
    assert dup.rejected == "duplicate"
    assert p.on_measurement(Measurement(T0, "C9", "r", mid, 4.0), T0).rejected == "unknown_cut"
    assert (
        p.on_measurement(Measurement(T0, "C1", "r2", 10.0, 4.0), T0).rejected == "outside_envelope"
    )
    assert p.on_measurement(Measurement(T0, "C1", "r3", 9e9, 4.0), T0).rejected == "bad_chainage"
    for detector in ("", " ", "d" * 65, "d\x00"):
        assert (
            p.on_measurement(Measurement(T0, "C1", detector, mid, 4.0), T0).rejected
            == "bad_detector_id"
        )
    m = p.metrics[("loaded", "summer")]
    assert m.count == 1 and m.bias_mps == pytest.approx(0.1) and m.rmse_mps == pytest.approx(0.1)


def test_release_diagnostics_go_stale_when_the_topic_is_silent() -> None:
    p = make(**{"release.stale_after_s": 60.0})
    assert {d.name: d.level for d in p.diagnostics(T0 + 30)}["releases"] == "OK"
    assert {d.name: d.level for d in p.diagnostics(T0 + 61)}["releases"] == "STALE"
    p.on_release(release(1, T0 + 100), T0 + 100)
    assert {d.name: d.level for d in p.diagnostics(T0 + 120)}["releases"] == "OK"


def test_reconfigure_takes_effect_from_the_next_release() -> None:
    p = make(**{"calibration.locked": False})
    a = p.on_release(release(1, T0 + 100), T0 + 100).envelope
    p.reconfigure(p.config.updated({"calibration.active_season": "winter"}))
    b = p.on_release(release(2, T0 + 100), T0 + 100).envelope
    assert (a.season, b.season) == ("summer", "winter")
    assert b.calibration_id == "default-winter"


def test_same_seed_and_inputs_give_identical_envelopes() -> None:
    a = make().on_release(release(7, T0 + 100), T0 + 100).envelope
    b = make().on_release(release(7, T0 + 100), T0 + 100).envelope
    np.testing.assert_array_equal(a.speed_mps, b.speed_mps)
    c = make(**{"ensemble.seed": 1}).on_release(release(7, T0 + 100), T0 + 100).envelope
    assert not np.array_equal(a.speed_mps, c.speed_mps)


@pytest.mark.parametrize("share", [0.0, 0.3, 0.5, 0.9, 1.0])
def test_unknown_prior_is_at_least_ten_percent_wider(share: float) -> None:
    from hump_predictor.params.season import unknown_loading_prior
    from hump_predictor.uncertainty.distributions import Gamma

    loaded, empty = Gamma(1.3, 0.4), Gamma(1.9, 0.67)
    prior = unknown_loading_prior(loaded, empty, share)
    assert prior.std >= 1.1 * 0.67 - 1e-12
    assert prior.mean == pytest.approx(share * 1.3 + (1 - share) * 1.9)


def _readvised(factor: float) -> tuple:
    """A cut to track 4 and its envelope updated from its track radar reading ``factor`` times
    the release-time P50 there."""
    p = make()
    feed_wind(p, 0.0, 90.0)
    cut = release(1, T0 + 100, destination_track="4", speed_mps=1.2)
    env = p.on_release(cut, T0 + 100).envelope
    assert env is not None
    j = env.chainage_name.index("track_radar_4")
    stamp = T0 + 100 + float(env.time_s[1, j])
    reading = Measurement(stamp, "C1", "track_radar_4", 335.0, factor * env.speed_mps[1, j])
    outcome = p.on_measurement(reading, stamp)
    assert outcome.rejected is None and outcome.updated is not None, outcome
    return env, outcome.updated


def test_an_update_ahead_of_a_retarder_re_advises_it_and_keeps_the_passed_ones() -> None:
    env, updated = _readvised(0.8)
    assert updated.status & Status.UPDATED_FROM_MEASUREMENT
    before, after = env.advice, updated.advice
    assert after.name == before.name and len(after.name) == 3
    # master and group retarders are behind the track radar: what was published stands
    for key in ("advice_mps", "low_mps", "high_mps", "energy_p50_j", "energy_p95_j"):
        np.testing.assert_array_equal(getattr(after, key)[:2], getattr(before, key)[:2])
    # the slower cut (it rolls worse) needs at least as fast an exit, and is braked less
    assert after.advice_mps[2] >= before.advice_mps[2]
    assert before.energy_p50_j[2] > 0.0
    assert after.energy_p50_j[2] < before.energy_p50_j[2]


def test_a_reading_as_predicted_narrows_the_spread_and_raises_the_overspeed_end() -> None:
    # the reading agrees with the prediction: f_eq is known better, so the upper tail of the
    # coupling speed shrinks and the highest exit speed meeting the overspeed bound rises
    env, updated = _readvised(1.0)
    assert updated.advice.advice_mps[2] > env.advice.advice_mps[2]
    k = env.chainage_name.index("track_retarder_4")
    spread = env.speed_mps[2, k] - env.speed_mps[0, k]
    assert updated.speed_mps[2, k] - updated.speed_mps[0, k] < spread
    # and a slower reading never lowers it
    slower = _readvised(0.8)[1]
    assert slower.advice.advice_mps[2] >= updated.advice.advice_mps[2] - 1e-9
