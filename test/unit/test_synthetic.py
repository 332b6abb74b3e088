"""The synthetic yard generator (pure core, no ROS)."""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.physics.yard import COUPLING_POINT, Yard
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.routing import plan_cut
from hump_predictor.synthetic.generator import (
    DEFAULT_RESISTANCE_PERMILLE,
    SEASONS,
    TRUTH_STEP_M,
    CutPopulation,
    OccupancyReports,
    SensorNoise,
    SortingPlan,
    TrackFillModel,
    TruthModel,
    WindModel,
    along_track_mps,
    default_config,
    default_truth,
    generate_stream,
    yard_detectors,
)
from hump_predictor.uncertainty.distributions import Gamma

START_S = 1_700_000_000.0
EXACT = SensorNoise(release_speed_std_mps=0.0, mass_rel_std=0.0, detector_speed_std_mps=0.0)
YARD = default_config().yard


@pytest.fixture(scope="module")
def hour():
    """One hour of a winter stream on the default yard."""
    return generate_stream(START_S, 3600.0, seed=11, season="winter", track_bearing_deg=75.0)


@pytest.fixture(scope="module")
def long_streams():
    """Six hours per season, to compare the true resistances empirically."""
    return {
        season: generate_stream(
            START_S, 6 * 3600.0, seed=21, season=season, wind=WindModel(period_s=10.0)
        )
        for season in ("winter", "summer")
    }


def _first_releases(stream) -> list[Release]:
    """Each cut's first release event, in release order."""
    first: dict[str, Release] = {}
    for r in stream.releases:
        first.setdefault(r.cut_id, r)
    return list(first.values())


def _counter_slope() -> PredictorConfig:
    """A one-track yard: a crest, then a 100 m counter-slope on which slow or high-resistance
    cuts stall, then the track (clearance point at 160 m, 300 m long)."""
    yard = Yard.from_mapping(
        {
            "name": "counter_slope",
            "sections": [
                {
                    "name": "crest",
                    "parent": None,
                    "length_m": 60.0,
                    "gradient_permille": 18.0,
                    "points": [{"name": "crest_exit", "kind": "detector", "at_m": 50.0}],
                },
                {
                    "name": "back",
                    "parent": "crest",
                    "length_m": 100.0,
                    "gradient_permille": -6.0,
                    "points": [{"name": "hump_back", "kind": "detector", "at_m": 90.0}],
                },
                {
                    "name": "track",
                    "parent": "back",
                    "length_m": 300.0,
                    "gradient_permille": 2.0,
                    "track": "1",
                    "points": [
                        {"name": "clearance", "kind": "clearance", "at_m": 0.0},
                        {"name": "track_mid", "kind": "detector", "at_m": 40.0},
                    ],
                },
            ],
        }
    )
    return PredictorConfig.from_parameters(defaults(), yard)


def test_same_seed_same_stream_other_seed_other_stream():
    a = generate_stream(START_S, 600.0, seed=3)
    b = generate_stream(START_S, 600.0, seed=3)
    c = generate_stream(START_S, 600.0, seed=4)
    assert len(a.events) > 600
    # repr: NaN overrides compare equal as text, and float repr is exact
    assert repr(a.events) == repr(b.events)
    assert repr(a.truth) == repr(b.truth)
    assert repr(a.tracks) == repr(b.tracks)
    assert repr(a.events) != repr(c.events)
    assert [r.speed_mps for r in a.releases] != [r.speed_mps for r in c.releases]


def test_events_sorted_and_inside_the_stream(hour):
    stamps = [e.stamp_s for e in hour.events]
    assert stamps == sorted(stamps)
    assert stamps[0] == START_S
    assert stamps[-1] <= hour.end_s
    first = _first_releases(hour)
    assert all(START_S <= r.stamp_s < START_S + 3600.0 for r in first)
    assert hour.end_s >= max(m.stamp_s for m in hour.measurements)
    assert all(START_S <= o.stamp_s <= hour.end_s for o in hour.occupancy)
    assert {type(e) for e in hour.events} == {WindSample, Occupancy, Release, Measurement}


def test_releases_every_interval_with_jitter(hour):
    gaps = np.diff([r.stamp_s for r in _first_releases(hour)])
    assert len(hour.truth) in range(178, 181)
    assert np.all(gaps > 20.0 - 2 * 4.0)
    assert np.all(gaps < 20.0 + 2 * 4.0)
    assert abs(float(np.mean(gaps)) - 20.0) < 0.5
    assert np.std(gaps) > 1.0  # jittered, not a metronome


