"""The closed loop: a truth whose retarders obey the advice, and the outcome accounting."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.yard import BrakingPosition
from hump_predictor.service.envelope import RetarderAdvice
from hump_predictor.service.events import Measurement, Occupancy
from hump_predictor.service.predictor import Predictor
from hump_predictor.synthetic import closed_loop as cl
from hump_predictor.synthetic.generator import generate_stream
from hump_predictor.synthetic.truth_roll import MIN_EXIT_MPS, retarder_exit_mps

SMALL = {**defaults(), "ensemble.samples": 1000}
CONFIG = PredictorConfig.from_parameters(SMALL)
# retarders that can always brake to their target: the generator's own fixed caps
UNLIMITED = PredictorConfig.from_parameters(
    {
        **SMALL,
        "decision.retarder_min_exit_speed_mps": [0.0, 0.0, 0.0],
        "decision.retarder_energy_capacity_j": [1e8, 1e8, 1e8],
    }
)
DAY = cl.DayPlan(0, "summer", "crosswind", 1, 0)


# -- the truth retarder ------------------------------------------------------------------------


def test_a_retarder_never_accelerates_a_cut() -> None:
    assert retarder_exit_mps(2.0, 3.0, 0.0, 0.5, 1e6, 50_000.0, 0.06) == 2.0
    assert retarder_exit_mps(3.05, 3.0, 0.2, 0.5, 1e6, 50_000.0, 0.06) == 3.05


def test_a_retarder_brings_a_faster_cut_to_its_target_plus_the_error() -> None:
    assert retarder_exit_mps(5.0, 3.0, 0.0, 0.5, 1e6, 50_000.0, 0.06) == 3.0
    assert retarder_exit_mps(5.0, 3.0, -0.25, 0.5, 1e6, 50_000.0, 0.06) == pytest.approx(2.75)


def test_a_target_below_the_minimum_exit_speed_is_raised_to_it() -> None:
    assert retarder_exit_mps(5.0, 0.2, 0.0, 0.8, 1e6, 50_000.0, 0.06) == 0.8
    # and a large negative error never stops the cut in the retarder
    assert retarder_exit_mps(5.0, 0.2, -3.0, 0.8, 1e6, 50_000.0, 0.06) == MIN_EXIT_MPS


def test_a_retarder_removes_at_most_its_energy_capacity() -> None:
    # 1/2 m (1 + kappa) (25 - v^2) = 100 kJ: v = sqrt(25 - 2e5 / 53 000)
    exit_mps = retarder_exit_mps(5.0, 3.0, 0.0, 0.5, 1e5, 50_000.0, 0.06)
    assert exit_mps == pytest.approx(math.sqrt(25.0 - 2e5 / 53_000.0), abs=1e-12)
    removed = 0.5 * 50_000.0 * 1.06 * (5.0**2 - exit_mps**2)
    assert removed == pytest.approx(1e5, rel=1e-12)


# -- the truth roll ----------------------------------------------------------------------------


def test_the_truth_at_fixed_exit_speeds_is_the_generators_own_roll() -> None:
    stream = generate_stream(1.7e9, 1200.0, seed=5, config=UNLIMITED)
    series = cl._anemometer(stream)
    differences = []
    for truth in stream.truth:
        roll = cl._roll(UNLIMITED, series, truth)
        outcome = cl._fixed_cut(UNLIMITED, DAY, roll, np.zeros(8), 0.0)
        assert outcome.coupled == truth.arrived, truth.cut_id
        for name, speed in truth.speed_mps.items():
            mine = roll.speed_mps[roll.names.index(name)]
            assert math.isfinite(mine) == math.isfinite(speed), (truth.cut_id, name)
            if math.isfinite(speed):
                differences.append(abs(mine - speed))
    # the restart at each retarder begins a new grid (and samples the gusty wind at other
    # instants): tiny differences, largest for slow cuts near their coupling point
    assert len(differences) > 200
    assert np.median(differences) < 1e-3
    assert max(differences) < 0.05


def test_every_truth_braking_obeys_its_target_within_the_actuator_error() -> None:
    report = cl.run_closed_loop(CONFIG, cuts=8, seed=2, actuator_scale=1.5)
    sigma = CONFIG.decision.retarder_control_sigma_mps
    checked = 0
    for run in (report.advice, report.fixed):
        for outcome in run:
            for b in outcome.brakings:
                assert b.exit_mps <= b.entry_mps
                aimed = max(b.target_mps, CONFIG.decision.retarder_min_exit_speed_mps[b.position])
                if b.entry_mps > aimed + 5 * 1.5 * sigma[b.position] + 0.5:
                    continue  # may be held up by the energy capacity
                if b.exit_mps < b.entry_mps:  # it braked: to the target within 5 sigma
                    assert abs(b.exit_mps - aimed) <= 5 * 1.5 * sigma[b.position] + 1e-9
                    checked += 1
    assert checked > 5
    fixed = CONFIG.decision.retarder_exit_speeds_mps
    assert all(b.target_mps == fixed[b.position] for o in report.fixed for b in o.brakings)


def test_the_same_actuator_errors_in_both_runs() -> None:
    report = cl.run_closed_loop(CONFIG, cuts=6, seed=4, actuator_scale=1.0)
    sigma = CONFIG.decision.retarder_control_sigma_mps
    for advised, fixed in zip(report.advice, report.fixed, strict=True):
        assert advised.cut_id == fixed.cut_id
        # the first retarder's entry does not depend on any advice: the same cut, the same wind
        a, f = advised.brakings[0], fixed.brakings[0]
        assert a.entry_mps == f.entry_mps
        if a.target_mps == f.target_mps:
            assert a.exit_mps == f.exit_mps
        assert a.position is BrakingPosition.MASTER and sigma[a.position] > 0


def test_a_retarder_takes_the_latest_advice_published_before_the_latency() -> None:
    stream = generate_stream(1.7e9, 60.0, seed=1, config=CONFIG)
    truth = stream.truth[0]
    release = next(r for r in stream.releases if r.cut_id == truth.cut_id)
    predictor = Predictor(CONFIG, stream.start_s)
    for sample in stream.wind:
        if sample.stamp_s <= release.stamp_s:
            predictor.on_wind(sample, sample.stamp_s)
    envelope = predictor.on_release(release, release.stamp_s).envelope
    assert envelope is not None
    roll = cl._roll(CONFIG, cl._anemometer(stream), truth)
    roll.roll()  # at the master retarder
    master = roll.next_retarder
    assert master is not None

    def advising(speed_mps: float):  # the envelope, advising the master retarder
        return replace(
            envelope,
            advice=RetarderAdvice(
                name=(master.name,),
                chainage_m=np.array([master.chainage_m]),
                advice_mps=np.array([speed_mps]),
                low_mps=np.array([speed_mps - 0.5]),
                high_mps=np.array([speed_mps + 0.5]),
                energy_p50_j=np.zeros(1),
                energy_p95_j=np.zeros(1),
            ),
        )

    cut = cl._Cut(0, truth, roll, np.zeros(8), {})
    reach_s = truth.release_stamp_s + float(roll.time_s[roll.names.index(master.name)])
    cut.published = [(reach_s - 5.0, advising(2.1)), (reach_s - 0.2, advising(2.7))]
    cl._steer(CONFIG, cut, reach_s - 0.5, 0.0)
    assert roll.brakings[-1].target_mps == 2.1  # the later one came too late
    assert cut.advised == 1
    assert cl._feasible(advising(2.1), master.name) is True
    assert cl._feasible(envelope, "no_such_retarder") is None


# -- determinism and accounting ----------------------------------------------------------------


def test_the_closed_loop_is_deterministic_for_a_seed() -> None:
    first = cl.summary(cl.run_closed_loop(CONFIG, cuts=5, seed=7))
    again = cl.summary(cl.run_closed_loop(CONFIG, cuts=5, seed=7))
    assert first == again
    assert first["cuts"] == 5 and first["advice"]["cuts"] == 5 and first["fixed"]["cuts"] == 5


def test_days_cycle_seasons_and_winds_and_carry_every_cut() -> None:
    days = cl.day_plans(500, 3)
    assert sum(d.cuts for d in days) == 500
    assert max(d.cuts for d in days) - min(d.cuts for d in days) <= 1
    assert {d.season for d in days} == {"winter", "spring", "summer", "autumn"}
    assert {d.wind for d in days} == set(cl.WIND_REGIMES)
    assert len({(d.season, d.wind) for d in days}) == 12
    assert [d.cuts for d in cl.day_plans(3, 0)] == [3]


def test_fill_classes_split_the_free_share_in_thirds() -> None:
    assert cl.fill_class(0.1) == "nearly_full"
    assert cl.fill_class(0.5) == "half"
    assert cl.fill_class(0.9) == "nearly_empty"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"cuts": 0}, "cuts"), ({"seed": -1}, "seed"), ({"actuator_scale": -1.0}, "actuator_scale")],
)
def test_bad_arguments_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(InputError, match=field):
        cl.run_closed_loop(CONFIG, **kwargs)


def _cut(
    index: int,
    track: str,
    speed: float,
    *,
    fill: str = "half",
    feasible: bool | None = None,
    switch: tuple[float, float] = (30.0, 4.0),
    release_s: float = 0.0,
    coupling_error_m: float = 0.0,
) -> cl.CutOutcome:
    """A hand-built outcome: coupled at ``speed`` (NaN: stopped short)."""
    names = [p.name for p in CONFIG.yard.route(track).switches]
    return cl.CutOutcome(
        cut_id=f"0-C{index}",
        day=0,
        season="summer",
        wind="headwind",
        track=track,
        fill=fill,
        coupled=math.isfinite(speed),
        coupling_speed_mps=speed,
        brakings=(),
        advised=0,
        feasible_at_release=feasible,
        feasible_at_last=feasible,
        feq_std_permille={},
        feq_error_permille={},
        release_stamp_s=release_s,
        switch_s=dict.fromkeys(names, switch[0]),
        switch_mps=dict.fromkeys(names, switch[1]),
        length_m=14.0,
        coupling_error_m=coupling_error_m,
    )


def test_gaps_at_the_parting_switch_of_successive_cuts() -> None:
    throw = CONFIG.decision.switch_throw_time_s
    first = _cut(0, "1", 1.0, switch=(30.0, 4.0))  # clears at 30 + 14 / 4 = 33.5 s
    second = _cut(1, "5", 1.0, switch=(15.0, 4.0), release_s=20.0)  # there at 35 s
    assert CONFIG.yard.parting_switch("1", "5") is not None
    [gap] = cl.switch_gaps_s([first, second], CONFIG.yard, throw)
    assert gap == pytest.approx(35.0 - 33.5 - throw)
    blocked = _cut(0, "1", math.nan, switch=(30.0, math.nan))
    assert cl.switch_gaps_s([blocked, second], CONFIG.yard, throw) == [-math.inf]
    never = _cut(1, "5", math.nan, switch=(math.nan, math.nan), release_s=20.0)
    assert cl.switch_gaps_s([first, never], CONFIG.yard, throw) == [math.inf]
    same_track = _cut(1, "1", 1.0, release_s=20.0)
    assert cl.switch_gaps_s([first, same_track], CONFIG.yard, throw) == []


def test_outcomes_are_counted_from_the_truth() -> None:
    limit = CONFIG.decision.max_coupling_speed_mps
    advised = [
        _cut(0, "1", limit + 0.1, fill="nearly_full", feasible=True),
        _cut(1, "5", limit - 0.5, fill="nearly_full", feasible=True, release_s=20.0),
        _cut(2, "2", math.nan, fill="nearly_empty", feasible=False, release_s=40.0),
        _cut(3, "6", 0.5, fill="half", feasible=True, release_s=60.0),
        # feasible, stopped short: the real coupling point was 150 m beyond the node's
        _cut(4, "3", math.nan, fill="half", feasible=True, coupling_error_m=150.0),
    ]
    fixed = [replace(o, coupling_speed_mps=limit + 1.0, coupled=True) for o in advised]
    report = cl.ClosedLoopReport(advised, fixed, CONFIG, 0, 1.5, 0.5, [DAY])
    figures = cl.summary(report)
    a, f = figures["advice"], figures["fixed"]
    assert a["overspeed_share"] == 0.2 and f["overspeed_share"] == 1.0
    assert a["stop_short_share"] == 0.4 and f["stop_short_share"] == 0.0
    assert a["stop_short_share_feasible_at_last"] == 0.25
    # of the feasible cuts whose coupling point the node had right, none stopped short
    assert a["feasible_at_last_fill_known_cuts"] == 3
    assert a["stop_short_share_feasible_at_last_fill_known"] == 0.0
    assert a["by_fill"]["nearly_empty"]["stop_short_share_infeasible_at_last"] == 1.0
    assert a["by_fill"]["nearly_full"]["overspeed_share"] == 0.5
    assert a["coupling_speed_p50_mps"] == pytest.approx(limit - 0.5, abs=1e-3)
    assert figures["feasible_window"]["all"]["at_last_retarder"] == 0.8
    assert figures["feasible_window"]["nearly_empty"]["at_release"] == 0.0
    targets = figures["targets"]
    assert not targets["overspeed_met"]  # 20 % > the bound + 2 points
    assert targets["overspeed_below_baseline"]
    assert not targets["stop_short_feasible_met"]  # 25 % > 3 %
    assert targets["stop_short_feasible_fill_known_met"]  # 0 of 3
    # every pair of successive cuts parts somewhere: 1 -> 5 -> 2 -> 6 -> 3
    assert a["switch_pairs"] == 4


def test_the_yard_tells_the_track_fill_at_the_start_and_hands_out_events_in_time() -> None:
    day = cl.DayPlan(0, "summer", "headwind", 3, 11)
    stream = cl.day_stream(CONFIG, day, 1.8e9)
    yard = cl.AdvisedYard(CONFIG, day, stream, 3, 0)
    first = []
    while (event := yard.pop(stream.start_s)) is not None:
        first.append(event)
    reports = {e.track: e for e in first if isinstance(e, Occupancy)}
    assert set(reports) == set(CONFIG.yard.tracks)
    for track, report in reports.items():
        true_free = stream.tracks[track][0].free_length_m
        assert true_free - 4.0 < report.free_length_m <= true_free
    assert yard.pop(stream.start_s) is None  # nothing more before its time
    stamps = [stream.start_s]
    readings = 0
    while (event := yard.pop()) is not None:
        stamps.append(event.stamp_s)
        readings += isinstance(event, Measurement)
    assert stamps == sorted(stamps)
    # no service answered: every retarder took the fixed exit speed, and the cuts rolled on
    outcomes = yard.outcomes()
    assert len(outcomes) == 3 and readings >= 3
    fixed = CONFIG.decision.retarder_exit_speeds_mps
    assert all(b.target_mps == fixed[b.position] for o in outcomes for b in o.brakings)
    assert all(o.advised == 0 and o.feasible_at_release is None for o in outcomes)


# -- each run's own tracks ---------------------------------------------------------------------


def _tracks_day() -> tuple[cl.SyntheticStream, cl.YardTracks]:
    stream = cl.day_stream(CONFIG, cl.DayPlan(0, "summer", "crosswind", 4, 5), 1.8e9)
    return stream, cl.YardTracks(stream, CONFIG.yard)


def test_a_cut_couples_on_the_wagons_its_own_run_left_standing() -> None:
    stream, tracks = _tracks_day()
    truth = stream.truth[0]
    track = truth.destination_track
    free0 = stream.tracks[track][0].free_length_m
    series = cl._anemometer(stream)
    outcome = cl._fixed_cut(
        UNLIMITED, DAY, cl._roll(UNLIMITED, series, truth), np.zeros(8), 0.0, tracks
    )
    route = CONFIG.yard.route(track)
    later = truth.release_stamp_s + 3600.0
    if outcome.coupled:  # it stands from the coupling point back: the track is its length fuller
        assert tracks.tracks[track].free_m == pytest.approx(free0 - truth.length_m)
        roll = cl._roll(UNLIMITED, series, replace(truth, cut_id="next"))
        roll.roll()
        assert tracks.couple_at(roll, later) <= free0 - truth.length_m + 1e-9
        assert roll.coupling_chainage_m == pytest.approx(
            route.coupling_chainage_m(free0 - truth.length_m, 0.0)
        )
    else:
        assert tracks.tracks[track].free_m < free0
    # the occupancy report describes that track, as it stood a lag before the report
    report = tracks.report(later, track, 4.0)
    assert report.free_length_m <= tracks.tracks[track].free_m
    assert report.free_length_m % 4.0 == 0.0


def test_a_cut_stopping_short_moves_the_next_coupling_point_in_its_run_only() -> None:
    stream, tracks = _tracks_day()
    truth = stream.truth[0]
    track = truth.destination_track
    route = CONFIG.yard.route(track)
    # a cut that stops 100 m inside the track: the next one meets it there
    roll = cl._roll(UNLIMITED, cl._anemometer(stream), truth)
    roll.roll()
    roll.stop_chainage_m = route.clearance_m + 100.0 + truth.length_m
    roll._done = True
    tracks.stand(roll)
    assert tracks.tracks[track].free_m == pytest.approx(100.0)
    other = cl.YardTracks(stream, CONFIG.yard)  # the other run's tracks are untouched
    assert other.tracks[track].free_m == stream.tracks[track][0].free_length_m
    # one that stops before the clearance point is pushed onto the standing wagons at once
    fresh = cl.YardTracks(stream, CONFIG.yard)
    packed = fresh.tracks[track].packed_m
    blocked = cl._roll(UNLIMITED, cl._anemometer(stream), truth)
    blocked.roll()
    blocked.stop_chainage_m = route.clearance_m - 20.0
    blocked._done = True
    fresh.stand(blocked)
    assert fresh.tracks[track].free_m == pytest.approx(max(packed - truth.length_m, 0.0))


def test_the_service_runs_each_day_with_that_seasons_calibration(monkeypatch) -> None:
    winter = cl.season_config(CONFIG, "winter")
    assert winter.calibration.active_season == "winter"
    assert CONFIG.calibration.active_season == "summer"  # the given config is left alone
    assert cl.season_config(CONFIG, "summer") is CONFIG
    seasons = []
    run_day = cl._advised_day

    def spy(yard: cl.AdvisedYard) -> list:
        outcomes = run_day(yard)
        seasons.extend(e.season for c in yard._cuts.values() for _, e in c.published)
        return outcomes

    monkeypatch.setattr(cl, "_advised_day", spy)
    report = cl.run_closed_loop(CONFIG, cuts=2, seed=3)
    assert report.days[0].season == "winter"
    assert seasons and set(seasons) == {"winter"}  # the envelopes' calibration
