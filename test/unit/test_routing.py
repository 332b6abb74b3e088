"""Routes, track fill and the catch-up check of the prediction service (issue 12)."""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import EnsembleRun
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.profile import default_yard
from hump_predictor.physics.yard import BrakingPosition, Yard
from hump_predictor.service.envelope import Status
from hump_predictor.service.events import Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor, _stand_time_s
from hump_predictor.service.routing import Passage, catch_up, plan_cut
from hump_predictor.service.track_fill import FillStatus, TrackFill
from hump_predictor.uncertainty.ensemble import simulate

T0 = 1_800_000_000.0
YARDS = resources.files("hump_predictor.physics") / "yards"
EXITS = {BrakingPosition.MASTER: 3.5, BrakingPosition.GROUP: 3.0, BrakingPosition.TRACK: 2.5}


def make(samples: int = 600, **changes: object) -> Predictor:
    values = {**defaults(), "ensemble.samples": samples, **changes}
    predictor = Predictor(PredictorConfig.from_parameters(values), T0)
    for i in range(30):
        predictor.on_wind(WindSample(T0 + 70 + i, "a", 2.0, 90.0, math.nan), T0 + 70 + i)
    return predictor


def release(seq: int, track: str, t: float = T0 + 100, cut: str | None = None) -> Release:
    return Release(
        t, cut or f"C{seq}", seq, 1.2, 68_000.0, 2, Loading.LOADED, destination_track=track
    )


# -- the catch-up check, on hand-built pairs at constant speed --------------------------------
def _constant_speed(
    yard: Yard, track: str, stamp_s: float, speed_mps: float, length_m: float, n: int = 50
) -> Passage:
    plan = plan_cut(yard.route(track), 300.0, 5.0, EXITS)
    chainage = plan.profile.chainage_m
    time = np.tile(chainage / speed_mps, (n, 1))
    return Passage(stamp_s, plan, time, np.full_like(time, speed_mps), length_m)


@pytest.mark.parametrize(
    ("delay_s", "v1", "v2", "length_m", "throw_s"),
    [(20.0, 4.0, 4.0, 28.0, 1.0), (8.0, 3.0, 5.0, 42.0, 1.5), (30.0, 5.0, 2.0, 14.0, 0.0)],
)
def test_gap_at_the_parting_switch_in_closed_form(
    delay_s: float, v1: float, v2: float, length_m: float, throw_s: float
) -> None:
    yard = Yard.from_file(str(YARDS / "default.yaml"))
    first = _constant_speed(yard, "1", T0, v1, length_m)
    second = _constant_speed(yard, "5", T0 + delay_s, v2, 14.0)
    gap, where = catch_up(first, second, yard, throw_s, (0, 2))
    x = yard.route("1").point("switch_1").chainage_m  # tracks 1 and 5 part at switch_1
    assert where == "switch_1"
    expected = delay_s + x / v2 - (x / v1 + length_m / v1) - throw_s
    assert gap == pytest.approx(expected, abs=1e-5)  # percentiles sort in float32


def test_same_track_checks_the_order_of_coupling() -> None:
    yard = Yard.from_file(str(YARDS / "default.yaml"))
    first = _constant_speed(yard, "4", T0, 4.0, 28.0)
    second = _constant_speed(yard, "4", T0 + 15.0, 5.0, 28.0)
    gap, where = catch_up(first, second, yard, 1.0, (0, 2))
    c = first.plan.coupling_chainage_m
    assert where == "4"
    assert gap == pytest.approx(15.0 + c / 5.0 - c / 4.0, abs=1e-5)
    assert catch_up(None, second, yard, 1.0, (0, 2)) == (pytest.approx(math.nan, nan_ok=True), "")


def test_a_first_cut_stopping_on_the_switch_blocks_the_way() -> None:
    yard = Yard.from_file(str(YARDS / "default.yaml"))
    first = _constant_speed(yard, "2", T0, 4.0, 28.0)
    j = first.plan.index("switch_3a1")
    stalled = first.time_s.copy()
    stalled[:10, j:] = np.nan  # 20 % of the samples stop before the parting switch
    speed = np.where(np.isfinite(stalled), first.speed_mps, np.nan)
    blocked = Passage(first.stamp_s, first.plan, stalled, speed, 28.0)
    second = _constant_speed(yard, "1", T0 + 60.0, 4.0, 14.0)
    gap, where = catch_up(blocked, second, yard, 1.0, (0, 2))
    assert where == "switch_3a1" and gap == -math.inf


