"""The online rollability update, judged against a synthetic yard's hidden truth."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.envelope import Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.update import (
    MIN_EFFECTIVE_SAMPLES,
    MIN_EFFECTIVE_SHARE,
    systematic_resample,
    tempered_weights,
    update,
    with_detector,
)
from hump_predictor.synthetic.generator import generate_stream

START = 1_800_000_000.0
# The generator's retarders bring a faster cut to the fixed exit speed of its braking position,
# exactly: the predictor is told so (the advice would choose other exit speeds than the truth's).
TRUTH_RETARDERS: dict[str, object] = {
    "decision.advice_policy": "fixed",
    "decision.retarder_control_sigma_mps": [0.0, 0.0, 0.0],
    "decision.retarder_energy_capacity_j": [1e8, 1e8, 1e8],
}


def replay(samples: int = 1500, seed: int = 11, duration_s: float = 2700.0):
    stream = generate_stream(START, duration_s, seed=seed, release_interval_s=40.0)
    values = {**defaults(), "ensemble.samples": samples, **TRUTH_RETARDERS}
    predictor = Predictor(PredictorConfig.from_parameters(values), START)
    first, latest, posteriors = {}, {}, []  # first: the release-time envelope (re-routed)
    for event in stream.events:
        if isinstance(event, WindSample):
            predictor.on_wind(event, event.stamp_s)
        elif isinstance(event, Occupancy):
            predictor.on_occupancy(event, event.stamp_s)
        elif isinstance(event, Release):
            outcome = predictor.on_release(event, event.stamp_s)
            assert outcome.envelope is not None, outcome
            first[event.cut_id] = outcome.envelope
        elif isinstance(event, Measurement):
            outcome = predictor.on_measurement(event, event.stamp_s)
            if outcome.updated is not None:
                latest[event.cut_id] = outcome.updated
                posteriors.append((event.cut_id, outcome.posterior))
    return stream, predictor, first, latest, posteriors


@pytest.fixture(scope="module")
def yard_day():
    return replay()


def test_update_lowers_the_error_at_the_last_chainage(yard_day) -> None:
    stream, predictor, first, latest, _ = yard_day
    before, after = [], []
    for truth in stream.truth:
        true_speed = truth.speed_mps["coupling_point"]
        if not math.isfinite(true_speed) or truth.cut_id not in latest:
            continue
        before.append(abs(first[truth.cut_id].speed_mps[1, -1] - true_speed))
        after.append(abs(latest[truth.cut_id].speed_mps[1, -1] - true_speed))
    print(
        f"MAE at the coupling point: release-time {np.mean(before):.3f} m/s, "
        f"after the update {np.mean(after):.3f} m/s over {len(after)} cuts"
    )
    assert len(after) >= 20
    assert np.mean(after) < 0.8 * np.mean(before)
    assert predictor.counters["updates"] > 0


def test_posterior_narrows_and_moves_towards_the_true_resistance(yard_day) -> None:
    stream, _, _, _, posteriors = yard_day
    truth = {t.cut_id: t.resistance_permille for t in stream.truth}
    by_cut: dict[str, list] = {}
    for cut, post in posteriors:
        assert post.effective_samples > 1
        by_cut.setdefault(cut, []).append(post)
    # each reading's prior is the posterior of the cut's previous one: from the release-time
    # prior (the first reading's) to the last posterior, every reading of the cut counts
    prior_err, post_err, narrowing, z, carried = [], [], [], [], []
    for cut, chain in by_cut.items():
        first, last = chain[0], chain[-1]
        narrowing.append(last.resistance_std_permille / first.prior_std_permille)
        prior_err.append(abs(first.prior_mean_permille - truth[cut]))
        post_err.append(abs(last.resistance_mean_permille - truth[cut]))
        z.append(post_err[-1] / last.resistance_std_permille)
        carried += [
            after.prior_std_permille == pytest.approx(before.resistance_std_permille, 0.2)
            for before, after in itertools.pairwise(chain)
        ]
    # (a re-routed cut starts again from a release-time ensemble on its new route)
    print(f"readings whose prior is the previous posterior: {np.mean(carried):.1%}")
    assert np.mean(carried) > 0.9
    print(
        f"last posterior/release prior spread of f_eq: mean {np.mean(narrowing):.2f}, "
        f"narrower in {np.mean(np.array(narrowing) < 1):.0%} of {len(narrowing)} cuts"
    )
    assert len(narrowing) >= 20
    assert np.mean(narrowing) < 0.7
    assert np.mean(np.array(narrowing) < 1.0) > 0.9
    # the gusty wind explains part of a reading that f_eq would otherwise have to: the posterior
    # moves towards the truth, not onto it
    print(
        f"f_eq error: release prior {np.mean(prior_err):.3f}, last posterior "
        f"{np.mean(post_err):.3f} permille"
    )
    assert np.mean(post_err) < 0.7 * np.mean(prior_err)
    # and it stays honest: its 90 % interval (mean +- 1.645 std) holds the true f_eq
    print(
        f"true f_eq inside the last posterior's 90 % interval: {np.mean(np.array(z) < 1.645):.1%}"
    )
    assert np.mean(np.array(z) < 1.645) > 0.85


def test_updated_envelopes_are_flagged_and_metrics_keep_the_release_prediction(yard_day) -> None:
    _, predictor, first, latest, _ = yard_day
    for cut, env in latest.items():
        assert env.status & Status.UPDATED_FROM_MEASUREMENT
        assert not first[cut].status & Status.UPDATED_FROM_MEASUREMENT
    scored = sum(m.count for m in predictor.metrics.values())
    assert scored == predictor.counters["measurements_scored"]


def test_update_is_reproducible_and_can_be_disabled() -> None:
    a = replay(samples=500, duration_s=300.0)[3]
    b = replay(samples=500, duration_s=300.0)[3]
    assert a.keys() == b.keys() and a
    for cut in a:
        np.testing.assert_array_equal(a[cut].speed_mps, b[cut].speed_mps)
    stream = generate_stream(START, 300.0, seed=11, release_interval_s=40.0)
    off = Predictor(
        PredictorConfig.from_parameters(
            {**defaults(), "ensemble.samples": 500, "update.enabled": False}
        ),
        START,
    )
    for event in stream.events:
        if isinstance(event, Release):
            off.on_release(event, event.stamp_s)
        elif isinstance(event, Measurement):
            assert off.on_measurement(event, event.stamp_s).updated is None


def test_a_reading_in_the_far_tail_tempers_the_update_instead_of_collapsing() -> None:
    """A reading 2 m/s above every sample would leave one sample with all the weight: the
    likelihood is widened until the weights keep MIN_EFFECTIVE_SHARE of the samples (at
    least MIN_EFFECTIVE_SAMPLES)."""
    values = {**defaults(), "ensemble.samples": 1000, **TRUTH_RETARDERS}
    predictor = Predictor(PredictorConfig.from_parameters(values), START)
    for i in range(30):
        predictor.on_wind(WindSample(START + 70 + i, "a", 2.0, 90.0, math.nan), START + 70 + i)
    release = Release(
        START + 100, "C1", 1, 1.0, 68_000.0, 1, Loading.LOADED, destination_track="3"
    )
    envelope = predictor.on_release(release, START + 100).envelope
    assert envelope is not None
    k = list(envelope.chainage_name).index("switch_1")
    fast = envelope.speed_mps[2, k] + 2.0  # far above the P95
    stamp = START + 100 + envelope.time_s[1, k]
    outcome = predictor.on_measurement(
        Measurement(stamp, "C1", "det", envelope.chainage_m[k], fast), stamp
    )
    post = outcome.posterior
    assert post is not None and outcome.updated is not None
    sigma = math.hypot(0.05, values["update.model_sigma_mps"])  # type: ignore[arg-type]
    assert post.likelihood_sigma_mps > 1.5 * sigma  # widened
    floor = max(MIN_EFFECTIVE_SHARE * 1000, MIN_EFFECTIVE_SAMPLES)
    assert post.effective_samples == pytest.approx(floor, rel=1e-3)
    assert post.resistance_std_permille > 0.05 * post.prior_std_permille
    # the posterior is the tail of the prior nearest the reading: faster cuts, lower f_eq
    assert post.resistance_mean_permille < post.prior_mean_permille
    assert outcome.updated.speed_mps[0, -1] < outcome.updated.speed_mps[2, -1]


def test_tempered_weights() -> None:
    z = np.array([0.0, 1.0, 2.0, np.inf])
    w, beta = tempered_weights(z, 1.5)  # exp(-z^2/2) already keeps 1.5 samples' worth
    assert beta == 1.0
    np.testing.assert_allclose(w, np.exp(-0.5 * z**2) / np.exp(-0.5 * z**2).sum())
    w, beta = tempered_weights(np.array([0.0, 10.0, 20.0, np.inf]), 2.0)
    assert 0.0 < beta < 1.0
    assert 1.0 / np.sum(w**2) == pytest.approx(2.0, rel=1e-6)
    assert w[3] == 0.0 and w[0] > w[1] > w[2]
    w, beta = tempered_weights(np.array([0.0, 1e3, np.inf]), 2.0)  # as many as are finite
    np.testing.assert_allclose(w, [0.5, 0.5, 0.0], atol=1e-6)


def test_helpers() -> None:
    route = PredictorConfig.from_parameters(defaults()).yard.route("1").profile(600.0)
    profile, index = with_detector(route, 75.0)  # between master_retarder and rollability_1
    assert index == 2 and profile.chainage_m[2] == 75.0
    assert len(profile.chainages) == len(route.chainages) + 1
    same, at = with_detector(route, 135.0)  # rollability_2
    assert same == route and at == 3
    w = np.array([0.0, 0.5, 0.25, 0.25])
    picks = systematic_resample(w, np.random.default_rng(0))
    assert np.bincount(picks, minlength=4).tolist() == [0, 2, 1, 1]


@pytest.mark.parametrize("clock_share", [0.6, 0.9, 1.0, 1.5])
def test_an_early_or_late_detector_clock_still_gives_an_updated_envelope(
    clock_share: float,
) -> None:
    """A detector stamp earlier or later than the ensemble's own arrival there (inside the
    plausibility window) restarts the onward run from the measured time; the times behind
    the detector follow it, so the envelope stays monotone and is published."""
    values = {**defaults(), "ensemble.samples": 1000}
    predictor = Predictor(PredictorConfig.from_parameters(values), START)
    for i in range(30):
        predictor.on_wind(WindSample(START + 70 + i, "a", 2.0, 90.0, math.nan), START + 70 + i)
    release = Release(
        START + 100, "C1", 1, 1.0, 68_000.0, 1, Loading.LOADED, destination_track="3"
    )
    envelope = predictor.on_release(release, START + 100).envelope
    assert envelope is not None
    k = list(envelope.chainage_name).index("switch_1")
    predicted_s = envelope.time_s[1, k]
    stamp = START + 100 + clock_share * predicted_s
    m = Measurement(stamp, "C1", "det", envelope.chainage_m[k], envelope.speed_mps[1, k])
    outcome = predictor.on_measurement(m, stamp)
    assert outcome.updated is not None, predictor.counters
    assert predictor.counters["guard_failures"] == 0
    times = outcome.updated.time_s[1]
    assert times[k] == pytest.approx(clock_share * predicted_s, rel=0.05)
    assert np.all(np.diff(times[np.isfinite(times)]) > 0)


def test_an_update_run_that_stops_at_the_next_retarder_is_the_full_runs_beginning() -> None:
    """The re-advice runs on from the first retarder ahead, so the update's own run may stop
    there: the same values up to it, NaN (not arrived) beyond."""
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 2000})
    predictor = Predictor(config, START)
    for i in range(30):
        predictor.on_wind(WindSample(START + 70 + i, "a", 3.0, 60.0, 5.0), START + 70 + i)
    release = Release(
        START + 100, "C1", 1, 1.1, 60_000.0, 1, Loading.LOADED, destination_track="5"
    )
    envelope = predictor.on_release(release, START + 100).envelope
    assert envelope is not None
    kept = predictor._ensembles["C1"]
    names = list(envelope.chainage_name)
    k = names.index("switch_1")
    retarder = next(r for r in kept.plan.route.retarders if r.chainage_m > envelope.chainage_m[k])
    stamp = START + 100 + envelope.time_s[1, k]
    reading = Measurement(stamp, "C1", "det", envelope.chainage_m[k], envelope.speed_mps[1, k])

    def run(until: float | None) -> tuple:
        return update(
            config,
            kept.plan,
            release,
            kept.spec,
            kept.seed,
            reading,
            config.update.detector_sigma_mps,
            (kept.inputs, kept.run),
            kept.wind.process,
            until_chainage_m=until,
        )

    (post_a, full, _, _), (post_b, short, _, _) = run(None), run(retarder.chainage_m)
    np.testing.assert_array_equal(post_a.resistance_permille, post_b.resistance_permille)
    j = names.index(retarder.name)
    np.testing.assert_array_equal(short.speed_mps[:, : j + 1], full.speed_mps[:, : j + 1])
    np.testing.assert_array_equal(short.time_s[:, : j + 1], full.time_s[:, : j + 1])
    assert np.isnan(short.speed_mps[:, j + 1 :]).all() and not short.arrived[:, j + 1 :].any()
    assert np.isfinite(full.speed_mps[:, j + 1 :]).any()
    assert short.speed_mps.shape == full.speed_mps.shape