def test_sequences_and_cut_ids(hour):
    releases = hour.releases
    assert [r.sequence for r in releases] == list(range(1, len(releases) + 1))
    first = _first_releases(hour)
    assert [r.cut_id for r in first] == [f"C{i:04d}" for i in range(1, len(first) + 1)]
    assert [t.cut_id for t in hour.truth] == [r.cut_id for r in first]


def test_wind_series(hour):
    wind = hour.wind
    stamps = np.array([w.stamp_s for w in wind])
    speed = np.array([w.speed_mps for w in wind])
    gust = np.array([w.gust_mps for w in wind])
    direction = np.array([w.direction_from_deg for w in wind])
    np.testing.assert_allclose(np.diff(stamps), 1.0)
    assert stamps[-1] >= hour.end_s - 1e-6
    assert np.all(speed >= 0.0)
    assert np.all(gust >= speed)
    assert np.any(gust > speed + 1.0)
    assert np.all((direction >= 0.0) & (direction < 360.0))
    assert 3.0 < float(np.mean(speed)) < 9.0
    assert {w.anemometer_id for w in wind} == {"anemometer_1"}
    # slow: neighbouring samples are strongly correlated
    assert np.corrcoef(speed[:-1], speed[1:])[0, 1] > 0.8


def test_wind_direction_shifts():
    """Without the fast wobble the direction moves by the shifts alone: 20-60 deg each."""
    stream = generate_stream(
        START_S,
        4 * 3600.0,
        seed=2,
        wind=WindModel(shift_rate_per_h=6.0, direction_walk_deg=0.0, direction_wobble_deg=0.0),
    )
    direction = np.array([w.direction_from_deg for w in stream.wind])
    step = np.abs((np.diff(direction) + 180.0) % 360.0 - 180.0)
    assert 5 <= int(np.sum(step >= 20.0)) <= 60
    assert np.all(step[step > 1e-9] >= 20.0 - 1e-9)
    assert np.all(step <= 60.0 + 1e-9)


def test_wind_direction_shifts_stand_out_of_the_wobble():
    """With the wobble (an OU of std W over tau), a one-period step of the wobble has std
    W sqrt(2 (1 - exp(-period / tau))): the shifts are the steps beyond 5 of those, as many as
    their rate gives, and the other steps have the wobble's step std."""
    model = WindModel(shift_rate_per_h=6.0, direction_walk_deg=0.0)
    stream = generate_stream(START_S, 4 * 3600.0, seed=2, wind=model)
    direction = np.array([w.direction_from_deg for w in stream.wind])
    step = (np.diff(direction) + 180.0) % 360.0 - 180.0
    wobble_step = model.direction_wobble_deg * math.sqrt(
        2.0 * (1.0 - math.exp(-model.period_s / model.direction_wobble_time_s))
    )
    shifts = np.abs(step) > 5.0 * wobble_step
    expected = model.shift_rate_per_h * (direction.size - 1) * model.period_s / 3600.0
    assert abs(int(shifts.sum()) - expected) < 4.0 * math.sqrt(expected)  # Poisson count
    assert np.all(np.abs(step) <= model.shift_deg[1] + 6.0 * wobble_step)
    assert np.std(step[~shifts]) == pytest.approx(wobble_step, rel=0.05)


def test_wind_wobble_and_turbulence_have_their_variance_and_time_scale():
    """The direction's wobble and the speed's turbulence, each alone, are OU processes of the
    variance and correlation time they were given (measured over 6 hours)."""
    quiet = {"direction_walk_deg": 0.0, "shift_rate_per_h": 0.0, "speed_std_mps": 0.0}
    wobbling = WindModel(
        **quiet, turbulence_std_mps=0.0, gust_rate_per_min=0.0, direction_from_deg=180.0
    )
    turbulent = WindModel(**quiet, direction_wobble_deg=0.0, gust_rate_per_min=0.0)
    for model, key, std, tau in (
        (wobbling, "direction", wobbling.direction_wobble_deg, wobbling.direction_wobble_time_s),
        (turbulent, "speed", turbulent.turbulence_std_mps, turbulent.turbulence_time_s),
    ):
        wind = generate_stream(START_S, 6 * 3600.0, seed=4, wind=model).wind
        x = np.array([w.direction_from_deg if key == "direction" else w.speed_mps for w in wind])[
            600:
        ]  # the processes start at 0: skip their first 10 minutes
        x = x - x.mean()
        lag = round(tau / model.period_s)
        assert np.std(x) == pytest.approx(std, rel=0.1), key
        rho = float(x[lag:] @ x[:-lag]) / float(x @ x)
        assert rho == pytest.approx(math.exp(-1.0), abs=0.07), key


