"""Every kind of bad input is refused with a message naming field, value and unit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.physics.dynamics import integrate_distance, integrate_time
from hump_predictor.physics.inputs import Cut, Environment, SampleSet, Scenario
from hump_predictor.physics.profile import Chainage, Profile, Section, paper_profile
from hump_predictor.uncertainty.factorial import full_factorial


def rejects(call, *fragments: str) -> InputError:
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} missing from: {message}"
    return info.value


@pytest.mark.parametrize("mass", [0.0, -68_000.0])
def test_non_positive_mass(mass: float) -> None:
    rejects(lambda: Cut(mass_kg=mass), "mass_kg", "[kg]", repr(mass))


def test_mass_in_tonnes_is_caught() -> None:
    err = rejects(lambda: Cut(mass_kg=68.0), "mass_kg = 68.0 [kg]", "looks like tonnes", "68000")
    assert err.field == "mass_kg" and err.unit == "kg"


def test_negative_frontal_area() -> None:
    rejects(lambda: Cut(frontal_area_m2=-1.0), "frontal_area_m2", "[m^2]", "-1.0")


@pytest.mark.parametrize("dt", [0.0, -0.01])
def test_non_positive_time_step(dt: float) -> None:
    samples = SampleSet.from_scenario(Scenario())
    rejects(lambda: integrate_time(paper_profile(), samples, dt_s=dt), "dt_s", "[s]")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field", ["mass_kg", "kappa", "frontal_area_m2", "drag_coefficient"])
def test_non_finite_cut_values(field: str, value: float) -> None:
    rejects(lambda: Cut(**{field: value}), field, "a finite number")


@pytest.mark.parametrize("field", ["air_density_kgpm3", "gravity_mps2", "wind_mps"])
def test_non_finite_environment(field: str) -> None:
    rejects(lambda: Environment(**{field: math.nan}), field, "finite")


def test_non_positive_release_speed() -> None:
    rejects(lambda: Scenario(release_speed_mps=0.0), "release_speed_mps", "[m/s]", "(0, 30]")


def test_profile_shorter_than_current_position() -> None:
    samples = SampleSet.from_scenario(Scenario())
    rejects(
        lambda: integrate_distance(paper_profile(), samples, start_chainage_m=75.0),
        "start_chainage_m = 75.0 [m]",
    )
    rejects(
        lambda: integrate_distance(paper_profile(), samples, start_chainage_m=60.0),
        "before the last report chainage 60 m",
    )


@pytest.mark.parametrize("value", [0.018, -0.018, 0.05])
def test_gradient_given_as_ratio(value: float) -> None:
    rejects(
        lambda: Section(60.0, value), "section.gradient_permille", "looks like", "given as a ratio"
    )


def test_resistance_given_as_ratio() -> None:
    rejects(
        lambda: Scenario(resistance_permille=0.0025),
        "resistance_permille",
        "0.0025 looks like 2.5 permille",
    )


def test_gradient_implausibly_steep() -> None:
    rejects(lambda: Section(60.0, 180.0), "section.gradient_permille", "[-80, 80] permille")


def test_chainage_beyond_profile_end() -> None:
    rejects(
        lambda: Profile((Section(60.0, 18.0),), (Chainage("far", 61.0),)),
        "chainage[far].chainage_m",
        "within the profile length 60 m",
    )


def test_chainages_must_increase_and_be_unique() -> None:
    sections = (Section(100.0, 18.0),)
    rejects(
        lambda: Profile(sections, (Chainage("a", 50.0), Chainage("b", 40.0))),
        "strictly increasing",
    )
    rejects(lambda: Profile(sections, (Chainage("a", 40.0), Chainage("a", 50.0))), "unique")


def test_profile_array_lengths_must_match() -> None:
    rejects(lambda: Profile.from_arrays([60.0, 20.0], [18.0], ["end"], [60.0]), "2 entries each")
    rejects(lambda: Profile.from_mapping({"section_length_m": [60.0]}), "these keys")
    rejects(lambda: Profile.from_mapping({"sections": []}), "only the keys")


def test_sample_set_names_the_bad_element() -> None:
    rejects(
        lambda: SampleSet(
            release_speed_mps=0.5,
            mass_kg=[68_000.0, np.nan],
            kappa=0.06,
            frontal_area_m2=9.5,
            drag_coefficient=1.2,
            resistance_permille=2.5,
            gradient_offset_permille=0.0,
            wind_mps=0.0,
            air_density_kgpm3=1.225,
        ),
        "mass_kg[1]",
        "finite",
    )
    rejects(
        lambda: SampleSet(
            release_speed_mps=[0.5, 0.5, 0.5],
            mass_kg=[68_000.0, 1e4],
            kappa=0.06,
            frontal_area_m2=9.5,
            drag_coefficient=1.2,
            resistance_permille=2.5,
            gradient_offset_permille=0.0,
            wind_mps=0.0,
            air_density_kgpm3=1.225,
        ),
        "mass_kg",
        "shape (3,)",
    )


def test_boolean_is_not_a_number() -> None:
    rejects(lambda: Cut(kappa=True), "kappa", "not a bool")
    rejects(lambda: Cut(kappa="0.06"), "kappa", "not a str")


def test_factorial_levels_checked() -> None:
    rejects(lambda: full_factorial({"a": [1.0]}), "levels[a]", "at least two")
