"""The synthetic yard generator (pure core, no ROS)."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.physics.profile import Profile, default_yard
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.synthetic.generator import (
    DEFAULT_DETECTORS,
    DEFAULT_RESISTANCE_PERMILLE,
    SEASONS,
    CutPopulation,
    SensorNoise,
    TruthModel,
    WindModel,
    along_track_mps,
    default_truth,
    generate_stream,
)
from hump_predictor.uncertainty.distributions import Gamma

START_S = 1_700_000_000.0
EXACT = SensorNoise(release_speed_std_mps=0.0, mass_rel_std=0.0, detector_speed_std_mps=0.0)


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


def _counter_slope() -> Profile:
    """A crest, then a 100 m counter-slope on which slow or high-resistance cuts stall."""
    return Profile.from_arrays(
        [60.0, 100.0, 100.0],
        [18.0, -6.0, 2.0],
        ["crest_exit", "hump_back", "track_end"],
        [50.0, 150.0, 250.0],
    )


def test_same_seed_same_stream_other_seed_other_stream():
    a = generate_stream(START_S, 600.0, seed=3)
    b = generate_stream(START_S, 600.0, seed=3)
    c = generate_stream(START_S, 600.0, seed=4)
    assert len(a.events) > 600
    # repr: NaN overrides compare equal as text, and float repr is exact
    assert repr(a.events) == repr(b.events)
    assert repr(a.truth) == repr(b.truth)
    assert repr(a.events) != repr(c.events)
    assert [r.speed_mps for r in a.releases] != [r.speed_mps for r in c.releases]


def test_events_sorted_and_inside_the_stream(hour):
    stamps = [e.stamp_s for e in hour.events]
    assert stamps == sorted(stamps)
    assert stamps[0] == START_S
    assert stamps[-1] <= hour.end_s
    releases = hour.releases
    assert all(START_S <= r.stamp_s < START_S + 3600.0 for r in releases)
    assert hour.end_s >= max(m.stamp_s for m in hour.measurements)
    assert {type(e) for e in hour.events} == {WindSample, Release, Measurement}


def test_releases_every_interval_with_jitter(hour):
    gaps = np.diff([r.stamp_s for r in hour.releases])
    assert len(hour.releases) in range(178, 181)
    assert np.all(gaps > 20.0 - 2 * 4.0)
    assert np.all(gaps < 20.0 + 2 * 4.0)
    assert abs(float(np.mean(gaps)) - 20.0) < 0.5
    assert np.std(gaps) > 1.0  # jittered, not a metronome


def test_sequences_and_cut_ids(hour):
    releases = hour.releases
    assert [r.sequence for r in releases] == list(range(1, len(releases) + 1))
    assert [r.cut_id for r in releases] == [f"C{i:04d}" for i in range(1, len(releases) + 1)]
    assert [t.cut_id for t in hour.truth] == [r.cut_id for r in releases]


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
    stream = generate_stream(
        START_S, 4 * 3600.0, seed=2, wind=WindModel(shift_rate_per_h=6.0, direction_walk_deg=0.0)
    )
    direction = np.array([w.direction_from_deg for w in stream.wind])
    step = np.abs((np.diff(direction) + 180.0) % 360.0 - 180.0)
    assert 5 <= int(np.sum(step >= 20.0)) <= 60
    assert np.all(step[step > 1e-9] >= 20.0 - 1e-9)
    assert np.all(step <= 60.0 + 1e-9)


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
    counts = Counter(t.wagon_count for t in truth)
    assert set(counts) == {1, 2, 3}
    assert counts[1] > counts[2] > counts[3]


def test_overrides_only_where_reported(hour):
    for release, t in zip(hour.releases, hour.truth, strict=True):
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
    pairs = list(zip(stream.releases, stream.truth, strict=True))
    dv = np.array([r.speed_mps - t.release_speed_mps for r, t in pairs])
    dm = np.array([r.mass_kg / t.mass_kg - 1.0 for r, t in pairs])
    assert abs(float(np.mean(dv))) < 0.005
    assert 0.025 < float(np.std(dv)) < 0.035
    assert abs(float(np.mean(dm))) < 0.002
    assert 0.008 < float(np.std(dm)) < 0.012


def test_no_noise_reports_the_truth():
    stream = generate_stream(START_S, 300.0, seed=8, noise=EXACT)
    for release, t in zip(stream.releases, stream.truth, strict=True):
        assert release.speed_mps == t.release_speed_mps
        assert release.mass_kg == t.mass_kg
    assert stream.measurements
    for m in stream.measurements:
        truth = next(t for t in stream.truth if t.cut_id == m.cut_id)
        assert m.speed_mps == truth.speed_mps[m.detector_id]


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
    """The same cuts in winter (higher f_eq) arrive slower than in summer."""
    speed = {
        season: np.nanmean([t.speed_mps["coupling_point"] for t in stream.truth])
        for season, stream in long_streams.items()
    }
    assert speed["winter"] < speed["summer"] - 0.2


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


def test_retarders_act_on_the_truth_as_on_the_yards_cuts():
    free = generate_stream(START_S, 600.0, seed=3, retarder_exits_mps={})
    braked = generate_stream(START_S, 600.0, seed=3)
    assert len(free.truth) == len(braked.truth) > 10
    for a, b in zip(free.truth, braked.truth, strict=True):
        # the retarder entry itself is unchanged; past it the braked cut is slower
        assert b.speed_mps["retarder_1_entry"] == pytest.approx(a.speed_mps["retarder_1_entry"])
        if np.isfinite(b.speed_mps["switch_2"]):
            assert b.speed_mps["switch_2"] < a.speed_mps["switch_2"]
        if np.isfinite(b.speed_mps["coupling_point"]):
            assert b.speed_mps["coupling_point"] < 3.0 < a.speed_mps["coupling_point"]


def test_measurements_match_an_independent_roll(hour):
    """Re-integrate cuts with integrate_distance: detectors report truth + N(0, 0.05)."""
    profile = default_yard()
    wind = hour.wind
    wind_t = np.array([w.stamp_s for w in wind])
    along = np.array([along_track_mps(w.speed_mps, w.direction_from_deg, 75.0) for w in wind])
    by_cut: dict[str, dict[str, Measurement]] = {}
    for m in hour.measurements:
        assert m.detector_id not in by_cut.setdefault(m.cut_id, {})
        by_cut[m.cut_id][m.detector_id] = m
    residuals = []
    for t in hour.truth:
        recent = (wind_t > t.release_stamp_s - 30.0) & (wind_t <= t.release_stamp_s)
        assert recent.sum() == min(30, int(np.sum(wind_t <= t.release_stamp_s)))
        wind_mps = float(np.mean(along[recent]))
        assert wind_mps == pytest.approx(t.wind_along_track_mps, abs=1e-12)
        run = integrate_distance(
            profile,
            SampleSet(
                release_speed_mps=t.release_speed_mps,
                mass_kg=t.mass_kg,
                kappa=t.kappa,
                frontal_area_m2=t.frontal_area_m2,
                drag_coefficient=t.drag_coefficient,
                resistance_permille=t.resistance_permille,
                gradient_offset_permille=0.0,
                wind_mps=wind_mps,
                air_density_kgpm3=1.225,
            ),
            speed_caps_mps={
                profile.chainage_names.index("retarder_1_entry"): 3.5,
                profile.chainage_names.index("retarder_2_entry"): 1.6,
            },
        )
        for name in DEFAULT_DETECTORS:
            j = profile.chainage_names.index(name)
            v, dt = run.speed_mps[0, j], run.time_s[0, j]
            if not np.isfinite(v):
                assert name not in by_cut.get(t.cut_id, {})
                continue
            assert t.speed_mps[name] == pytest.approx(v, abs=1e-9)
            m = by_cut[t.cut_id][name]
            assert m.chainage_m == profile.chainage_m[j]
            assert m.stamp_s == pytest.approx(t.release_stamp_s + dt, abs=1e-6)
            assert abs(m.speed_mps - v) < 5 * 0.05
            residuals.append(m.speed_mps - v)
    assert len(residuals) > 500
    assert abs(float(np.mean(residuals))) < 0.01
    assert 0.04 < float(np.std(residuals)) < 0.06


def test_default_detectors(hour):
    assert list(hour.detectors) == list(DEFAULT_DETECTORS)
    assert {m.detector_id for m in hour.measurements} == set(DEFAULT_DETECTORS)
    only = generate_stream(START_S, 200.0, seed=1, detectors=["switch_3"])
    assert {m.detector_id for m in only.measurements} == {"switch_3"}
    assert {m.chainage_m for m in only.measurements} == {210.0}


def test_no_measurement_after_a_stall():
    stream = generate_stream(START_S, 3600.0, seed=5, season="winter", profile=_counter_slope())
    assert list(stream.detectors) == ["crest_exit", "hump_back", "track_end"]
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
            for name, pos in stream.detectors.items()
            if math.isnan(t.stop_chainage_m) or pos < t.stop_chainage_m
        }
        assert seen.get(t.cut_id, set()) == reached, t.cut_id
        assert {n for n, v in t.speed_mps.items() if math.isfinite(v)} == reached
        if not t.arrived:
            assert "track_end" not in seen.get(t.cut_id, set())
            assert math.isnan(t.speed_mps["track_end"])


def test_truth_sidecar(tmp_path):
    stream = generate_stream(START_S, 1200.0, seed=5, season="winter", profile=_counter_slope())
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
        "arrived",
        "speed_mps",
    }
    assert first["season"] == "winter"
    assert first["true_loading"] in ("empty", "loaded")
    assert any(r["speed_mps"]["track_end"] is None and r["arrived"] is False for r in records)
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
        (lambda: WindModel(period_s=0.0), "wind.period_s"),
        (lambda: WindModel(mean_speed_mps=-1.0), "wind.mean_speed_mps"),
        (lambda: SensorNoise(mass_rel_std=0.5), "noise.mass_rel_std"),
        (lambda: SensorNoise(detector_speed_std_mps=math.inf), "noise.detector_speed_std_mps"),
        (lambda: TruthModel({}), "truth.resistance_permille[winter, empty]"),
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
