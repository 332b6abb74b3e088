"""Monotonicity of the exit-speed advice (issue 13): a headwind or a higher resistance never
lowers it, a stricter overspeed bound never raises it.

Each example draws one ensemble on a default-yard route with a coupling point anywhere on the
track, then changes one thing.  The control errors are the same draws in both (the Advisor's
seed), and every retarder is entered fast enough that its advice is never lowered to the
cut's own speed, so what is compared is the advice the windows give, retarder by retarder:
exactly what a headwind, a heavier resistance or a stricter bound should move one way only.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.service.advice import Advisor
from hump_predictor.service.routing import CutPlan, plan_cut
from hump_predictor.uncertainty.distributions import TruncatedNormal, Uniform
from hump_predictor.uncertainty.ensemble import EnsembleSpec

N = 300
ENTRY_MPS = 7.0  # faster than any braking position's highest exit speed: never reach-limited
SLACK_MPS = 1e-9

CONFIG = PredictorConfig.from_parameters(defaults())
TRACKS = CONFIG.yard.tracks


def _plan(config: PredictorConfig, track: str, free_m: float) -> CutPlan:
    return plan_cut(
        config.yard.route(track), free_m, 5.0, config.decision.retarder_exit_speeds_mps
    )


def _samples(seed: int, sigma_permille: float) -> SampleSet:
    spec = EnsembleSpec(
        release_speed_mps=Uniform(0.9, 1.5),
        mass_kg=Uniform(20_000.0, 90_000.0),
        resistance_permille=TruncatedNormal(1.6, sigma_permille, 0.3, 4.5),
        wind_mps=TruncatedNormal(0.0, 2.0, -6.0, 6.0),
    )
    return spec.sample(np.random.default_rng(seed), N)


def _advice(config: PredictorConfig, plan: CutPlan, samples: SampleSet) -> np.ndarray:
    """The advice of every retarder [m/s], route order, each entered at ENTRY_MPS."""
    advisor = Advisor(plan, samples, config.decision, (11,))
    entry = np.full(samples.size, ENTRY_MPS)
    for rule in advisor.caps().values():
        rule(entry, np.zeros(samples.size))
    return advisor.advice().advice_mps


routes = st.sampled_from(TRACKS)
free = st.floats(10.0, 700.0)
seeds = st.integers(0, 2**16)
spreads = st.sampled_from([0.05, 0.2, 0.4, 0.6])
policies = st.sampled_from(["highest", "middle", "lowest"])
empty = st.sampled_from(["protect_coupling", "avoid_stall"])


def _config(policy: str, empty_policy: str, **more: object) -> PredictorConfig:
    return PredictorConfig.from_parameters(
        {
            **defaults(),
            "decision.advice_policy": policy,
            "decision.empty_window_policy": empty_policy,
            # capacity to spare: what is compared is the windows, not what a retarder can brake
            "decision.retarder_energy_capacity_j": [1e8, 1e8, 1e8],
            **more,
        }
    )


@settings(max_examples=25, deadline=None, derandomize=True)
@given(routes, free, seeds, spreads, policies, empty, st.floats(0.5, 6.0), st.floats(0.1, 1.5))
def test_a_headwind_or_a_higher_resistance_never_lowers_the_advice(
    track: str,
    free_m: float,
    seed: int,
    sigma: float,
    policy: str,
    empty_policy: str,
    headwind_mps: float,
    more_permille: float,
) -> None:
    config = _config(policy, empty_policy)
    plan = _plan(config, track, free_m)
    samples = _samples(seed, sigma)
    base = _advice(config, plan, samples)
    windier = _advice(config, plan, replace(samples, wind_mps=samples.wind_mps - headwind_mps))
    heavier = _advice(
        config,
        plan,
        replace(samples, resistance_permille=samples.resistance_permille + more_permille),
    )
    assert np.all(windier >= base - SLACK_MPS), (base, windier)
    assert np.all(heavier >= base - SLACK_MPS), (base, heavier)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    routes,
    free,
    seeds,
    spreads,
    policies,
    empty,
    st.floats(0.02, 0.4),
    st.floats(0.0, 1.0),
    st.floats(0.0, 0.8),
)
def test_a_stricter_overspeed_bound_never_raises_the_advice(
    track: str,
    free_m: float,
    seed: int,
    sigma: float,
    policy: str,
    empty_policy: str,
    probability: float,
    stricter_share: float,
    lower_limit_mps: float,
) -> None:
    loose = _config(policy, empty_policy, **{"decision.max_overspeed_probability": probability})
    stricter = _config(
        policy,
        empty_policy,
        **{
            "decision.max_overspeed_probability": probability * stricter_share,
            "decision.max_coupling_speed_mps": 1.5 - lower_limit_mps,
        },
    )
    plan = _plan(loose, track, free_m)
    samples = _samples(seed, sigma)
    base = _advice(loose, plan, samples)
    strict = _advice(stricter, plan, samples)
    assert np.all(strict <= base + SLACK_MPS), (base, strict)