def test_cut_mix(hour):
    truth = hour.truth
    reported = Counter(t.reported_loading for t in truth)
    assert 0.02 < reported[Loading.UNKNOWN] / len(truth) < 0.2
    assert reported[Loading.LOADED] > reported[Loading.EMPTY] > reported[Loading.UNKNOWN]
    assert all(t.true_loading in (Loading.EMPTY, Loading.LOADED) for t in truth)
    hidden = [t for t in truth if t.reported_loading is Loading.UNKNOWN]
    assert {t.true_loading for t in hidden} == {Loading.EMPTY, Loading.LOADED}
    for t in truth:
        if t.reported_loading is not Loading.UNKNOWN:
            assert t.true_loading is t.reported_loading
        per_wagon_t = t.mass_kg / t.wagon_count / 1000.0
        low, high = (55.0, 88.0) if t.true_loading is Loading.LOADED else (20.0, 27.0)
        assert low <= per_wagon_t <= high
        assert 0.4 <= t.release_speed_mps <= 1.6
        assert 12.0 * t.wagon_count <= t.length_m <= 16.0 * t.wagon_count
    counts = Counter(t.wagon_count for t in truth)
    assert set(counts) == {1, 2, 3}
    assert counts[1] > counts[2] > counts[3]


def test_overrides_only_where_reported(hour):
    for release, t in zip(_first_releases(hour), hour.truth, strict=True):
        if t.override:
            assert release.frontal_area_m2 == t.frontal_area_m2
            assert release.drag_coefficient == t.drag_coefficient
        else:
            assert math.isnan(release.frontal_area_m2)
            assert math.isnan(release.drag_coefficient)
            assert (t.frontal_area_m2, t.drag_coefficient, t.kappa) == (9.5, 1.2, 0.06)
    assert 0 < sum(t.override for t in hour.truth) < 0.2 * len(hour.truth)


def test_reported_release_and_mass_carry_sensor_noise(long_streams):
    stream = long_streams["summer"]
    pairs = list(zip(_first_releases(stream), stream.truth, strict=True))
    dv = np.array([r.speed_mps - t.release_speed_mps for r, t in pairs])
    dm = np.array([r.mass_kg / t.mass_kg - 1.0 for r, t in pairs])
    assert abs(float(np.mean(dv))) < 0.005
    assert 0.025 < float(np.std(dv)) < 0.035
    assert abs(float(np.mean(dm))) < 0.002
    assert 0.008 < float(np.std(dm)) < 0.012


def test_no_noise_reports_the_truth():
    stream = generate_stream(START_S, 300.0, seed=8, noise=EXACT)
    for release, t in zip(_first_releases(stream), stream.truth, strict=True):
        assert release.speed_mps == t.release_speed_mps
        assert release.mass_kg == t.mass_kg
    assert stream.measurements
    for m in stream.measurements:
        truth = next(t for t in stream.truth if t.cut_id == m.cut_id)
        assert m.speed_mps == truth.speed_mps[m.detector_id]
        assert m.chainage_m == truth.chainage_m[m.detector_id]


def test_truth_model_is_used(long_streams):
    """Winter resistances exceed summer ones, per true loading, close to the hidden means."""
    means = {}
    for season, stream in long_streams.items():
        for loading in (Loading.EMPTY, Loading.LOADED):
            values = [t.resistance_permille for t in stream.truth if t.true_loading is loading]
            assert len(values) > 200
            means[season, loading] = float(np.mean(values))
            expected = DEFAULT_RESISTANCE_PERMILLE[season][loading.label][0]
            assert abs(means[season, loading] - expected) < 0.1, (season, loading)
    for loading in (Loading.EMPTY, Loading.LOADED):
        assert means["winter", loading] > means["summer", loading] + 0.3
    assert means["summer", Loading.EMPTY] > means["summer", Loading.LOADED]