# -- routes through the service ---------------------------------------------------------------
def test_a_route_envelope_equals_the_single_route_envelope_of_its_sections() -> None:
    path = str(YARDS / "single_route.yaml")
    # retarders that brake exactly to today's fixed exit speeds: no control error
    fixed = {"decision.advice_policy": "fixed", "decision.retarder_control_sigma_mps": [0.0] * 3}
    # and a coupling point known exactly (no spread of the track fill's error)
    exact = {"track.safety_margin_m": 0.0, "track.coupling_sigma_m": 0.0}
    predictor = make(1000, **{"yard.file": path, **exact, **fixed})
    occupancy = Occupancy(T0 + 90, "1", 100.0, 3)  # coupling at 240 + 100 = 340 m
    assert predictor.on_occupancy(occupancy, T0 + 95) is None
    cut = release(1, "1")
    envelope = predictor.on_release(cut, T0 + 100).envelope
    assert envelope is not None
    assert envelope.coupling_chainage_m == 340.0
    cfg = predictor.config
    spec = predictor.spec_for(cut, predictor.wind.estimate(cut.stamp_s))
    # the old single route: retarder_1_entry (index 0) and retarder_2_entry (index 4)
    _, run = simulate(
        default_yard(),
        spec,
        1000,
        (0, 1),
        step_m=cfg.ensemble.step_m,
        speed_caps_mps={0: 3.5, 4: 2.5},
    )
    speed = np.where(run.arrived, run.speed_mps, 0.0)
    np.testing.assert_array_equal(envelope.chainage_m, default_yard().chainage_m)
    np.testing.assert_allclose(
        envelope.speed_mps[1], np.percentile(speed, 50, axis=0), rtol=1e-6, atol=1e-6
    )


def test_an_unknown_or_empty_track_is_refused() -> None:
    predictor = make()
    for track in ("", "99"):
        outcome = predictor.on_release(release(1, track), T0 + 100)
        assert outcome.rejected == "unknown_track"
        assert "destination_track" in outcome.detail
    assert predictor.counters["release_rejected.unknown_track"] == 2


def test_re_routing_a_cut_before_its_parting_switch() -> None:
    predictor = make()
    first = predictor.on_release(release(1, "1"), T0 + 100).envelope
    assert first is not None and first.destination_track == "1"
    # the same cut, a higher sequence, another track: re-routed
    again = predictor.on_release(release(2, "8", t=T0 + 101, cut="C1"), T0 + 101)
    assert again.envelope is not None
    assert again.envelope.destination_track == "8"
    assert again.envelope.stamp_s == first.stamp_s  # the cut's own release
    assert "track_retarder_8" in again.envelope.chainage_name
    assert predictor.counters["reroutes"] == 1
    assert predictor.fill.estimate("1", T0 + 10_000).pending_cuts == 0
    assert predictor.fill.estimate("8", T0 + 101).pending_cuts == 1
    # the same track again, or a sequence already seen: a duplicate
    assert predictor.on_release(release(3, "8", cut="C1"), T0 + 102).rejected == "duplicate"
    assert predictor.on_release(release(2, "3", cut="C1"), T0 + 102).rejected == "duplicate"


def test_a_re_route_after_the_parting_switch_is_too_late() -> None:
    predictor = make()
    first = predictor.on_release(release(1, "1"), T0 + 100).envelope
    assert first is not None
    passed = first.time_s[1, first.chainage_name.index("switch_1")]
    late = T0 + 100 + passed + 1.0
    outcome = predictor.on_release(release(2, "8", t=late, cut="C1"), late)
    assert outcome.rejected == "reroute_too_late"
    assert "switch_1" in outcome.detail


