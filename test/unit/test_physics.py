"""Sign conventions and stalls of the force balance (its properties: test/property)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from helpers.single_section import end_speed
from hump_predictor.checks import InputError
from hump_predictor.physics.dynamics import acceleration, integrate_distance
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


def test_model_levels_order_in_calm_air() -> None:
    ends = {
        level: simulate(Scenario(), paper_profile(), level).end.speed_mps for level in ModelLevel
    }
    assert ends[ModelLevel.IDEAL] > ends[ModelLevel.CONSTANT] > ends[ModelLevel.WIND]


def test_a_retarder_caps_one_cut_and_the_paper_method_refuses_caps() -> None:
    profile = Profile.from_arrays([30.0, 30.0], [18.0, 18.0], ["retarder", "end"], [30.0, 60.0])
    free = simulate(Scenario(), profile).chainages
    capped = simulate(Scenario(), profile, speed_caps_mps={0: 2.0}).chainages
    assert capped[0].speed_mps == free[0].speed_mps > 2.0  # the entry speed is reported
    assert capped[1].speed_mps < free[1].speed_mps
    with pytest.raises(InputError, match="method"):
        simulate(Scenario(), profile, method=Method.PAPER, speed_caps_mps={0: 2.0})


def _grid_piece_by_piece(profile: Profile, step: float, start: float) -> np.ndarray:
    """distance_grid's nodes as numpy.linspace gives them, one piece at a time."""
    breaks = np.union1d(profile.boundaries_m, profile.chainage_m)
    breaks = breaks[breaks <= profile.chainage_m[-1]]
    breaks = np.concatenate(([start], breaks[breaks > start]))
    graded = start + np.cumsum([step / k for k in (16, 8, 4, 2)])
    nodes = [start]
    for left, right in itertools.pairwise(breaks):
        if left == start:
            nodes.extend(graded[graded < right - 1e-9 * step].tolist())
            left = nodes[-1]
        count = max(1, int(np.ceil((right - left) / step - 1e-9)))
        nodes.extend(np.linspace(left, right, count + 1)[1:].tolist())
    return np.asarray(nodes)


def test_the_grid_is_linspace_of_every_piece_bit_for_bit() -> None:
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.physics.dynamics import distance_grid
    from hump_predictor.service.routing import plan_cut

    config = PredictorConfig.from_parameters(defaults())
    rng = np.random.default_rng(3)
    profiles = [paper_profile()] + [
        plan_cut(
            config.yard.route(t), 300.0, 5.0, config.decision.retarder_exit_speeds_mps
        ).profile
        for t in config.yard.tracks
    ]
    checked = 0
    for profile in profiles:
        last = float(profile.chainage_m[-1])
        at_break = float(profile.chainage_m[-2]) if profile.chainage_m.size > 1 else last / 2
        for start in [0.0, *rng.uniform(0.0, last - 1.0, 6), at_break]:
            for step in (20.0, 7.3, 2.5, 0.25):
                nodes, section = distance_grid(profile, step, start)
                np.testing.assert_array_equal(nodes, _grid_piece_by_piece(profile, step, start))
                assert section.size == nodes.size - 1 and np.all(np.diff(nodes) > 0)
                assert np.diff(nodes).max() <= step * (1 + 1e-12)
                checked += 1
    assert checked == len(profiles) * 8 * 4


def test_coefficients_are_kept_with_their_samples_read_only() -> None:
    from dataclasses import replace

    from hump_predictor.physics.dynamics import _coefficients, coefficients
    from hump_predictor.physics.inputs import ModelLevel
    from hump_predictor.uncertainty.distributions import Uniform
    from hump_predictor.uncertainty.ensemble import EnsembleSpec

    profile = paper_profile()
    spec = EnsembleSpec(
        release_speed_mps=Uniform(0.5, 2.0),
        mass_kg=Uniform(20_000.0, 90_000.0),
        wind_mps=Uniform(-5.0, 5.0),
    )
    samples = spec.sample(np.random.default_rng(1), 50, "random")
    first = coefficients(profile, samples, ModelLevel.WIND, 9.81)
    assert coefficients(profile, samples, ModelLevel.WIND, 9.81) is first  # kept
    fresh = _coefficients(profile, samples, ModelLevel.WIND, 9.81, None)
    np.testing.assert_array_equal(first.a_static, fresh.a_static)
    np.testing.assert_array_equal(first.drag, fresh.drag)
    with pytest.raises(ValueError, match="read-only"):
        first.drag[0] = 0.0
    # another level, g, profile object or sample set: computed for it
    assert coefficients(profile, samples, ModelLevel.CONSTANT, 9.81) is not first
    assert coefficients(profile, samples, ModelLevel.WIND, 9.8) is not first
    assert coefficients(paper_profile(), samples, ModelLevel.WIND, 9.81) is not first
    heavier = replace(samples, mass_kg=samples.mass_kg * 2.0)
    other = coefficients(profile, heavier, ModelLevel.WIND, 9.81)
    assert other is not first and np.all(other.drag < first.drag)