def test_truth_model_drives_the_speeds(long_streams):
    """The same cuts in winter (higher f_eq) arrive slower than in summer, and more of them
    stop short of their coupling point."""
    speed, arrived = {}, {}
    for season, stream in long_streams.items():
        speed[season] = np.nanmean(
            [v for t in stream.truth for n, v in t.speed_mps.items() if n.startswith("track_")]
        )
        arrived[season] = np.mean([t.arrived for t in stream.truth])
    print(f"mean speed at the track radars {speed}, share coupled {arrived}")
    assert speed["winter"] < speed["summer"] - 0.2
    assert arrived["winter"] < arrived["summer"]


def test_custom_truth_model():
    table = {
        (s, loading): Gamma(4.0, 0.1)
        for s in SEASONS
        for loading in (Loading.EMPTY, Loading.LOADED)
    }
    stream = generate_stream(START_S, 600.0, seed=1, truth=TruthModel(table))
    values = np.array([t.resistance_permille for t in stream.truth])
    assert values.size > 20
    assert abs(float(np.mean(values)) - 4.0) < 0.1


def test_retarders_act_on_the_truth_at_the_configured_exit_speeds():
    """The same cuts with the retarders at 15 m/s (free rolling) and at the defaults: the
    master retarder (60 m) brings the faster ones to 3.5 m/s; the radar before it sees the
    same speed."""
    free_config = PredictorConfig.from_parameters(
        {**defaults(), "decision.retarder_exit_speeds_mps": [15.0, 15.0, 15.0]}
    )
    free = generate_stream(START_S, 600.0, seed=3, config=free_config)
    braked = generate_stream(START_S, 600.0, seed=3)
    assert len(free.truth) == len(braked.truth) > 10
    slowed = 0
    for a, b in zip(free.truth, braked.truth, strict=True):
        assert b.speed_mps["master_radar"] == pytest.approx(a.speed_mps["master_radar"])
        after = b.speed_mps["rollability_1"]
        assert after <= a.speed_mps["rollability_1"] + 1e-9
        slowed += after < a.speed_mps["rollability_1"] - 0.1
    assert slowed > len(braked.truth) / 2