def test_occupancy_replaces_the_estimate_and_coupled_cuts_shrink_it() -> None:
    # the fixed exit speeds, so that the cut is predicted to reach its far coupling point
    # (the default advice protects the coupling there: most of the ensemble stops short)
    predictor = make(
        **{
            "track.safety_margin_m": 5.0,
            "track.wagon_length_m": 14.0,
            "decision.advice_policy": "fixed",
        }
    )
    assert predictor.on_occupancy(Occupancy(T0 + 90, "3", 500.0, 10), T0 + 95) is None
    route = predictor.config.yard.route("3")
    first = predictor.on_release(release(1, "3"), T0 + 100).envelope
    assert first is not None
    assert first.coupling_chainage_m == pytest.approx(route.clearance_m + 500.0 - 5.0)
    coupled_s = first.stamp_s + first.time_s[1, -1]
    before = predictor.fill.estimate("3", coupled_s - 1.0)
    after = predictor.fill.estimate("3", coupled_s + 1.0)
    assert before.free_length_m == 500.0 and before.pending_cuts == 1
    assert after.free_length_m == 500.0 - 28.0 and after.pending_cuts == 0
    # a cut released while the first is still on its way couples behind it
    second = predictor.on_release(release(2, "3", t=T0 + 120), T0 + 120).envelope
    assert second is not None
    assert second.coupling_chainage_m == pytest.approx(route.clearance_m + 500.0 - 28.0 - 5.0)
    # the next report replaces the estimate
    predictor.on_occupancy(Occupancy(coupled_s + 5.0, "3", 450.0, 12), coupled_s + 5.0)
    assert predictor.fill.estimate("3", coupled_s + 6.0).free_length_m <= 450.0


def test_unknown_and_stale_fill_are_flagged_with_the_documented_default() -> None:
    predictor = make(**{"track.unknown_free_share": 0.5, "track.stale_after_s": 60.0})
    route = predictor.config.yard.route("6")
    unknown = predictor.on_release(release(1, "6"), T0 + 100).envelope
    assert unknown is not None
    assert unknown.status & Status.TRACK_FILL_UNKNOWN
    usable = route.length_m - route.clearance_m
    assert unknown.coupling_chainage_m == pytest.approx(
        route.clearance_m + 0.5 * usable - predictor.config.track.safety_margin_m
    )
    predictor.on_occupancy(Occupancy(T0 + 100, "6", 300.0, 20), T0 + 100)
    fresh = predictor.on_release(release(2, "6", t=T0 + 130), T0 + 130).envelope
    assert fresh is not None and not fresh.status & (
        Status.TRACK_FILL_STALE | Status.TRACK_FILL_UNKNOWN
    )
    stale = predictor.on_release(release(3, "6", t=T0 + 200), T0 + 200).envelope
    assert stale is not None and stale.status & Status.TRACK_FILL_STALE
    tracks = {d.name: d for d in predictor.diagnostics(T0 + 200)}["tracks"]
    assert tracks.level == "WARN" and tracks.values["6.status"] == "stale"


@pytest.mark.parametrize(
    ("report", "reason"),
    [
        (Occupancy(T0 + 90, "9", 100.0, 1), "unknown_track"),
        (Occupancy(T0 + 90, "2", -1.0, 1), "bad_free_length"),
        (Occupancy(T0 + 90, "2", 5000.0, 1), "bad_free_length"),
        (Occupancy(T0 + 90, "2", math.nan, 1), "non_finite"),
        (Occupancy(T0 + 900, "2", 100.0, 1), "future_stamp"),
    ],
)
def test_a_bad_occupancy_report_is_refused_and_counted(report: Occupancy, reason: str) -> None:
    predictor = make()
    assert predictor.on_occupancy(report, T0 + 95) == reason
    assert predictor.counters[f"occupancy_rejected.{reason}"] == 1
    assert predictor.fill.estimate("2", T0 + 95).status is FillStatus.UNKNOWN


