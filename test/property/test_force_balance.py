"""Hypothesis properties of the force balance: monotone in gradient, wind and resistance, no
energy from nowhere, and the paper's time-stepping within its error bound of the exact one."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers.profiles import examples
from helpers.single_section import end_speed
from hump_predictor.physics.dynamics import integrate_distance, integrate_time
from hump_predictor.physics.inputs import Cut, Environment, ModelLevel, SampleSet, Scenario
from hump_predictor.physics.profile import Profile
from hump_predictor.physics.simulation import Method, simulate

inputs = st.fixed_dictionaries(
    {
        "mass_kg": st.floats(20_000, 120_000),
        "wind_mps": st.floats(-15, 15),
        "gradient_permille": st.floats(12, 40),
        "resistance_permille": st.floats(1.0, 5.0),
        "release_speed_mps": st.floats(0.2, 2.0),
    }
)


@settings(max_examples=examples(60), deadline=None)
@given(inputs, st.floats(0.2, 5.0))
def test_end_speed_rises_with_gradient(kw: dict, delta: float) -> None:
    higher = dict(kw, gradient_permille=kw["gradient_permille"] + delta)
    assert end_speed(**higher) > end_speed(**kw)


@settings(max_examples=examples(60), deadline=None)
@given(inputs, st.floats(0.2, 5.0))
def test_end_speed_rises_with_tailwind(kw: dict, delta: float) -> None:
    assert end_speed(**dict(kw, wind_mps=kw["wind_mps"] + delta)) > end_speed(**kw)


@settings(max_examples=examples(60), deadline=None)
@given(inputs, st.floats(0.2, 3.0))
def test_end_speed_falls_with_resistance(kw: dict, delta: float) -> None:
    more = dict(kw, resistance_permille=kw["resistance_permille"] + delta)
    assert end_speed(**more) < end_speed(**kw)


@settings(max_examples=examples(30), deadline=None)
@given(inputs.map(lambda kw: dict(kw, wind_mps=-abs(kw["wind_mps"]))), st.floats(0.0, 0.1))
def test_energy_never_exceeds_initial_plus_potential_drop_without_tailwind(
    kw: dict, kappa: float
) -> None:
    mass = kw["mass_kg"]
    scenario = Scenario(
        cut=Cut(mass_kg=mass, kappa=kappa),
        environment=Environment(wind_mps=kw["wind_mps"]),
        release_speed_mps=kw["release_speed_mps"],
        resistance_permille=kw["resistance_permille"],
    )
    profile = Profile.from_arrays(
        [60.0, 80.0], [kw["gradient_permille"], 6.0], ["a", "b"], [60.0, 140.0]
    )
    for method in Method:
        run = simulate(scenario, profile, method=method)
        for state in run.chainages:
            if not state.arrived:  # a stall has no energy at the chainage to compare
                assert run.stop_chainage_m is not None
                continue
            drop = (
                9.81
                * (
                    kw["gradient_permille"] * min(state.chainage_m, 60.0)
                    + 6.0 * max(state.chainage_m - 60.0, 0.0)
                )
                / 1000.0
            )
            initial = 0.5 * mass * (1 + kappa) * kw["release_speed_mps"] ** 2
            final = 0.5 * mass * (1 + kappa) * state.speed_mps**2
            assert final <= initial + mass * drop + 1e-6 * initial


@settings(max_examples=examples(40), deadline=None)
@given(inputs, st.sampled_from([0.005, 0.01, 0.02]))
def test_accurate_and_paper_agree_within_the_paper_methods_error_bound(
    kw: dict, dt_s: float
) -> None:
    """Semi-implicit Euler plus linear interpolation: |error| <= dt * max|a| along the run."""
    profile = Profile.from_arrays([60.0], [kw.pop("gradient_permille")], ["end"], [60.0])
    scenario = Scenario(
        cut=Cut(mass_kg=kw.pop("mass_kg")),
        environment=Environment(wind_mps=kw.pop("wind_mps")),
        **kw,
    )
    samples = SampleSet.from_scenario(scenario)
    accurate = integrate_distance(profile, samples).speed_mps[0, 0]
    paper = integrate_time(profile, samples, ModelLevel.WIND, dt_s=dt_s, keep_history=True)
    bound = dt_s * np.max(np.abs(paper.history.acceleration_mps2))
    assert abs(paper.speed_mps[0, 0] - accurate) <= bound
    assert paper.arrived[0, 0]