class _AnemometerWind:
    """The along-track wind [m/s] of the anemometer's samples at ``elapsed_s`` [s] since the
    release, linear between them; a WindPath for integrate_distance."""

    def __init__(self, elapsed_s: np.ndarray, along_mps: np.ndarray) -> None:
        self.elapsed_s, self.along_mps = elapsed_s, along_mps

    def initial(self) -> np.ndarray:
        return np.interp([0.0], self.elapsed_s, self.along_mps)

    def advance(self, wind_mps: np.ndarray, time_s: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        return np.interp(time_s, self.elapsed_s, self.along_mps)


def test_measurements_match_an_independent_roll(hour):
    """Re-integrate every cut on its route to its coupling point: the detectors report the
    truth + N(0, 0.05) at the route's chainages, at the release stamp + the travel time."""
    exits = default_config().decision.retarder_exit_speeds_mps
    wind = hour.wind
    wind_t = np.array([w.stamp_s for w in wind])
    along = np.array([along_track_mps(w.speed_mps, w.direction_from_deg, 75.0) for w in wind])
    by_cut: dict[str, dict[str, Measurement]] = {}
    for m in hour.measurements:
        assert m.detector_id not in by_cut.setdefault(m.cut_id, {})
        by_cut[m.cut_id][m.detector_id] = m
    residuals = []
    # the stream holds the wind until its last measurement: a cut still rolling then met a
    # wind the stream does not hold, and is left out (at most two cuts of the hour)
    rolled = [t for t in hour.truth if t.stand_stamp_s <= wind_t[-1]]
    assert len(hour.truth) - 2 <= len(rolled) <= len(hour.truth)
    for t in rolled:
        recent = (wind_t > t.release_stamp_s - 30.0) & (wind_t <= t.release_stamp_s)
        assert recent.sum() == min(30, int(np.sum(wind_t <= t.release_stamp_s)))
        wind_mps = float(np.mean(along[recent]))
        assert wind_mps == pytest.approx(t.wind_along_track_mps, abs=1e-12)
        # the cut meets the anemometer's along-track wind as it varies during its roll
        wind_path = _AnemometerWind(wind_t - t.release_stamp_s, along)
        route = YARD.route(t.destination_track)
        plan = plan_cut(route, t.free_length_m, 0.0, exits)
        assert plan.coupling_chainage_m == t.coupling_chainage_m
        run = integrate_distance(
            plan.profile,
            SampleSet(
                release_speed_mps=t.release_speed_mps,
                mass_kg=t.mass_kg,
                kappa=t.kappa,
                frontal_area_m2=t.frontal_area_m2,
                drag_coefficient=t.drag_coefficient,
                resistance_permille=t.resistance_permille,
                gradient_offset_permille=0.0,
                wind_mps=wind_path.initial(),
                air_density_kgpm3=1.225,
            ),
            step_m=TRUTH_STEP_M,
            speed_caps_mps={
                plan.index(r.name): exits[r.position] for r in route.retarders if r.position
            },
            state_dtype=np.float64,
            wind_path=wind_path,
        )
        on_route = [
            n for n in hour.detectors if n == COUPLING_POINT or n in plan.profile.chainage_names
        ]
        assert sorted(t.speed_mps) == sorted(on_route)
        for name in on_route:
            j = plan.coupling_index if name == COUPLING_POINT else plan.index(name)
            v, dt = run.speed_mps[0, j], run.time_s[0, j]
            assert t.chainage_m[name] == plan.profile.chainage_m[j]
            if not np.isfinite(v):
                assert name not in by_cut.get(t.cut_id, {})
                assert math.isnan(t.speed_mps[name])
                continue
            assert t.speed_mps[name] == pytest.approx(v, abs=1e-9)
            m = by_cut[t.cut_id][name]
            assert m.chainage_m == t.chainage_m[name]
            assert m.stamp_s == pytest.approx(t.release_stamp_s + dt, abs=1e-6)
            assert abs(m.speed_mps - v) < 5 * 0.05
            residuals.append(m.speed_mps - v)
        assert t.arrived == bool(np.isfinite(run.speed_mps[0, -1]))
        if t.arrived:
            assert t.stand_stamp_s == pytest.approx(t.release_stamp_s + run.time_s[0, -1])
    assert len(residuals) > 500
    assert abs(float(np.mean(residuals))) < 0.01
    assert 0.04 < float(np.std(residuals)) < 0.06


def test_default_detectors_sit_on_every_route(hour):
    radars = tuple(f"track_radar_{k}" for k in range(1, 9))
    exits = tuple(f"track_exit_radar_{k}" for k in range(1, 9))
    assert hour.detectors == yard_detectors(YARD)
    assert hour.detectors == (
        "master_radar",
        "rollability_1",
        "rollability_2",
        "group_radar_a",
        "group_radar_b",
        "group_exit_radar_a",
        "group_exit_radar_b",
        *radars,
        *exits,
        COUPLING_POINT,
    )
    assert {m.detector_id for m in hour.measurements} == set(hour.detectors)
    for t in hour.truth:
        route = YARD.route(t.destination_track)
        fixed = {n: c for n, c in t.chainage_m.items() if n != COUPLING_POINT}
        assert fixed == {p.name: p.chainage_m for p in route.points if p.name in hour.detectors}
        # master, two rollability, its group's and its track's radar and exit radar
        assert len(fixed) == 7
        assert t.chainage_m[COUPLING_POINT] == t.coupling_chainage_m
    only = generate_stream(START_S, 200.0, seed=1, detectors=["switch_1"])
    assert {m.detector_id for m in only.measurements} == {"switch_1"}
    assert {m.chainage_m for m in only.measurements} == {140.0}


def test_cuts_spread_over_the_tracks_by_the_sorting_plan(long_streams):
    truth = long_streams["summer"].truth
    counts = Counter(t.destination_track for t in truth)
    assert set(counts) == set(YARD.tracks)
    assert min(counts.values()) > 0.5 * len(truth) / len(YARD.tracks)
    same = np.mean(
        [a.destination_track == b.destination_track for a, b in itertools.pairwise(truth)]
    )
    assert 0.03 < same < 0.2  # plan.same_track_share 0.1, less where that track is closed
    only = generate_stream(
        START_S, 1800.0, seed=4, plan=SortingPlan(track_weights={"2": 1.0, "7": 3.0})
    )
    shares = Counter(t.destination_track for t in only.truth)
    assert set(shares) <= {"2", "7"} and shares["7"] > shares["2"] > 0


def test_rerouted_cuts_follow_the_new_track():
    stream = generate_stream(START_S, 1800.0, seed=6, plan=SortingPlan(reroute_share=0.3))
    rerouted = [t for t in stream.truth if t.planned_track != t.destination_track]
    assert 15 < len(rerouted) < 45
    by_cut: dict[str, list[Release]] = {}
    for r in stream.releases:
        by_cut.setdefault(r.cut_id, []).append(r)
    for t in stream.truth:
        events = by_cut[t.cut_id]
        assert events[0].destination_track == t.planned_track
        assert events[0].stamp_s == t.release_stamp_s
        if t.planned_track == t.destination_track:
            assert len(events) == 1 and math.isnan(t.reroute_stamp_s)
            continue
        first, again = events
        assert again.destination_track == t.destination_track
        assert again.sequence > first.sequence
        assert again.stamp_s == t.reroute_stamp_s > first.stamp_s
        assert (again.speed_mps, again.mass_kg, again.wagon_count) == (
            first.speed_mps,
            first.mass_kg,
            first.wagon_count,
        )
        # sent before the cut reaches the switch where its two routes part
        switch = YARD.parting_switch(t.planned_track, t.destination_track)
        route = YARD.route(t.destination_track)
        passed = [n for n, c in t.chainage_m.items() if c > switch.chainage_m]
        assert passed and all(
            again.stamp_s < t.release_stamp_s + t.time_s[n] for n in passed if t.time_s[n] > 0
        )
        # the truth rolled on the new track's route
        assert f"track_radar_{t.destination_track}" in t.speed_mps
        assert t.coupling_chainage_m <= route.length_m
    # the node takes every one of them for a re-route
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 200})
    predictor = Predictor(config, START_S)
    for event in stream.events:
        if isinstance(event, Release):
            predictor.on_release(event, event.stamp_s)
    assert predictor.counters["reroutes"] == len(rerouted)
    assert predictor.counters["envelopes"] == len(stream.releases)