def test_a_track_without_reports_keeps_a_bounded_estimate() -> None:
    from hump_predictor.service.track_fill import MAX_ARRIVALS

    fill = TrackFill({"1": 800.0}, 0.5, 900.0)
    for i in range(MAX_ARRIVALS + 100):
        fill.expect("1", f"C{i}", 1.0, T0 + i)
    estimate = fill.estimate("1", T0 + 10_000)
    # every cut stands by then, folded or not: 400 m assumed free less 612 m of cuts
    assert estimate.free_length_m == 0.0 and estimate.pending_cuts == 0
    assert fill.estimate("1", T0 + MAX_ARRIVALS + 50.5).free_length_m == 0.0
    early = fill.estimate("1", T0 + 100.5)
    assert early.free_length_m == pytest.approx(400.0 - 101.0)


def test_a_report_shows_a_cut_only_once_it_stands_in_nearly_every_sample() -> None:
    """A cut predicted to couple (P50) at 100 s but to stand in 95 % of its samples only by
    400 s (it may creep to a stop short of its coupling point) stays expected after a report
    at 200 s, which need not show it: its length comes off that report's free length.  After
    a report at 500 s it is in the report; a coupling reading confirms it at once."""
    fill = TrackFill({"1": 800.0}, 0.5, 900.0)
    fill.expect("1", "C1", 40.0, T0 + 100.0, stand_by_s=T0 + 400.0)
    fill.on_occupancy(Occupancy(T0 + 200.0, "1", 300.0, 10))
    assert fill.estimate("1", T0 + 250.0).free_length_m == pytest.approx(260.0)
    fill.on_occupancy(Occupancy(T0 + 500.0, "1", 260.0, 12))
    assert fill.estimate("1", T0 + 550.0).free_length_m == pytest.approx(260.0)
    fill.expect("1", "C2", 20.0, T0 + 600.0, stand_by_s=T0 + 900.0)
    fill.confirm("C2", T0 + 610.0)
    fill.on_occupancy(Occupancy(T0 + 620.0, "1", 240.0, 13))
    assert fill.estimate("1", T0 + 630.0).free_length_m == pytest.approx(240.0)
    # without a stand time the P50 coupling time decides, as before
    fill.expect("1", "C3", 20.0, T0 + 700.0)
    fill.on_occupancy(Occupancy(T0 + 710.0, "1", 220.0, 14))
    assert fill.estimate("1", T0 + 720.0).free_length_m == pytest.approx(220.0)


def test_the_stand_time_of_an_ensemble_counts_the_creep_of_cuts_stopping_short() -> None:
    """Samples that couple stand at their coupling time; one that stops 20 m beyond its last
    report point, passed at 0.5 m/s at 100 s, stands 80 s later (uniform deceleration)."""
    chainage = np.array([0.0, 100.0, 200.0])
    speed = np.array([[3.0, 2.0, 1.0]] * 19 + [[3.0, 0.5, np.nan]])
    times = np.array([[0.0, 40.0, 90.0]] * 19 + [[0.0, 100.0, np.nan]])
    run = EnsembleRun(
        chainage_m=chainage,
        speed_mps=speed,
        time_s=times,
        arrived=np.isfinite(speed),
        stop_chainage_m=np.array([np.nan] * 19 + [120.0]),
        mass_kg=np.full(20, 30_000.0),
    )
    stand = _stand_time_s(run)
    assert 90.0 < stand < 180.0  # P95 of 19 at 90 s and one at 180 s
    assert np.percentile(np.r_[np.full(19, 90.0), 180.0], 95.0) == pytest.approx(stand)


