"""The coupling chainage's error (service/coupling.py) and its reach into the envelope."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers.releases import release
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.service.coupling import CouplingError
from hump_predictor.service.events import Measurement, Occupancy
from hump_predictor.service.predictor import Predictor, _shortfall_m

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
    assert error.readings == 0
    prior = error.offsets(20_000, np.random.default_rng(2), -100.0, 100.0)
    assert np.std(prior) == pytest.approx(10.0, rel=0.03) and abs(np.mean(prior)) < 0.3
    for e in (20.0, 24.0, 16.0, 20.0):
        error.add(e)
    error.add(math.nan)  # not a reading
    assert error.readings == 4
    drawn = error.offsets(20_000, np.random.default_rng(2), -100.0, 100.0)
    # half from the prior (4 readings against a prior worth 4), half a reading +- 1 m
    near = np.min(np.abs(drawn[:, None] - np.array([16.0, 20.0, 24.0])), axis=1) < 3.0
    from_prior_near = 0.5 * np.mean(
        np.min(np.abs(prior[:, None] - np.array([16.0, 20.0, 24.0])), axis=1) < 3.0
    )
    assert np.mean(near) == pytest.approx(0.5 + from_prior_near, abs=0.02)


def test_the_window_keeps_the_latest_readings() -> None:
    error = CouplingError(track_config(coupling_prior_readings=0, coupling_error_window=2).track)
    for e in (100.0, 5.0, 7.0):
        error.add(e)
    assert error.readings == 2
    drawn = error.offsets(2000, np.random.default_rng(3), -200.0, 200.0)
    assert np.all(np.abs(drawn - 6.0) < 6.0)  # 5 and 7 (+- 1 m), never the dropped 100
    error.configure(track_config(coupling_prior_readings=0, coupling_error_window=1).track)
    assert error.readings == 1
    drawn = error.offsets(2000, np.random.default_rng(3), -200.0, 200.0)
    assert np.mean(drawn) == pytest.approx(7.0, abs=0.1)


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


def test_offsets_follow_the_readings_skew_not_a_normal_law() -> None:
    """Mostly small errors and a tail of cuts coupling far nearer (a cut stopped short
    ahead): the offsets keep that shape, where a normal law of the same spread would put as
    many samples as far beyond the point."""
    error = CouplingError(track_config(coupling_sigma_m=10.0, coupling_prior_readings=10).track)
    readings = [2.0, -3.0, 1.0, 0.0, -1.0, 3.0, -2.0, 1.5] * 10 + [-60.0, -45.0] * 5
    for e in readings:
        error.add(e)
    drawn = error.offsets(20_000, np.random.default_rng(5), -200.0, 200.0)
    weight = 10 / (10 + len(readings))  # the prior's share
    # the far-nearer tail is there, about as often as in the readings (and the prior)
    assert np.mean(drawn < -40.0) == pytest.approx((1 - weight) * 0.111, abs=0.01)
    # and nothing like it beyond the point: only the prior's own tail reaches +30 m
    assert np.mean(drawn > 30.0) < weight * 0.01 + 0.002
    assert np.mean(drawn > 30.0) < 0.1 * np.mean(drawn < -30.0)
    # a normal law of the readings' spread would have put ~ as many beyond +30 m
    values = np.array(readings)
    normal = values.mean() + values.std() * np.random.default_rng(5).standard_normal(20_000)
    assert np.mean(normal > 30.0) > 0.01


def _updated_coupling(report_free_m: float | None) -> tuple[float, float, float, float]:
    """Release a cut to track 3 on a 400 m free track; optionally a report of
    ``report_free_m`` [m] comes before its track radar reads it.  Returns the release
    envelope's and the updated envelope's coupling chainage [m], and the updated P50 time
    there [s after release] and P95 speed [m/s]."""
    p = Predictor(track_config(), T0)
    assert p.on_occupancy(Occupancy(T0 - 1.0, "3", 400.0, 10), T0 - 1.0) is None
    env = p.on_release(release(1, T0), T0).envelope
    assert env is not None
    radar = env.chainage_name.index("track_radar_3")
    t_radar = T0 + float(env.time_s[1, radar])
    if report_free_m is not None:  # a cut ahead stopped short: the track circuits see it
        assert p.on_occupancy(Occupancy(t_radar - 5.0, "3", report_free_m, 12), t_radar) is None
    m = Measurement(t_radar, "C1", "track_radar_3", float(env.chainage_m[radar]), 4.0)
    outcome = p.on_measurement(m, t_radar)
    assert outcome.rejected is None and outcome.updated is not None
    up = outcome.updated
    return env.chainage_m[-1], up.chainage_m[-1], up.time_s[1, -1], up.speed_mps[2, -1]


def test_an_update_takes_the_coupling_point_the_track_circuits_now_show() -> None:
    """A report between the release and the track radar's reading that shows the track
    120 m fuller moves the updated envelope's coupling point 120 m nearer, where the cut
    couples sooner and at another speed; without it the coupling point stays."""
    released, same, t_same, p95_same = _updated_coupling(None)
    assert same == released
    released, nearer, t_nearer, p95_nearer = _updated_coupling(280.0)
    assert nearer == pytest.approx(released - 120.0)
    assert t_nearer < t_same - 20.0  # 120 m at 1.5-4 m/s
    assert abs(p95_nearer - p95_same) > 0.1


def _follower(keep_shortfall: bool) -> tuple[float, float]:
    """C1 and then C2 to track 3 with 600 m free; returns C1's P(arriving at its coupling
    point) and C2's, with or without what C1's samples say about stopping short."""
    p = Predictor(track_config(), T0)
    assert p.on_occupancy(Occupancy(T0 - 1.0, "3", 600.0, 4), T0 - 1.0) is None
    first = p.on_release(release(1, T0, speed_mps=0.6), T0).envelope
    assert first is not None
    if not keep_shortfall:
        p.fill.set_shortfall("C1", None)
    second = p.on_release(release(2, T0 + 20.0), T0 + 20.0).envelope
    assert second is not None
    return float(first.arrival_probability[-1]), float(second.arrival_probability[-1])


def test_the_next_cut_couples_where_the_cut_ahead_may_stop_short() -> None:
    """Where C1's samples stop short on the track, C2's couple on C1's rear there: C2 is far
    likelier to reach its coupling point than if C1 were sure to couple (0.58 against 0.38)."""
    first, second = _follower(True)
    assert 0.05 < first < 0.95  # C1 stops short on its track in a share of its samples
    _, alone = _follower(False)
    assert second > alone + 0.25 * (1.0 - first) * (1.0 - alone)


def _chain(keep_chain: bool) -> tuple[float, float, float]:
    """C1 (slow), C2 and C3 to track 3 with 600 m free; returns the share of C2's kept
    shortfall samples that stand short of its coupling point, and C2's and C3's P(arriving
    at the coupling point), with or without C2's samples coupled on C1's rear."""
    p = Predictor(track_config(), T0)
    assert p.on_occupancy(Occupancy(T0 - 1.0, "3", 600.0, 4), T0 - 1.0) is None
    assert p.on_release(release(1, T0, speed_mps=0.6), T0).envelope is not None
    second = p.on_release(release(2, T0 + 20.0), T0 + 20.0).envelope
    assert second is not None
    kept = p._ensembles["C2"]
    chain = kept.chain_m if keep_chain else np.zeros_like(kept.chain_m)
    shortfall = _shortfall_m(kept.run, kept.plan, chain)
    p.fill.set_shortfall("C2", shortfall)
    third = p.on_release(release(3, T0 + 40.0), T0 + 40.0).envelope
    assert third is not None
    return (
        float(np.mean(shortfall < 0.0)),
        float(second.arrival_probability[-1]),
        float(third.arrival_probability[-1]),
    )


def test_a_chain_of_cuts_short_of_their_coupling_point_moves_the_next_one() -> None:
    """C2 couples on the rear of C1 where C1 stops short: C2's rear stands short of C2's
    coupling point there too, and C3 couples on it (a chain), so C3 is likelier to reach its
    coupling point than if C2 were known to stand where it was planned to couple."""
    short, second, third = _chain(True)
    short_alone, _, third_alone = _chain(False)
    assert short > short_alone + 0.2  # C2's samples that coupled on C1's rear count
    assert 0.05 < second < 0.95
    assert third > third_alone + 0.1


def test_a_coupling_error_the_chain_drew_already_is_not_kept_twice() -> None:
    """C2's samples couple on C1's rear where C1 may stop short.  C2's coupling reading 100 m
    short of its coupling point is the chain's error while C1 is not known to have coupled:
    not kept, or the samples would draw it twice (the chain's and the kept error's).  Once
    C1's own coupling reading came, it is the fill estimate's error, and kept."""
    kept = []
    for c1_coupled in (False, True):
        p = Predictor(track_config(), T0)
        assert p.on_occupancy(Occupancy(T0 - 1.0, "3", 600.0, 4), T0 - 1.0) is None
        first = p.on_release(release(1, T0, speed_mps=0.6), T0).envelope
        second = p.on_release(release(2, T0 + 20.0), T0 + 20.0).envelope
        assert first is not None and second is not None
        assert p._recent["C2"].behind == "C1"
        if c1_coupled:
            m1 = Measurement(T0 + 200.0, "C1", "coupling_point", first.coupling_chainage_m, 0.5)
            assert p.on_measurement(m1, T0 + 200.0).rejected is None
        at_m = second.coupling_chainage_m - 100.0
        m2 = Measurement(T0 + 220.0, "C2", "coupling_point", at_m, 1.0)
        assert p.on_measurement(m2, T0 + 220.0).rejected is None
        kept.append(p.coupling.readings)
    assert kept == [0, 2]


def _chained_coupling_m(report_free_m: float | None) -> tuple[np.ndarray, np.ndarray]:
    """C1 (slow) and C2 to track 3 with 600 m free, and between their releases, optionally,
    a report of ``report_free_m`` that C1 is not in yet; returns where each of C2's samples
    couples [m] and whether it couples on C1's rear."""
    p = Predictor(track_config(), T0)
    assert p.on_occupancy(Occupancy(T0 - 1.0, "3", 600.0, 4), T0 - 1.0) is None
    assert p.on_release(release(1, T0, speed_mps=0.6), T0).envelope is not None
    if report_free_m is not None:
        assert p.on_occupancy(Occupancy(T0 + 10.0, "3", report_free_m, 5), T0 + 10.0) is None
    assert p.on_release(release(2, T0 + 20.0), T0 + 20.0).envelope is not None
    kept = p._ensembles["C2"]
    chained = kept.chain_m < 0.0
    offsets, _ = p._coupling_offsets(
        kept.plan, kept.chain_m.size, (p._config.ensemble.seed, 2, 7), "C2"
    )
    return kept.plan.coupling_chainage_m + offsets, chained


def test_a_report_between_two_releases_moves_the_next_plan_not_where_the_cut_ahead_stops() -> None:
    """A report 30 m emptier than the estimate, before C1 stands, moves C2's planned coupling
    point 30 m on; where C1 stops short it stays where C1's own samples put it.  So C2's
    samples that couple on C1's rear do so at the same chainages with or without the report
    (C1's shortfall is measured from C1's coupling point, not from C2's plan), and only the
    others move by the report's 30 m."""
    before, chained_before = _chained_coupling_m(None)
    after, chained_after = _chained_coupling_m(630.0)
    # a sample on C1's rear beyond C2's plan counts as chained only with a negative offset
    chained, free = chained_before & chained_after, ~chained_before & ~chained_after
    assert (chained | free).mean() > 0.99
    assert 0.05 < chained.mean() < 0.95
    np.testing.assert_allclose(after[chained], before[chained], atol=1e-6)
    np.testing.assert_allclose(after[free], before[free] + 30.0, atol=1e-6)