def test_track_fill_in_the_truth(long_streams):
    """Each cut couples at its track's clearance point plus the free length it found; the
    free length then falls by the cut's length, so the coupling point moves towards the
    clearance point as the track fills; trims and pull-outs give the length back."""
    stream = long_streams["summer"]
    truth = {t.cut_id: t for t in stream.truth}
    falls = moves = 0
    for track, states in stream.tracks.items():
        route = YARD.route(track)
        usable = route.length_m - route.clearance_m
        assert states[0].stamp_s == stream.start_s
        assert 0.3 * usable <= states[0].free_length_m <= 0.9 * usable
        stamps = [s.stamp_s for s in states]
        assert stamps == sorted(stamps)
        previous = None
        for before, after in itertools.pairwise(states):
            assert 0.0 <= after.free_length_m <= usable
            if not after.cut_id:  # a trim or a pull-out: free length given back
                assert after.free_length_m >= before.free_length_m
                if after.wagons_standing == 0:
                    assert after.free_length_m == usable
                moves += 1
                previous = None
                continue
            cut = truth[after.cut_id]
            assert cut.destination_track == track
            assert cut.free_length_m == before.free_length_m
            assert after.wagons_standing == before.wagons_standing + cut.wagon_count
            assert after.stamp_s == cut.stand_stamp_s
            if cut.arrived:
                if cut.free_length_m > 35.0:  # beyond the track exit radar: not clamped
                    assert cut.coupling_chainage_m == pytest.approx(
                        route.clearance_m + cut.free_length_m
                    )
                    assert after.free_length_m == pytest.approx(
                        max(cut.free_length_m - cut.length_m, 0.0)
                    )
                    falls += 1
                if previous is not None:
                    assert cut.coupling_chainage_m <= previous.coupling_chainage_m
                previous = cut
            else:  # it stands where it stopped, its length behind it
                assert cut.stop_chainage_m < cut.coupling_chainage_m
                assert after.free_length_m == pytest.approx(
                    max(cut.stop_chainage_m - cut.length_m - route.clearance_m, 0.0)
                )
    print(f"{falls} couplings shortened their track, {moves} trims and pull-outs")
    assert falls > 200 and moves > 20
    states = stream.tracks["3"]
    for state in states:
        assert (
            stream.fill_at("3", state.stamp_s)
            == [s for s in states if s.stamp_s <= state.stamp_s][-1]
        )
    assert stream.fill_at("3", stream.start_s - 100.0) == states[0]


