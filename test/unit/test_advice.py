"""Exit-speed advice: windows, the allocation in series, policies, flags and energies."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.physics.yard import BrakingPosition
from hump_predictor.service.advice import Advisor, feq_precision_before_retarders
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Release, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.routing import CutPlan, plan_cut
from hump_predictor.service.update import Posterior
from hump_predictor.uncertainty.distributions import TruncatedNormal, Uniform
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate

T0 = 1_800_000_000.0
N = 2000
MASTER, GROUP, TRACK = 0, 1, 2  # retarder positions on a default-yard route


def _config(**changes: object) -> PredictorConfig:
    return PredictorConfig.from_parameters({**defaults(), "ensemble.samples": N, **changes})


def _plan(config: PredictorConfig, free_m: float, track: str = "4") -> CutPlan:
    return plan_cut(
        config.yard.route(track), free_m, 5.0, config.decision.retarder_exit_speeds_mps
    )


def _spec(sigma_permille: float = 0.4) -> EnsembleSpec:
    return EnsembleSpec(
        release_speed_mps=Uniform(1.0, 1.4),
        mass_kg=Uniform(60_000.0, 80_000.0),
        resistance_permille=TruncatedNormal(1.3, sigma_permille, 0.2, 4.0),
        wind_mps=TruncatedNormal(0.0, 1.0, -4.0, 4.0),
    )


def _advised(
    config: PredictorConfig, plan: CutPlan, spec: EnsembleSpec, seed: int = 5
) -> tuple[Advisor, SampleSet, object]:
    made: list[Advisor] = []

    def caps(samples: SampleSet) -> dict:
        made.append(Advisor(plan, samples, config.decision, (seed,)))
        return made[0].caps()

    inputs, run = simulate(plan.profile, spec, N, seed, speed_caps_mps=caps)
    return made[0], inputs, run


def _predict(config: PredictorConfig, loading: Loading = Loading.LOADED) -> Envelope:
    predictor = Predictor(config, T0)
    for i in range(30):  # a calm, measured wind
        predictor.on_wind(WindSample(T0 + 70 + i, "a", 0.5, 90.0, math.nan), T0 + 70 + i)
    mass = 68_000.0 if loading is Loading.LOADED else 22_000.0
    cut = Release(T0 + 100, "C1", 1, 1.2, mass, 2, loading, destination_track="4")
    outcome = predictor.on_release(cut, T0 + 100)
    assert outcome.envelope is not None, outcome
    return outcome.envelope


# -- empty windows and their policies ---------------------------------------------------------
def test_a_far_coupling_point_with_prior_spread_has_no_feasible_exit_speed() -> None:
    # the issue's own analysis: f_eq's prior spread over ~400 m of track moves the coupling
    # speed across the whole window
    config = _config()
    plan = _plan(config, 600.0)
    advisor, _, _ = _advised(config, plan, _spec(0.4))
    track = advisor.windows[TRACK]
    assert not track.feasible
    # and still empty once the entry speeds are known (the window the advice is chosen in)
    track = advisor.used_windows[TRACK]
    assert not track.feasible
    advice = advisor.advice()
    assert math.isnan(advice.low_mps[TRACK]) and math.isnan(advice.high_mps[TRACK])
    assert advisor.status() & Status.NO_FEASIBLE_EXIT_SPEED
    # the default protects the coupling: the advice is the overspeed bound's end
    position = config.decision.retarder_min_exit_speed_mps[BrakingPosition.TRACK]
    assert advice.advice_mps[TRACK] == pytest.approx(max(track.high_mps, position))


def test_the_window_opens_when_f_eq_is_known_or_the_coupling_point_is_near() -> None:
    # 150 m of track after the retarder: empty with the prior's spread, open once f_eq is
    # known to 0.05 permille; 40 m: open even with the prior's spread
    config = _config()
    prior, _, _ = _advised(config, _plan(config, 150.0), _spec(0.4))
    assert not prior.windows[TRACK].feasible
    for plan, spec in ((_plan(config, 150.0), _spec(0.05)), (_plan(config, 40.0), _spec(0.4))):
        advisor, _, _ = _advised(config, plan, spec)
        assert advisor.windows[TRACK].feasible
        assert not advisor.status() & Status.NO_FEASIBLE_EXIT_SPEED
        advice = advisor.advice()
        assert advice.low_mps[TRACK] <= advice.advice_mps[TRACK] <= advice.high_mps[TRACK]


def test_empty_window_policies_trade_overspeed_for_stops_short() -> None:
    protect = _config()
    avoid = _config(**{"decision.empty_window_policy": "avoid_stall"})
    plan = _plan(protect, 600.0)
    a, _, run_a = _advised(protect, plan, _spec(0.4))
    b, _, run_b = _advised(avoid, plan, _spec(0.4))
    assert b.advice().advice_mps[TRACK] > a.advice().advice_mps[TRACK]
    j, limit = plan.coupling_index, protect.decision.max_coupling_speed_mps
    over = [np.mean(np.nan_to_num(r.speed_mps[:, j]) > limit) for r in (run_a, run_b)]
    short = [np.mean(~r.arrived[:, j]) for r in (run_a, run_b)]
    assert over[0] < over[1] and short[0] > short[1]
    # protect_coupling keeps the overspeed share near its bound, and says how many stop short
    assert over[0] <= protect.decision.max_overspeed_probability + 0.02


def test_retarder_cannot_reach_a_window_the_cut_enters_too_slow_for() -> None:
    # the track retarder may not release below 3.9 m/s, the group retarder not above 3.0 m/s:
    # the cut always enters the track retarder slower than its advice
    config = _config(
        **{
            "decision.retarder_min_exit_speed_mps": [1.0, 1.0, 3.9],
            "decision.retarder_max_exit_speed_mps": [6.0, 3.0, 4.0],
        }
    )
    advisor, _, _ = _advised(config, _plan(config, 40.0), _spec(0.4))
    share = advisor.cannot_reach_share()
    assert share[TRACK] > config.decision.max_cannot_reach_probability
    assert advisor.status() & Status.RETARDER_CANNOT_REACH
    # and it is no flag at all where the cut gets there fast enough
    free = _config()
    advisor, _, _ = _advised(free, _plan(free, 40.0), _spec(0.4))
    assert not advisor.status() & Status.RETARDER_CANNOT_REACH
    assert np.all(advisor.cannot_reach_share() <= free.decision.max_cannot_reach_probability)


# -- the allocation in series ----------------------------------------------------------------
def test_an_earlier_retarder_lets_the_next_one_reach_and_brake_to_its_window() -> None:
    # the group retarder's lower end is the smallest exit speed (with its control error) with
    # which P(entering the track retarder below that one's lower end) <= the stall bound; its
    # upper end the largest with which P(the track retarder's capacity cannot brake the cut to
    # its upper end) <= the overspeed bound: checked by forward runs either side
    config = _config(
        **{
            "decision.retarder_min_exit_speed_mps": [0.0, 0.0, 0.0],
            "decision.retarder_max_exit_speed_mps": [15.0, 15.0, 15.0],
            "decision.retarder_energy_capacity_j": [1.5e6, 1.2e6, 3e5],
        }
    )
    dec = config.decision
    plan = _plan(config, 40.0)
    advisor, inputs, _ = _advised(config, plan, _spec(0.4))
    track, group = advisor.windows[TRACK], advisor.windows[GROUP]
    assert track.feasible and group.feasible
    error = advisor.control_error_mps[GROUP]
    start = plan.route.retarders[GROUP].chainage_m
    index = plan.index(plan.route.retarders[TRACK].name)
    mass = inputs.mass_kg * (1 + inputs.kappa)
    fastest = np.sqrt(
        track.high_mps**2 + 2 * dec.retarder_energy_capacity_j[BrakingPosition.TRACK] / mass
    )

    def shares(advice: float) -> tuple[float, float]:
        run = integrate_distance(
            plan.profile,
            replace(inputs, release_speed_mps=np.maximum(advice + error, 1e-4)),
            start_chainage_m=start,
            state_dtype=np.float64,
        )
        entry = np.nan_to_num(run.speed_mps[:, index])
        return float(np.mean(entry < track.low_mps)), float(np.mean(entry > fastest))

    assert shares(group.low_mps + 0.01)[0] <= dec.max_stall_probability
    assert shares(group.low_mps - 0.01)[0] > dec.max_stall_probability
    assert shares(group.high_mps - 0.01)[1] <= dec.max_overspeed_probability
    assert shares(group.high_mps + 0.01)[1] > dec.max_overspeed_probability


# -- policies ---------------------------------------------------------------------------------
def test_policies_order_the_advice_inside_the_window_and_fixed_is_the_baseline() -> None:
    plan_config = _config()
    plan = _plan(plan_config, 40.0)
    advice = {}
    for policy in ("lowest", "middle", "highest", "fixed"):
        config = _config(**{"decision.advice_policy": policy})
        advisor, _, _ = _advised(config, plan, _spec(0.4))
        advice[policy] = advisor.advice()
    # each policy's advice in its own published window (the entry speeds, and so the window
    # given them, follow the earlier retarders' advice)
    for policy in ("lowest", "middle", "highest"):
        low, high = advice[policy].low_mps[TRACK], advice[policy].high_mps[TRACK]
        assert low < high, policy
        expected = {"lowest": low, "middle": 0.5 * (low + high), "highest": high}[policy]
        if policy == "highest":  # lowered to the speed the cut reaches, never below low
            assert low <= advice[policy].advice_mps[TRACK] <= high
        else:
            assert advice[policy].advice_mps[TRACK] == pytest.approx(expected)
    assert advice["highest"].advice_mps[TRACK] > advice["middle"].advice_mps[TRACK]
    assert advice["middle"].advice_mps[TRACK] > advice["lowest"].advice_mps[TRACK]
    fixed = plan_config.decision.retarder_exit_speeds_mps
    expected = [fixed[r.position] for r in plan.route.retarders if r.position is not None]
    np.testing.assert_allclose(advice["fixed"].advice_mps, expected)


def test_unknown_policy_names_are_refused_at_entry() -> None:
    with pytest.raises(InputError, match=r"decision\.advice_policy"):
        _config(**{"decision.advice_policy": "fastest"})
    with pytest.raises(InputError, match=r"decision\.empty_window_policy"):
        _config(**{"decision.empty_window_policy": "hope"})


# -- energies ---------------------------------------------------------------------------------
def test_energies_are_what_each_retarder_removes_at_its_advice() -> None:
    config = _config(**{"decision.retarder_energy_capacity_j": [1e8, 1e8, 1e8]})
    plan = _plan(config, 40.0)
    advisor, inputs, run = _advised(config, plan, _spec(0.4))
    advice = advisor.advice()
    mass = inputs.mass_kg * (1 + inputs.kappa)
    for i, retarder in enumerate(plan.route.retarders):
        entry = np.nan_to_num(run.speed_mps[:, plan.index(retarder.name)])
        aimed = np.maximum(advice.advice_mps[i] + advisor.control_error_mps[i], 0.0)
        removed = 0.5 * mass * (entry**2 - np.minimum(entry, aimed) ** 2)
        assert advice.energy_p50_j[i] == pytest.approx(np.percentile(removed, 50), rel=1e-5)
        assert advice.energy_p95_j[i] == pytest.approx(np.percentile(removed, 95), rel=1e-5)
    # a retarder removes at most its capacity: the cut then leaves it faster than advised
    small = _config(**{"decision.retarder_energy_capacity_j": [1e8, 1e8, 5e4]})
    advisor, _, _ = _advised(small, plan, _spec(0.4))
    assert advisor.advice().energy_p95_j[TRACK] <= 5e4 * (1 + 1e-6)


def test_envelope_publishes_the_advice_of_every_retarder_on_its_route() -> None:
    envelope = _predict(_config())
    names = [r.name for r in _config().yard.route("4").retarders]
    advice = envelope.advice
    assert list(advice.name) == names
    assert np.all(np.isfinite(advice.advice_mps)) and np.all(advice.energy_p95_j >= 0)
    assert envelope.retarder_energy_p50_j == advice.energy_p50_j[0]
    assert envelope.retarder_energy_p95_j == advice.energy_p95_j[0]
    np.testing.assert_array_equal(
        advice.chainage_m, [r.chainage_m for r in _config().yard.route("4").retarders]
    )


def test_precision_of_f_eq_before_each_retarder() -> None:
    route = _config().yard.route("4")

    def post(std: float) -> Posterior:
        return Posterior(1.3, std, 1.3, 0.4, 500.0)

    readings = [(335.0, post(0.12)), (85.0, post(0.3)), (135.0, post(0.2))]
    got = feq_precision_before_retarders(route, readings)
    assert got == {"master_retarder": 0.4, "group_retarder_a": 0.2, "track_retarder_4": 0.12}
    assert all(math.isnan(v) for v in feq_precision_before_retarders(route, []).values())


def test_fixed_exit_speeds_without_windows_predict_the_same_speeds() -> None:
    """Blind scoring's predictor (no windows, about half an envelope's work) gives the same
    speeds as one with windows, the same control errors and energies, and judges no window:
    NaN ends, no NO_FEASIBLE_EXIT_SPEED.  A chosen advice refuses to go without them."""
    config = _config(**{"decision.advice_policy": "fixed"})
    plan = _plan(config, 600.0)  # far: the window is empty, so the flag would be set

    def run(windows: bool) -> tuple[Advisor, SampleSet, object]:
        made: list[Advisor] = []

        def caps(samples: SampleSet) -> dict:
            made.append(Advisor(plan, samples, config.decision, (5,), windows=windows))
            return made[0].caps()

        inputs, out = simulate(plan.profile, _spec(0.4), N, 5, speed_caps_mps=caps)
        return made[0], inputs, out

    (full, inputs, with_windows), (bare, _, without) = run(True), run(False)
    np.testing.assert_array_equal(with_windows.speed_mps, without.speed_mps)
    np.testing.assert_array_equal(with_windows.time_s, without.time_s)
    assert full.status() & Status.NO_FEASIBLE_EXIT_SPEED
    assert not bare.status() & Status.NO_FEASIBLE_EXIT_SPEED and not bare.used_windows
    a, b = full.advice(), bare.advice()
    np.testing.assert_array_equal(a.advice_mps, b.advice_mps)
    np.testing.assert_array_equal(a.energy_p95_j, b.energy_p95_j)
    assert np.isnan(b.low_mps).all() and np.isnan(b.high_mps).all()
    envelopes = [
        Predictor(config, T0, windows=w).on_release(
            Release(T0 + 100, "C1", 1, 1.2, 68_000.0, 2, Loading.LOADED, destination_track="4"),
            T0 + 100,
        )
        for w in (True, False)
    ]
    env_a, env_b = (e.envelope for e in envelopes)
    assert env_a is not None and env_b is not None
    np.testing.assert_array_equal(env_a.speed_mps, env_b.speed_mps)
    with pytest.raises(InputError, match=r"decision\.advice_policy"):
        Predictor(_config(), T0, windows=False)
    with pytest.raises(InputError, match=r"decision\.advice_policy"):
        Advisor(plan, inputs, _config().decision, (5,), windows=False)


def test_the_entry_quantile_is_numpys_linear_quantile() -> None:
    from hump_predictor.service.advice import _linear_quantile

    rng = np.random.default_rng(6)
    for n in (1, 2, 3, 10, 9_999, 10_000):
        values = rng.gamma(3.0, 1.0, n)
        values[: n // 5] = 0.0  # stalled samples tie at 0 m/s
        for share in (0.0, 0.01, 0.05, 0.5, 0.95, 1.0):
            expected = float(np.quantile(values, share))
            assert _linear_quantile(values, share) == pytest.approx(expected, rel=1e-14, abs=0)
