"""The per-cut identification solved across cuts against the full search of each cut on its
own: every candidate of the grid rolled for one cut, on a profile with only that cut's
readings as report points (the identification before the bracketed, batched search)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hump_predictor.calibration import coasting, identification
from hump_predictor.calibration.identification import F_GRID_PERMILLE, Cut, fit_cuts
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.synthetic.days import synth_days

# The batched search shares one grid among the cuts of an ensemble (every one of their
# readings a node, so it is finer than each cut's own); the difference is the engine's
# integration error at ensemble.step_m, far below the grid's 0.025 permille spacing.
F_TOLERANCE_PERMILLE = 1e-4
RMS_TOLERANCE_MPS = 1e-5


def _full_search(cut: Cut, config: PredictorConfig) -> tuple[float, float]:
    """Every candidate of the grid rolled for ``cut`` alone, then the parabola."""
    profile, columns = identification.with_points(cut.route.profile(), cut.chainage_m)
    caps = identification.caps_for(profile, cut.route, config)
    vehicle, r = config.vehicle, cut.release
    speed = r.speed_mps if math.isnan(cut.start_speed_mps) else cut.start_speed_mps
    samples = SampleSet(
        release_speed_mps=speed,
        mass_kg=r.mass_kg,
        kappa=vehicle.kappa,
        frontal_area_m2=vehicle.frontal_area_m2
        if math.isnan(r.frontal_area_m2)
        else r.frontal_area_m2,
        drag_coefficient=vehicle.drag_coefficient
        if math.isnan(r.drag_coefficient)
        else r.drag_coefficient,
        resistance_permille=F_GRID_PERMILLE,
        gradient_offset_permille=0.0,
        wind_mps=cut.wind_mps,
        air_density_kgpm3=config.physics.air_density_kgpm3,
    )
    speeds = integrate_distance(
        profile,
        samples,
        gravity_mps2=config.physics.gravity_mps2,
        step_m=config.ensemble.step_m,
        start_chainage_m=cut.start_m,
        speed_caps_mps=caps,
    ).speed_mps[:, columns]
    sse = np.where(np.isfinite(speeds), (speeds - np.array(cut.speed_mps)) ** 2, 1e6).sum(1)
    best = int(np.argmin(sse))
    if best in (0, F_GRID_PERMILLE.size - 1):
        return math.nan, math.nan
    y0, y1, y2 = sse[best - 1 : best + 2]
    f_hat = F_GRID_PERMILLE[best]
    if y0 - 2 * y1 + y2 > 0:
        f_hat += 0.5 * (F_GRID_PERMILLE[1] - F_GRID_PERMILLE[0]) * (y0 - y2) / (y0 - 2 * y1 + y2)
    return float(f_hat), float(np.sqrt(y1 / len(cut.chainage_m)))


@pytest.fixture(scope="module")
def problems() -> tuple[PredictorConfig, list[Cut]]:
    config = PredictorConfig.from_parameters(defaults())
    made = synth_days(
        days=2,
        seasons=["winter", "summer"],
        seed=11,
        duration_s=3600.0,
        start_s=1_780_000_000.0,
        release_interval_s=30.0,
    )
    cuts = []
    for run in coasting.runs_from_events(made.events, config):
        if run.track not in config.yard.tracks:
            continue
        route = config.yard.route(run.track)
        cuts.append(coasting._cut(route, run, coasting._usable(route, run.measurements)))
    return config, cuts


def test_batched_search_equals_the_full_search_of_each_cut(problems) -> None:
    config, cuts = problems
    assert len(cuts) > 150 and len({c.route.track for c in cuts}) > 4
    f_hat, rms = fit_cuts(cuts, config)
    expected = np.array([_full_search(cut, config) for cut in cuts])
    np.testing.assert_array_equal(np.isnan(f_hat), np.isnan(expected[:, 0]))
    assert np.isfinite(f_hat).mean() > 0.9  # the comparison is about identified cuts
    ok = np.isfinite(f_hat)
    assert np.max(np.abs(f_hat[ok] - expected[ok, 0])) <= F_TOLERANCE_PERMILLE
    assert np.max(np.abs(rms[ok] - expected[ok, 1])) <= RMS_TOLERANCE_MPS


def test_a_restart_and_a_lone_cut_equal_the_full_search(problems) -> None:
    """``start_m``/``start_speed_mps`` (the survey check's roll beyond a switch), one cut at a
    time as :func:`coasting.identify` calls it."""
    config, cuts = problems
    for cut in cuts[:12]:
        beyond = [i for i, c in enumerate(cut.chainage_m) if c > 140.0]
        if not beyond:
            continue
        restart = Cut(
            cut.route,
            cut.release,
            cut.wind_mps,
            tuple(cut.chainage_m[i] for i in beyond),
            tuple(cut.speed_mps[i] for i in beyond),
            start_m=140.0,
            start_speed_mps=cut.speed_mps[beyond[0]] + 0.2,
        )
        (f_hat,), (rms,) = fit_cuts([restart], config)
        f_ref, rms_ref = _full_search(restart, config)
        assert math.isnan(f_hat) == math.isnan(f_ref)
        if math.isfinite(f_ref):
            assert abs(f_hat - f_ref) <= F_TOLERANCE_PERMILLE
            assert abs(rms - rms_ref) <= RMS_TOLERANCE_MPS


def test_edges_of_the_grid_are_not_identified(problems) -> None:
    """A cut far faster (or slower) than any candidate explains sits at an end of the grid:
    NaN, as in the full search; a cut without readings is NaN too."""
    config, cuts = problems
    cut = next(c for c in cuts if len(c.chainage_m) >= 3)
    fast = Cut(
        cut.route, cut.release, cut.wind_mps, cut.chainage_m, tuple(s + 3.0 for s in cut.speed_mps)
    )
    empty = Cut(cut.route, cut.release, cut.wind_mps, (), ())
    f_hat, rms = fit_cuts([fast, empty, cut], config)
    assert math.isnan(_full_search(fast, config)[0])
    assert np.isnan(f_hat[:2]).all() and np.isnan(rms[:2]).all()
    assert abs(f_hat[2] - _full_search(cut, config)[0]) <= F_TOLERANCE_PERMILLE


def _rolled(cut: Cut, chainage_m: tuple[float, ...], f_permille: float, config) -> np.ndarray:
    """The engine's speeds [m/s] of ``cut`` at ``chainage_m`` [m] with ``f_permille``
    [permille] (NaN where it stops short)."""
    profile, columns = identification.with_points(cut.route.profile(), chainage_m)
    vehicle = config.vehicle
    samples = SampleSet(
        release_speed_mps=cut.release.speed_mps,
        mass_kg=cut.release.mass_kg,
        kappa=vehicle.kappa,
        frontal_area_m2=vehicle.frontal_area_m2,
        drag_coefficient=vehicle.drag_coefficient,
        resistance_permille=np.array([f_permille]),
        gradient_offset_permille=0.0,
        wind_mps=cut.wind_mps,
        air_density_kgpm3=config.physics.air_density_kgpm3,
    )
    run = integrate_distance(
        profile,
        samples,
        gravity_mps2=config.physics.gravity_mps2,
        step_m=config.ensemble.step_m,
        speed_caps_mps=identification.caps_for(profile, cut.route, config),
    )
    return run.speed_mps[0, columns]


def _assert_full_search(
    cuts: list[Cut], config, rms_tolerance_mps: float = RMS_TOLERANCE_MPS
) -> np.ndarray:
    """:func:`fit_cuts` of ``cuts`` is the full search of each, f_eq [permille] within
    F_TOLERANCE_PERMILLE and the RMS residual within ``rms_tolerance_mps`` [m/s]."""
    f_hat, rms = fit_cuts(cuts, config)
    expected = np.array([_full_search(cut, config) for cut in cuts])
    np.testing.assert_array_equal(np.isnan(f_hat), np.isnan(expected[:, 0]))
    ok = np.isfinite(f_hat)
    assert np.max(np.abs(f_hat[ok] - expected[ok, 0])) <= F_TOLERANCE_PERMILLE
    assert np.max(np.abs(rms[ok] - expected[ok, 1])) <= rms_tolerance_mps
    return f_hat


def test_cuts_of_known_f_eq_across_the_grid_equal_the_full_search(problems) -> None:
    """The estimate's candidates are sparse above 6.1 permille, and a reading just past a
    retarder is rolled on from the retarder's exit: cuts of f_eq from 0.4 to 9.3 permille,
    read 4 m past each retarder and where they coupled, with noise, as the full search."""
    config, cuts = problems
    rng = np.random.default_rng(3)
    made = []
    for i, cut in enumerate(cuts[:40]):
        f_true = (0.4, 2.0, 6.6, 7.7, 9.3)[i % 5]
        points = {50.0, *(p.chainage_m + 4.0 for p in cut.route.retarders)}
        chainage = tuple(sorted(points | {c for c in cut.chainage_m if c > 345.0}))
        speed = _rolled(cut, chainage, f_true, config)
        keep = np.isfinite(speed)
        noisy = speed[keep] + rng.normal(0.0, 0.03, keep.sum())
        made.append(
            Cut(
                cut.route,
                cut.release,
                cut.wind_mps,
                tuple(np.array(chainage)[keep].tolist()),
                tuple(noisy.tolist()),
            )
        )
    f_hat = _assert_full_search(made, config)
    assert np.isfinite(f_hat).mean() > 0.9 and np.nanmax(f_hat) > 9.0


def test_a_best_at_the_edge_of_a_stop_equals_the_full_search(problems) -> None:
    """A cut read just before it stops, slower there than any candidate that reaches the
    reading explains: its best is the last candidate before those that stop short (its
    squared error jumps by STALL_PENALTY_MPS2 there), as in the full search."""
    config, cuts = problems
    made = []
    for cut in cuts[:30]:
        far = _rolled(cut, (cut.route.length_m,), 2.5, config)
        if np.isfinite(far[0]):
            continue
        # where it stops at 2.5 permille, found on a fine set of chainages
        probe = tuple(np.arange(150.0, cut.route.length_m, 1.0).tolist())
        reached = np.isfinite(_rolled(cut, probe, 2.5, config))
        chainage = (*[c for c in cut.chainage_m if c < 140.0], probe[int(reached.sum()) - 3])
        speed = _rolled(cut, chainage, 2.5, config)
        made.append(
            Cut(cut.route, cut.release, cut.wind_mps, chainage, (*speed[:-1].tolist(), 0.05))
        )
    assert len(made) > 10
    # the last reading is at 0.1-0.3 m/s, where the engine's own error is some 4e-4 m/s
    # (physics.dynamics) and differs between the batch's grid and the cut's own
    f_hat = _assert_full_search(made, config, rms_tolerance_mps=2e-3)
    assert np.all(np.abs(f_hat - 2.5) < 0.2)  # at the edge: about where it stops short