def test_occupancy_reports_follow_the_truth_within_their_stated_error(long_streams):
    """A report gives the free length of some instant 2-8 s before its stamp, rounded down to
    the circuits' 4 m, and the wagons standing then; each track reports every 120-300 s,
    except the reports lost."""
    stream = long_streams["summer"]
    reports = stream.occupancy
    by_track: dict[str, list[Occupancy]] = {}
    for o in reports:
        by_track.setdefault(o.track, []).append(o)
        states = stream.tracks[o.track]
        seen = [stream.fill_at(o.track, o.stamp_s - 8.0)] + [
            s for s in states if o.stamp_s - 8.0 < s.stamp_s <= o.stamp_s - 2.0
        ]
        assert o.free_length_m % 4.0 == 0.0
        assert any(
            o.free_length_m == 4.0 * math.floor(s.free_length_m / 4.0)
            and o.wagons_standing == s.wagons_standing
            for s in seen
        ), o
    assert set(by_track) == set(YARD.tracks)
    lost = 0
    for track_reports in by_track.values():
        gaps = np.diff([o.stamp_s for o in track_reports])
        period = float(gaps.min())
        assert 120.0 - 1e-6 <= period <= 300.0 + 1e-6
        steps = gaps / period
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
        lost += int(np.sum(np.round(steps) - 1))
    expected = sum(len(r) for r in by_track.values())
    print(f"{len(reports)} occupancy reports, {lost} lost")
    assert 0.02 * expected < lost < 0.5 * expected
    assert any(np.diff([o.stamp_s for o in r]).max() > 900.0 for r in by_track.values())


def test_reports_exact_and_complete_when_asked():
    reports = OccupancyReports(
        lag_s=(0.0, 0.0), step_m=0.0, missed_share=0.0, outage_rate_per_h=0.0
    )
    stream = generate_stream(START_S, 1800.0, seed=9, reports=reports)
    for o in stream.occupancy:
        state = stream.fill_at(o.track, o.stamp_s)
        assert (o.free_length_m, o.wagons_standing) == (
            state.free_length_m,
            state.wagons_standing,
        )


def test_no_measurement_after_a_stall():
    config = _counter_slope()
    stream = generate_stream(
        START_S,
        3600.0,
        seed=5,
        season="winter",
        config=config,
        fill=TrackFillModel(initial_free_share=(0.9, 0.9)),
    )
    assert stream.detectors == ("crest_exit", "hump_back", "track_mid", COUPLING_POINT)
    stalled = [t for t in stream.truth if not t.arrived]
    assert 5 < len(stalled) < len(stream.truth) - 5
    assert any(t.stop_chainage_m < 150.0 for t in stalled)
    assert any(t.stop_chainage_m > 150.0 for t in stalled)
    seen: dict[str, set[str]] = {}
    for m in stream.measurements:
        seen.setdefault(m.cut_id, set()).add(m.detector_id)
    for t in stream.truth:
        reached = {
            name
            for name, pos in t.chainage_m.items()
            if math.isnan(t.stop_chainage_m) or pos < t.stop_chainage_m
        }
        assert seen.get(t.cut_id, set()) == reached, t.cut_id
        assert {n for n, v in t.speed_mps.items() if math.isfinite(v)} == reached
        if not t.arrived:
            assert COUPLING_POINT not in seen.get(t.cut_id, set())
            assert math.isnan(t.speed_mps[COUPLING_POINT])