def test_a_report_fuller_by_a_cut_shows_it_before_its_stand_time() -> None:
    """C1 (40 m) may still creep at a report 15 m fuller than the estimate without it: less
    than half its length, so the report does not show it and C1 still counts.  A later
    report 105 m fuller shows C1 standing 60 m short (its length, then its gap up to its
    samples' largest): C1 is in it, once, and the next cut couples on no gap of it; C2, on
    its way, is not in it."""
    fill = TrackFill({"1": 800.0}, 0.5, 900.0)
    fill.on_occupancy(Occupancy(T0, "1", 300.0, 10))
    fill.expect("1", "C1", 40.0, T0 + 100.0, stand_by_s=T0 + 400.0)
    fill.on_occupancy(Occupancy(T0 + 200.0, "1", 285.0, 10))
    assert fill.estimate("1", T0 + 210.0).free_length_m == pytest.approx(245.0)
    fill.set_shortfall("C1", np.array([-60.0, -50.0, 0.0]))
    fill.expect("1", "C2", 20.0, T0 + 300.0, stand_by_s=T0 + 320.0)
    assert fill.shortfall_ahead_m("1", "C2") is not None
    fill.on_occupancy(Occupancy(T0 + 250.0, "1", 180.0, 12))
    assert fill.estimate("1", T0 + 260.0).free_length_m == pytest.approx(180.0)
    assert fill.estimate("1", T0 + 310.0).free_length_m == pytest.approx(160.0)
    assert fill.shortfall_ahead_m("1", "C2") is None and fill.cut_ahead("1", "C2") is None


def test_a_gap_closes_trim_after_s_after_the_cut_stood() -> None:
    """C1 stands at 100 s, 80 m short in some samples: a cut due to couple before 400 s
    (trim_after_s 300 s later) couples on its rear there, one due after finds the gap closed.
    C2, coupled on C1's rear at 200 s, moves with C1: its gap closes at 400 s too, not 500 s.
    Without a trimmer (the default) the gap stays."""
    short = np.array([-80.0, 0.0])
    fill = TrackFill({"1": 800.0}, 0.5, 900.0, trim_after_s=300.0)
    fill.expect("1", "C1", 40.0, T0 + 100.0, shortfall_m=short)
    assert fill.shortfall_ahead_m("1", "C2", T0 + 350.0) is short
    assert fill.shortfall_ahead_m("1", "C2", T0 + 450.0) is None
    fill.expect("1", "C2", 20.0, T0 + 200.0, shortfall_m=short)
    assert fill.cut_ahead("1", "C3") == "C2"
    assert fill.shortfall_ahead_m("1", "C3", T0 + 380.0) is short
    assert fill.shortfall_ahead_m("1", "C3", T0 + 420.0) is None
    never = TrackFill({"1": 800.0}, 0.5, 900.0)
    never.expect("1", "C1", 40.0, T0 + 100.0, shortfall_m=short)
    assert never.shortfall_ahead_m("1", "C2", T0 + 86_400.0) is short


def test_trim_after_s_reaches_the_track_fill() -> None:
    predictor = make(**{"track.trim_after_s": 120.0})
    assert predictor.fill.trim_after_s == 120.0
    predictor.reconfigure(
        PredictorConfig.from_parameters({**defaults(), "track.trim_after_s": 60.0})
    )
    assert predictor.fill.trim_after_s == 60.0


@pytest.mark.parametrize(
    ("free_m", "closed_below_m", "contradicts"),
    [(20.0, 0.0, True), (100.0, 60.0, False), (100.0, 150.0, True), (40.0, 60.0, True)],
)
def test_a_release_to_a_track_without_room_for_it_says_the_track_was_pulled_out(
    free_m: float, closed_below_m: float, contradicts: bool
) -> None:
    """A 2-wagon cut (28 m) sent to a track the node has as ``free_m`` free: the yard sends
    cuts only where they fit and closes a track below ``track.closed_below_m``, so an
    estimate below either is out of date.  The envelope says TRACK_FILL_STALE and half the
    samples couple on the emptied track (its usable length free), with the coupling error's
    spread; a consistent estimate keeps every sample about the planned point."""
    predictor = make(**{"track.closed_below_m": closed_below_m, "track.coupling_sigma_m": 5.0})
    assert predictor.on_occupancy(Occupancy(T0 + 90, "3", free_m, 30), T0 + 95) is None
    route = predictor.config.yard.route("3")
    margin_m = predictor.config.track.safety_margin_m
    envelope = predictor.on_release(release(1, "3"), T0 + 100).envelope
    assert envelope is not None
    assert bool(envelope.status & Status.TRACK_FILL_STALE) is contradicts
    plan, _, emptied_m = predictor._plan("3", T0 + 100, 28.0)
    offsets, chain_m = predictor._coupling_offsets(plan, 4000, (1, 2), "C9", emptied_m=emptied_m)
    far = offsets > 60.0
    if contradicts:
        usable_m = route.length_m - route.clearance_m
        assert emptied_m == pytest.approx(route.coupling_chainage_m(usable_m - 28.0, margin_m))
        assert np.mean(far) == pytest.approx(0.5, abs=0.03)
        spread = offsets[far] - (emptied_m - plan.coupling_chainage_m)
        assert np.std(spread) == pytest.approx(5.0, rel=0.1)
    else:
        assert emptied_m is None and not far.any()
    assert not chain_m[far].any()  # on the emptied track no sample couples on C1's rear


