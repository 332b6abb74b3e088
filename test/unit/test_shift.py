"""Moving the last report point per sample (physics/shift.py) against the accurate method
run to the moved point itself."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.profile import Profile
from hump_predictor.physics.shift import shift_last_point

# a hump section, then a long, slightly falling classification track
LENGTHS_M, GRADIENTS = [60.0, 440.0], [25.0, 0.0]


def profile_to(last_m: float) -> Profile:
    return Profile.from_arrays(LENGTHS_M, GRADIENTS, ["a", "end"], [50.0, last_m])


def cuts(n: int, wind_mps: float, seed: int = 3) -> SampleSet:
    rng = np.random.default_rng(seed)
    return SampleSet(
        release_speed_mps=rng.uniform(0.5, 1.5, n),
        mass_kg=rng.uniform(20_000, 90_000, n),
        kappa=0.06,
        frontal_area_m2=9.5,
        drag_coefficient=1.2,
        resistance_permille=rng.uniform(1.0, 6.5, n),
        gradient_offset_permille=0.0,
        wind_mps=wind_mps,
        air_density_kgpm3=1.225,
    )


@pytest.mark.parametrize("wind_mps", [-6.0, 0.0, 5.0])
@pytest.mark.parametrize("offset_m", [-40.0, -5.0, 0.0, 12.0, 60.0])
def test_shifted_point_equals_a_run_to_that_point(wind_mps: float, offset_m: float) -> None:
    """Speed, time and arrival at the moved point equal the accurate method's run with its
    last report point there (float64, fine steps), for samples that stall on the way too."""
    samples = cuts(400, wind_mps)
    nominal_m = 300.0
    kw = {"state_dtype": np.float64, "step_m": 0.5}
    base = integrate_distance(profile_to(nominal_m), samples, **kw)
    direct = integrate_distance(profile_to(nominal_m + offset_m), samples, **kw)
    offsets = np.full(samples.size, offset_m)
    moved = shift_last_point(base, profile_to(nominal_m), samples, offsets, 9.81)
    # some samples stall before either point, others pass: both kinds are checked
    assert 0 < direct.arrived[:, -1].sum() < samples.size
    same = np.isfinite(direct.speed_mps[:, -1]) == moved.arrived[:, -1]
    # a sample that just stops within a few cm of the point may fall either way
    near = np.abs(direct.stop_chainage_m - (nominal_m + offset_m)) < 0.05
    assert np.all(same | near)
    both = np.isfinite(direct.speed_mps[:, -1]) & moved.arrived[:, -1]
    assert np.max(np.abs(moved.speed_mps[both, -1] - direct.speed_mps[both, -1])) < 2e-3
    fast = both & (direct.speed_mps[:, -1] > 0.3) & np.isfinite(base.speed_mps[:, -1])
    assert np.max(np.abs(moved.time_s[fast, -1] - direct.time_s[fast, -1])) < 0.05
    stalled = ~moved.arrived[:, -1] & ~near
    assert np.allclose(moved.stop_chainage_m[stalled], direct.stop_chainage_m[stalled], atol=0.5)
    # the other columns are untouched
    assert np.array_equal(moved.speed_mps[:, 0], base.speed_mps[:, 0], equal_nan=True)


def test_offsets_per_sample_and_bounds() -> None:
    samples = cuts(50, 0.0)
    base = integrate_distance(profile_to(300.0), samples)
    offsets = np.linspace(-30.0, 30.0, samples.size)
    moved = shift_last_point(base, profile_to(300.0), samples, offsets, 9.81)
    for j in (0, 25, 49):
        one = SampleSet(**{k: np.atleast_1d(getattr(samples, k))[[j]] for k in SAMPLE_FIELDS})
        direct = integrate_distance(profile_to(300.0 + offsets[j]), one)
        if np.isfinite(direct.speed_mps[0, -1]) and moved.arrived[j, -1]:
            assert moved.speed_mps[j, -1] == pytest.approx(direct.speed_mps[0, -1], abs=5e-3)
    with pytest.raises(InputError, match="offsets_m"):
        shift_last_point(base, profile_to(300.0), samples, np.full(50, -250.0), 9.81)
    with pytest.raises(InputError, match="offsets_m"):
        shift_last_point(base, profile_to(300.0), samples, np.full(49, 0.0), 9.81)


SAMPLE_FIELDS = (
    "release_speed_mps",
    "mass_kg",
    "kappa",
    "frontal_area_m2",
    "drag_coefficient",
    "resistance_permille",
    "gradient_offset_permille",
    "wind_mps",
    "air_density_kgpm3",
)


def test_a_backward_shift_stays_after_the_previous_report_point() -> None:
    """Shifted back onto a flat stretch from a steep last section (where the last section's
    gradient does not hold), each sample still reaches its moved point after the previous
    report point: the guard's strict order of times along the route."""
    profile = Profile.from_arrays(
        [60.0, 40.0, 10.0], [25.0, 0.0, 40.0], ["a", "end"], [80.0, 105.0]
    )
    samples = cuts(200, 0.0)
    base = integrate_distance(profile, samples)
    moved = shift_last_point(base, profile, samples, np.full(samples.size, -24.0), 9.81)
    both = moved.arrived[:, -1] & np.isfinite(base.time_s[:, -2])
    assert both.sum() > 100
    # without the floor, a slow sample's backward running time on the steep gradient
    # would put it at the moved point before it passed the previous one
    assert np.all(moved.time_s[both, -1] > base.time_s[both, -2])
    assert np.all(moved.time_s[both, -1] <= base.time_s[both, -1])


def test_the_last_point_passed_is_the_end_of_each_samples_run() -> None:
    from hump_predictor.physics.shift import last_passed

    rng = np.random.default_rng(8)
    n, k, start = 500, 9, 2  # the first two points lie at or before the start
    count = rng.integers(0, k - start + 1, n)
    passed = np.zeros((n, k), dtype=bool)
    for i, c in enumerate(count):
        passed[i, start : start + c] = True
    anywhere, last = last_passed(passed)
    reference = k - 1 - np.argmax(passed[:, ::-1], axis=1)  # the last True of each row
    assert (count == 0).any() and (count == k - start).any()
    np.testing.assert_array_equal(anywhere, count > 0)
    np.testing.assert_array_equal(last, np.where(count > 0, reference, 0))