def test_truth_sidecar(tmp_path):
    stream = generate_stream(START_S, 1200.0, seed=5, season="winter")
    path = tmp_path / "truth.jsonl"
    stream.to_jsonl(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(stream.truth) > 0
    records = [json.loads(line) for line in lines]
    assert records == stream.truth_records()
    first = records[0]
    assert set(first) >= {
        "cut_id",
        "season",
        "true_loading",
        "reported_loading",
        "resistance_permille",
        "release_speed_mps",
        "mass_kg",
        "wind_along_track_mps",
        "destination_track",
        "coupling_chainage_m",
        "arrived",
        "speed_mps",
        "chainage_m",
    }
    assert first["season"] == "winter"
    assert first["true_loading"] in ("empty", "loaded")
    assert {r["destination_track"] for r in records} <= set(YARD.tracks)
    assert any(r["speed_mps"][COUPLING_POINT] is None and r["arrived"] is False for r in records)
    assert all(r["stop_chainage_m"] is None for r in records if r["arrived"])


@pytest.mark.parametrize(
    ("speed", "direction_from", "bearing", "expected"),
    [
        (5.0, 0.0, 180.0, 5.0),  # heading south, wind from the north: from behind
        (5.0, 180.0, 180.0, -5.0),  # wind from where the cut is heading
        (5.0, 90.0, 180.0, 0.0),  # crosswind
        (4.0, 270.0, 180.0, 0.0),
        (4.0, 350.0, 10.0, -4.0 * math.cos(math.radians(20.0))),
        (0.0, 123.0, 45.0, 0.0),
    ],
)
def test_along_track_sign_convention(speed, direction_from, bearing, expected):
    value = along_track_mps(speed, direction_from, bearing)
    assert isinstance(value, float)
    assert value == pytest.approx(expected, abs=1e-12)


def test_along_track_is_vectorised():
    values = along_track_mps(np.array([2.0, 3.0, 4.0]), np.array([0.0, 90.0, 180.0]), 180.0)
    assert isinstance(values, np.ndarray)
    np.testing.assert_allclose(values, [2.0, 0.0, -4.0], atol=1e-12)


def test_default_truth_numbers():
    truth = default_truth()
    assert truth.distribution("winter", Loading.LOADED) == Gamma(1.9, 0.35)
    assert truth.distribution("summer", "empty") == Gamma(1.9, 0.6)
    assert truth.distribution("winter", "empty").mean > truth.distribution("autumn", "empty").mean
    with pytest.raises(InputError) as err:
        truth.distribution("winter", Loading.UNKNOWN)
    assert err.value.field == "loading"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": math.nan}, "duration_s"),
        ({"start_s": -1.0}, "start_s"),
        ({"season": "monsoon"}, "season"),
        ({"track_bearing_deg": 360.0}, "track_bearing_deg"),
        ({"release_interval_s": -5.0}, "release_interval_s"),
        ({"release_interval_s": 10.0, "release_jitter_s": 5.0}, "release_jitter_s"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"detectors": ["nowhere"]}, "detectors"),
        ({"detectors": []}, "detectors"),
        ({"detectors": ["master_radar", "master_radar"]}, "detectors"),
        ({"plan": SortingPlan(track_weights={"9": 1.0})}, "plan.track_weights"),
        ({"plan": SortingPlan(track_weights={"1": 0.0})}, "plan.track_weights"),
        ({"wind_window_s": 0.0}, "wind_window_s"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, field):
    args = {"start_s": START_S, "duration_s": 60.0, **kwargs}
    with pytest.raises(InputError) as err:
        generate_stream(args.pop("start_s"), args.pop("duration_s"), **args)
    assert err.value.field == field
    assert field in str(err.value)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (
            lambda: CutPopulation(loaded_fraction=0.9),
            "cuts.loaded_fraction + empty_fraction + unknown_fraction",
        ),
        (lambda: CutPopulation(release_speed_mps=(1.6, 0.4)), "cuts.release_speed_mps[1]"),
        (
            lambda: CutPopulation(loaded_mass_per_wagon_kg=(55.0, 88.0)),
            "cuts.loaded_mass_per_wagon_kg[0]",
        ),
        (lambda: CutPopulation(wagon_length_m=(0.014, 0.016)), "cuts.wagon_length_m[0]"),
        (lambda: WindModel(period_s=0.0), "wind.period_s"),
        (lambda: WindModel(mean_speed_mps=-1.0), "wind.mean_speed_mps"),
        (lambda: SensorNoise(mass_rel_std=0.5), "noise.mass_rel_std"),
        (lambda: SensorNoise(detector_speed_std_mps=math.inf), "noise.detector_speed_std_mps"),
        (lambda: TruthModel({}), "truth.resistance_permille[winter, empty]"),
        (lambda: SortingPlan(same_track_share=1.5), "plan.same_track_share"),
        (lambda: SortingPlan(reroute_at=(0.5, 1.0)), "plan.reroute_at[1]"),
        (lambda: SortingPlan(track_weights={"1": -1.0}), "plan.track_weights[1]"),
        (lambda: TrackFillModel(initial_free_share=(0.9, 0.3)), "fill.initial_free_share[1]"),
        (lambda: TrackFillModel(pull_after_s=0.0), "fill.pull_after_s"),
        (lambda: OccupancyReports(missed_share=1.0), "reports.missed_share"),
        (lambda: OccupancyReports(period_s=(300.0, 120.0)), "reports.period_s[1]"),
        (lambda: OccupancyReports(step_m=-4.0), "reports.step_m"),
    ],
)
def test_bad_models_name_the_field(build, field):
    with pytest.raises(InputError) as err:
        build()
    assert err.value.field == field


def test_a_short_stream_without_releases():
    stream = generate_stream(START_S, 5.0, seed=0)
    assert stream.releases == [] and stream.truth == [] and stream.measurements == []
    assert [w.stamp_s for w in stream.wind] == [START_S + k for k in range(6)]
    assert all(len(states) == 1 for states in stream.tracks.values())