def test_a_report_that_leaves_a_cut_on_its_way_no_room_makes_its_update_stale() -> None:
    """A report after the release that leaves no room for the cut: its updated envelope
    says TRACK_FILL_STALE, and half its samples couple on the emptied track."""
    predictor = make()
    predictor.on_occupancy(Occupancy(T0 + 90, "3", 400.0, 10), T0 + 95)
    first = predictor.on_release(release(1, "3"), T0 + 100).envelope
    assert first is not None and not first.status & Status.TRACK_FILL_STALE
    assert predictor._emptied_after(release(1, "3"), T0 + 110) is None
    predictor.on_occupancy(Occupancy(T0 + 110, "3", 10.0, 40), T0 + 110)
    assert predictor._emptied_after(release(1, "3"), T0 + 111) is not None
    assert predictor._emptied_after(release(2, "3"), T0 + 111) is None  # not on its way


def test_a_cut_on_its_way_does_not_find_itself_on_its_track() -> None:
    """Past its P50 time the estimate counts a cut as standing; a later reading of it still
    asks where it couples: the free length it finds does not count its own 40 m (nor, so,
    contradict its release), while the track's estimate does."""
    fill = TrackFill({"1": 800.0}, 0.5, 900.0)
    fill.on_occupancy(Occupancy(T0, "1", 60.0, 10))
    fill.expect("1", "C1", 40.0, T0 + 100.0)
    assert fill.free_ahead_m("1", "C1") == pytest.approx(60.0)
    assert fill.estimate("1", T0 + 150.0).free_length_m == pytest.approx(20.0)
    assert fill.free_ahead_m("1", "C1") == pytest.approx(60.0)
    fill.expect("1", "C2", 14.0, T0 + 200.0)
    assert fill.ahead_m("1", "C2", T0 + 150.0) == 0.0  # C1 stands by then
    assert fill.ahead_m("1", "C2", T0 + 50.0) == pytest.approx(40.0)
    assert fill.ahead_m("1", "C3", T0 + 50.0) is None


def test_a_contradicted_estimate_changes_the_windows_not_the_band() -> None:
    """The same release and report (40 m free), once consistent and once contradicted
    (``track.closed_below_m`` 30 and 60 m), at the fixed exit speeds (so that the speeds do not
    follow the windows): the published speeds and times are the estimate's, identical; the
    last retarder's window, which must hold on the emptied track too, is not."""
    envelopes = []
    for closed_below_m in (30.0, 60.0):
        predictor = make(
            **{"track.closed_below_m": closed_below_m, "decision.advice_policy": "fixed"}
        )
        predictor.on_occupancy(Occupancy(T0 + 90, "3", 40.0, 30), T0 + 95)
        envelope = predictor.on_release(release(1, "3"), T0 + 100).envelope
        assert envelope is not None
        envelopes.append(envelope)
    consistent, contradicted = envelopes
    assert contradicted.status & Status.TRACK_FILL_STALE
    assert not consistent.status & Status.TRACK_FILL_STALE
    np.testing.assert_array_equal(consistent.speed_mps, contradicted.speed_mps)
    np.testing.assert_array_equal(consistent.time_s, contradicted.time_s)
    assert consistent.advice.low_mps[-1] < consistent.advice.high_mps[-1]  # a window
    assert np.isnan(contradicted.advice.low_mps[-1])  # none that holds on the emptied track
    assert contradicted.status & Status.NO_FEASIBLE_EXIT_SPEED


