"""Sign conventions, stalls, and hypothesis properties of the force balance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hump_predictor.physics.dynamics import acceleration, integrate_distance, integrate_time
from hump_predictor.physics.inputs import (
    Cut,
    Environment,
    ModelLevel,
    SampleSet,
    Scenario,
    wind_label,
)
from hump_predictor.physics.profile import Profile, paper_profile
from hump_predictor.physics.simulation import Method, simulate


def end_speed(**kw: float) -> float:
    cut = Cut(mass_kg=kw.pop("mass_kg", 68_000.0))
    env = Environment(wind_mps=kw.pop("wind_mps", 0.0))
    gradient = kw.pop("gradient_permille", 18.0)
    profile = Profile.from_arrays([60.0], [gradient], ["end"], [60.0])
    scenario = Scenario(cut=cut, environment=env, **kw)
    return simulate(scenario, profile).end.speed_mps


def test_headwind_slows_and_tailwind_speeds_the_cut() -> None:
    calm = end_speed()
    assert end_speed(wind_mps=-12.0) < calm < end_speed(wind_mps=12.0)


def test_tailwind_faster_than_the_cut_pushes_it() -> None:
    # at v < u_w the drag term changes sign: the wind accelerates the cut
    a = acceleration(np.array([2.0]), np.array([0.1]), np.array([1e-4]), np.array([12.0]))
    assert a[0] > 0.1
    assert (
        acceleration(np.array([2.0]), np.array([0.1]), np.array([1e-4]), np.array([-12.0]))[0]
        < 0.1
    )


def test_no_discontinuity_at_relative_speed_zero() -> None:
    u = np.array([5.0])
    eps = np.array([1e-6])
    left = acceleration(u - eps, np.array([0.1]), np.array([2e-4]), u)
    right = acceleration(u + eps, np.array([0.1]), np.array([2e-4]), u)
    mid = acceleration(u, np.array([0.1]), np.array([2e-4]), u)
    assert mid[0] == pytest.approx(0.1)
    assert abs(left[0] - right[0]) < 1e-15  # q|q| has zero slope at q = 0


@pytest.mark.parametrize(("wind", "label"), [(-3.0, "headwind"), (0.0, "calm"), (0.5, "tailwind")])
def test_scenario_label_from_sign(wind: float, label: str) -> None:
    assert wind_label(wind) == label
    assert Environment(wind_mps=wind).label == label


@pytest.mark.parametrize("method", [Method.ACCURATE, Method.PAPER])
def test_counter_slope_stall_is_a_result_with_its_stop_chainage(method: Method) -> None:
    profile = Profile.from_arrays(
        [60.0, 200.0], [18.0, -10.0], ["crest_end", "far"], [60.0, 260.0]
    )
    scenario = Scenario(cut=Cut(drag_coefficient=0.0))
    result = simulate(scenario, profile, method=method)
    assert result.chainages[0].arrived and not result.arrived
    v60 = result.chainages[0].speed_mps
    decel = 9.81 * (0.010 + 0.0025) / 1.06
    expected_stop = 60.0 + v60**2 / (2 * decel)  # energy balance, zero drag
    tolerance = 0.01 if method is Method.ACCURATE else 0.1  # paper: of order v dt
    assert result.stop_chainage_m == pytest.approx(expected_stop, abs=tolerance)
    assert np.isnan(result.end.speed_mps) and np.isnan(result.end.time_s)


def test_per_sample_non_arrival_in_an_ensemble() -> None:
    profile = Profile.from_arrays([60.0, 100.0], [18.0, -2.0], ["a", "b"], [60.0, 160.0])
    samples = SampleSet(
        release_speed_mps=0.5,
        mass_kg=[24_000.0, 68_000.0, 24_000.0],
        kappa=0.06,
        frontal_area_m2=9.5,
        drag_coefficient=1.2,
        resistance_permille=2.5,
        gradient_offset_permille=0.0,
        wind_mps=[-15.0, 0.0, 15.0],
        air_density_kgpm3=1.225,
    )
    run = integrate_distance(profile, samples)
    assert run.arrived[:, 0].all()
    np.testing.assert_array_equal(run.arrived[:, 1], [False, True, True])
    assert 60.0 < run.stop_chainage_m[0] < 160.0
    assert np.isnan(run.stop_chainage_m[1:]).all()


inputs = st.fixed_dictionaries(
    {
        "mass_kg": st.floats(20_000, 120_000),
        "wind_mps": st.floats(-15, 15),
        "gradient_permille": st.floats(12, 40),
        "resistance_permille": st.floats(1.0, 5.0),
        "release_speed_mps": st.floats(0.2, 2.0),
    }
)


@settings(max_examples=60, deadline=None)
@given(inputs, st.floats(0.2, 5.0))
def test_end_speed_rises_with_gradient(kw: dict, delta: float) -> None:
    higher = dict(kw, gradient_permille=kw["gradient_permille"] + delta)
    assert end_speed(**higher) > end_speed(**kw)


@settings(max_examples=60, deadline=None)
@given(inputs, st.floats(0.2, 5.0))
def test_end_speed_rises_with_tailwind(kw: dict, delta: float) -> None:
    assert end_speed(**dict(kw, wind_mps=kw["wind_mps"] + delta)) > end_speed(**kw)


@settings(max_examples=60, deadline=None)
@given(inputs, st.floats(0.2, 3.0))
def test_end_speed_falls_with_resistance(kw: dict, delta: float) -> None:
    more = dict(kw, resistance_permille=kw["resistance_permille"] + delta)
    assert end_speed(**more) < end_speed(**kw)


@settings(max_examples=30, deadline=None)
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


@settings(max_examples=40, deadline=None)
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


def test_model_levels_order_in_calm_air() -> None:
    ends = {
        level: simulate(Scenario(), paper_profile(), level).end.speed_mps for level in ModelLevel
    }
    assert ends[ModelLevel.IDEAL] > ends[ModelLevel.CONSTANT] > ends[ModelLevel.WIND]