def test_the_chain_frame_is_the_cut_aheads_coupling_point_less_its_length() -> None:
    """C2 couples where C1's shortfall is measured from less C1's length: C1's coupling
    point as expected, then as a re-planned update sets it; NaN with no cut ahead or no
    point recorded."""
    fill = TrackFill({"1": 800.0}, 0.5, 900.0)
    assert math.isnan(fill.chain_frame_m("1", "C2"))
    fill.expect("1", "C1", 40.0, T0 + 100.0, shortfall_m=np.array([-30.0]), coupling_m=700.0)
    fill.expect("1", "C2", 20.0, T0 + 200.0)
    assert fill.chain_frame_m("1", "C2") == pytest.approx(660.0)
    fill.set_shortfall("C1", np.array([-10.0]), coupling_m=650.0)
    assert fill.chain_frame_m("1", "C2") == pytest.approx(610.0)
    fill.set_shortfall("C1", np.array([-5.0]))  # no point given: it stays
    assert fill.chain_frame_m("1", "C2") == pytest.approx(610.0)
    fill.expect("1", "C3", 20.0, T0 + 300.0)  # after C2, which recorded no point
    assert math.isnan(fill.chain_frame_m("1", "C3"))


def test_cuts_reach_a_track_in_release_order_whatever_their_predicted_times() -> None:
    """C1, released first, creeps (P50 coupling at 900 s); C2, released 40 s after it, is
    predicted to couple at 200 s.  C2 cannot pass C1 on the way: it couples on C1's rear
    (where C1 may stop short), and finds C1's 40 m off the report's free length; C1 couples
    on nothing expected and does not lose C2's 20 m.  A cut released later still couples
    on C2."""
    fill = TrackFill({"1": 800.0}, 0.5, 900.0)
    fill.on_occupancy(Occupancy(T0, "1", 300.0, 10))
    short = np.array([-50.0, 0.0])
    fill.expect(
        "1", "C1", 40.0, T0 + 900.0, shortfall_m=short, coupling_m=500.0, released_s=T0 + 10.0
    )
    fill.expect("1", "C2", 20.0, T0 + 200.0, released_s=T0 + 50.0)
    assert fill.cut_ahead("1", "C2") == "C1" and fill.cut_ahead("1", "C1") is None
    assert fill.shortfall_ahead_m("1", "C2") is short
    assert fill.chain_frame_m("1", "C2") == pytest.approx(460.0)
    assert fill.free_ahead_m("1", "C1") == pytest.approx(300.0)
    assert fill.free_ahead_m("1", "C2") == pytest.approx(260.0)
    assert fill.ahead_m("1", "C2", T0 + 300.0) == pytest.approx(40.0)  # C1 still on its way
    assert fill.ahead_m("1", "C1", T0 + 300.0) == 0.0
    assert fill.cut_ahead("1", "C3") == "C2"
    # a re-routed cut keeps its place: expected again with its own release stamp
    fill.expect("1", "C1", 40.0, T0 + 900.0, released_s=T0 + 10.0)
    assert fill.cut_ahead("1", "C2") == "C1" and fill.cut_ahead("1", "C3") == "C2"


def test_a_release_received_late_still_reaches_its_track_first() -> None:
    """C1 was released 20 s before C2 to the same track, but its message came after C2's:
    on the track C1 is ahead of C2 all the same.  C2 couples on C1's rear and finds C1's
    length off the report's free length; C1 finds the whole of it."""
    predictor = make()
    assert predictor.on_occupancy(Occupancy(T0 + 90, "3", 600.0, 4), T0 + 95) is None
    assert predictor.on_release(release(2, "3", T0 + 120, "C2"), T0 + 120.5).envelope
    assert predictor.on_release(release(1, "3", T0 + 100, "C1"), T0 + 121).envelope
    fill = predictor.fill
    assert fill.cut_ahead("3", "C2") == "C1" and fill.cut_ahead("3", "C1") is None
    length_m = release(1, "3").wagon_count * predictor._config.track.wagon_length_m
    assert fill.free_ahead_m("3", "C1") == pytest.approx(600.0)
    assert fill.free_ahead_m("3", "C2") == pytest.approx(600.0 - length_m)
