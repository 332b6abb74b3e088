"""hump_predictor_node in its own process, driven over real DDS on loopback."""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

from helpers.params import write_params
from helpers.processes import node_argv
from helpers.releases import release
from hump_predictor.interface import envelope_from_msg, to_message
from hump_predictor.params.config import DEFAULT_YARD_FILE, PredictorConfig, parameters_from_file
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import Status
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.service.predictor import Predictor

SAMPLES = 2000  # small ensembles keep the suite quick; the figures use 10,000


@pytest.fixture
def params(tmp_path: Path) -> Path:
    # unlocked: these tests switch seasons and load season files at runtime
    return write_params(
        tmp_path / "params.yaml", {"ensemble.samples": SAMPLES, "calibration.locked": False}
    )


@pytest.fixture
def node(ros, params: Path):
    process = NodeProcess(params)
    client = YardClient()
    try:
        client.wait_for_node()
        yield process, client
    finally:
        client.close()
        process.stop()


@pytest.fixture
def open_node(ros, tmp_path: Path):
    """The node in the explicit unauthenticated mode, fed by an unsigned client: for the
    predictor's own checks (stamps, duplicates, sequence gaps), which the authentication
    checks (test/dds/test_security_auth.py) would otherwise answer first."""
    params = write_params(
        tmp_path / "open.yaml",
        {"ensemble.samples": SAMPLES, "security.require_authentication": False},
    )
    process = NodeProcess(params)
    client = YardClient(signing_key="")
    try:
        client.wait_for_node()
        yield process, client
    finally:
        client.close()
        process.stop()


def now_s() -> float:
    return time.time()


def publish_wind(client: YardClient, start: float, count: int = 20) -> list[WindSample]:
    samples = [
        WindSample(start + i, "anemometer_1", 4.0 + 0.1 * i, 10.0 * i, 6.0 + 0.1 * i)
        for i in range(count)
    ]
    for sample in samples:
        client.wind_pub.publish(to_message(sample, MESSAGES))
        client.spin_for(0.01)
    client.spin_for(0.3)
    return samples


def expected(
    params: Path,
    winds: list[WindSample],
    releases: list[Release],
    changes: list[dict] | None = None,
) -> list:
    """The core's envelopes for the same inputs, configuration and seed."""
    config = PredictorConfig.from_parameters(parameters_from_file(params))
    predictor = Predictor(config, now_s())
    for w in winds:
        predictor.on_wind(w, w.stamp_s + 1)
    out = []
    for i, r in enumerate(releases):
        if changes and changes[i]:
            predictor.reconfigure(predictor.config.updated(changes[i]))
        out.append(predictor.on_release(r, r.stamp_s + 1).envelope)
    return out


def test_one_envelope_per_valid_release_equal_to_the_core(node, params: Path) -> None:
    _, client = node
    t0 = now_s() - 30
    winds = publish_wind(client, t0)
    releases = [
        release(i + 1, t0 + 20 + i, loading=loading)
        for i, loading in enumerate([Loading.LOADED, Loading.EMPTY, Loading.UNKNOWN])
    ]
    for r in releases:
        client.release_pub.publish(to_message(r, MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) >= 3)
    client.spin_for(0.5)
    assert len(client.envelopes) == 3
    ours = expected(params, winds, releases)
    for msg, core in zip(client.envelopes, ours, strict=True):
        got = envelope_from_msg(msg)
        assert got.cut_id == core.cut_id and got.samples == SAMPLES
        np.testing.assert_array_equal(got.speed_mps, core.speed_mps)
        np.testing.assert_array_equal(got.time_s, core.time_s)
        np.testing.assert_array_equal(got.energy_j, core.energy_j)
        np.testing.assert_array_equal(got.arrival_probability, core.arrival_probability)
        assert got.status == core.status
        assert got.wind_along_track_mps == pytest.approx(core.wind_along_track_mps)
        assert got.stamp_s == pytest.approx(core.stamp_s, abs=1e-6)
    assert Status(client.envelopes[2].status) & Status.LOADING_UNKNOWN_PRIOR
    assert not Status(client.envelopes[0].status) & (Status.WIND_MISSING | Status.WIND_STALE)


def test_missing_then_stale_wind_is_flagged_and_uses_the_fallback(node) -> None:
    _, client = node
    t = now_s()
    client.release_pub.publish(to_message(release(1, t), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 1)
    missing = envelope_from_msg(client.envelopes[0])
    assert missing.status & Status.WIND_MISSING
    old = [WindSample(t - 200 + i, "a", 5.0, 0.0) for i in range(3)]
    for w in old:
        client.wind_pub.publish(to_message(w, MESSAGES))
    client.spin_for(0.3)
    client.release_pub.publish(to_message(release(2, now_s()), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 2)
    stale = envelope_from_msg(client.envelopes[1])
    assert stale.status & Status.WIND_STALE and not stale.status & Status.WIND_MISSING
    # the fallback is wide: the spread is far larger than with a measured calm wind
    assert stale.speed_mps[2, 0] - stale.speed_mps[0, 0] > 0.1


def test_season_switch_changes_only_the_following_releases(node) -> None:
    _, client = node
    t = now_s()
    client.release_pub.publish(to_message(release(1, t), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 1)
    result = client.set_parameters({"calibration.active_season": "winter"})
    assert result.successful, result.reason
    client.release_pub.publish(to_message(release(2, t + 1), MESSAGES))
    client.release_pub.publish(to_message(release(3, t + 2), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 3)
    seasons = [(e.season, e.calibration_id) for e in client.envelopes]
    assert seasons == [
        ("summer", "default-summer"),
        ("winter", "default-winter"),
        ("winter", "default-winter"),
    ]
    # winter resistance is higher: the loaded cut is slower where nothing has braked it yet,
    # at the master retarder's entry (downstream each envelope assumes its own advice, and
    # the coupling points differ: the second cut couples on the first)
    at = list(client.envelopes[0].chainage_name).index("master_retarder")
    assert client.envelopes[1].speed_p50[at] < client.envelopes[0].speed_p50[at]


def test_rejected_batches_leave_every_value_unchanged(node) -> None:
    _, client = node
    names = [
        "calibration.summer.loaded_resistance_mean_permille",
        "ensemble.samples",
        "calibration.active_season",
        "wind.window_s",
        "track_bearing_deg",
        "yard.file",
    ]
    before = client.parameters(names)
    bad_batches = [
        {"ensemble.samples": 5000, "calibration.summer.loaded_resistance_mean_permille": 0.0013},
        {"calibration.active_season": "monsoon"},
        {"wind.window_s": float("nan")},
        {"ensemble.samples": 5000, "calibration.summer.loaded_resistance_std_permille": -1.0},
        {"track_bearing_deg": 90.0},
        {"calibration.file": "/nonexistent/season.yaml"},
        {"calibration.file": ["a"]},  # once crashed the node inside rclpy's service
        {"calibration.file": "/"},
        {"yard.file": str(Path(__file__).resolve())},  # read at configure only
    ]
    reasons = []
    for batch in bad_batches:
        result = client.set_parameters(batch)
        assert not result.successful, batch
        reasons.append(result.reason)
    assert client.parameters(names) == before
    assert "looks like 1.3 permille given as a ratio" in reasons[0]
    assert "monsoon" in reasons[1]
    assert "read-only" in reasons[4]
    assert "/nonexistent/season.yaml" in reasons[5]
    assert "read-only" in reasons[8]
    # an integer for a double is accepted as the same number
    ok = client.set_parameters({"wind.window_s": 45})
    assert ok.successful, ok.reason
    assert client.parameters(["wind.window_s"])["wind.window_s"] == 45.0


def next_calibration_id(client: YardClient) -> str:
    """The calibration_id stamped on the envelope of a release published now."""
    client.release_pub.publish(to_message(release(1, now_s()), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 1)
    return client.envelopes[0].calibration_id


def test_season_file_loaded_through_a_parameter(node, tmp_path: Path) -> None:
    _, client = node
    season = tmp_path / "winter.yaml"
    season.write_text(
        yaml.safe_dump(
            {
                "season": "winter",
                "calibration_id": "yard-2026-winter-v2",
                "empty": {"resistance_mean_permille": 3.1, "resistance_std_permille": 0.9},
                "loaded": {"resistance_mean_permille": 2.0, "resistance_std_permille": 0.5},
            }
        )
    )
    result = client.set_parameters(
        {"calibration.file": str(season), "calibration.active_season": "winter"}
    )
    assert result.successful, result.reason
    values = client.parameters(
        ["calibration.winter.calibration_id", "calibration.winter.empty_resistance_mean_permille"]
    )
    assert values == {
        "calibration.winter.calibration_id": "yard-2026-winter-v2",
        "calibration.winter.empty_resistance_mean_permille": 3.1,
    }
    assert next_calibration_id(client) == "yard-2026-winter-v2"


def test_a_file_written_by_calibrate_is_accepted_through_set_parameters(
    node, tmp_path: Path
) -> None:
    """The season file ``hump-predictor calibrate`` writes (same writer) loads into the node."""
    from hump_predictor.params.season import SeasonCalibration, write_season_file
    from hump_predictor.uncertainty.distributions import Gamma

    _, client = node
    path = tmp_path / "season_summer.yaml"
    write_season_file(
        SeasonCalibration("summer", "calibrated-summer", Gamma(1.88, 0.58), Gamma(1.31, 0.30)),
        path,
        {"split": {"by": "day"}},
    )
    result = client.set_parameters({"calibration.file": str(path)})
    assert result.successful, result.reason
    values = client.parameters(
        ["calibration.summer.calibration_id", "calibration.summer.loaded_resistance_std_permille"]
    )
    assert values == {
        "calibration.summer.calibration_id": "calibrated-summer",
        "calibration.summer.loaded_resistance_std_permille": 0.30,
    }
    assert next_calibration_id(client) == "calibrated-summer"


def test_bad_messages_are_counted_and_do_not_crash_the_node(open_node) -> None:
    process, client = open_node
    t = now_s()
    bad_releases = [
        release(1, t, speed_mps=math.nan),
        release(2, t, mass_kg=68.0),  # tonnes given as kg
        release(3, t, cut_id=""),
        release(4, t + 3600),  # an hour in the future
        release(5, t, frontal_area_m2=-1.0),
        release(10, t, destination_track="99"),
        release(11, t, destination_track=""),
    ]
    for r in bad_releases:
        client.release_pub.publish(to_message(r, MESSAGES))
    good = release(6, t)
    client.release_pub.publish(to_message(good, MESSAGES))
    client.release_pub.publish(to_message(good, MESSAGES))  # duplicate
    client.release_pub.publish(to_message(release(9, t + 1), MESSAGES))  # sequence gap 7-8
    client.wind_pub.publish(to_message(WindSample(t, "a", -3.0, 0.0), MESSAGES))
    client.wind_pub.publish(to_message(WindSample(t, "a", math.nan, 0.0), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 2)
    # a detector sees the cut after its release was predicted, as in the yard
    client.measure_pub.publish(to_message(Measurement(t, "NOPE", "d", 60.0, 4.0), MESSAGES))
    client.measure_pub.publish(to_message(Measurement(t, "C6", "d", 60.0, 4.1), MESSAGES))

    def counted() -> bool:
        diag = client.diagnostic_values()
        rel = diag.get("hump_predictor: releases", {})
        return rel.get("measurements_scored") == "1"

    assert client.spin_until(counted, 10.0)
    diag = client.diagnostic_values()
    rel = diag["hump_predictor: releases"]
    for reason in (
        "non_finite",
        "bad_mass",
        "bad_cut_id",
        "future_stamp",
        "bad_frontal_area",
        "duplicate",
    ):
        assert rel[f"release_rejected.{reason}"] == "1", reason
    assert rel["release_rejected.unknown_track"] == "2"
    assert rel["sequence_gaps"] == "1" and rel["sequence_missing"] == "2"
    assert rel["level"] == "1"  # WARN: a gap in the release sequence
    assert rel["measurement_rejected.unknown_cut"] == "1"
    wind = diag["hump_predictor: wind"]
    assert wind["wind_rejected.negative_speed"] == "1" and wind["wind_rejected.non_finite"] == "1"
    validation = diag["hump_predictor: validation"]
    assert validation["summer.loaded.n"] == "1"
    assert diag["hump_predictor: calibration"]["calibration_id"] == "default-summer"
    assert rel["hardware_id"] == "/hump_predictor"
    assert process.alive()


def test_inactive_node_publishes_nothing(node) -> None:
    _, client = node
    assert client.transition("deactivate")
    assert client.state() == "inactive"
    client.spin_for(1.5)
    seen = len(client.diagnostics)
    client.release_pub.publish(to_message(release(1, now_s()), MESSAGES))
    client.spin_for(2.0)
    assert client.envelopes == [] and len(client.diagnostics) == seen
    assert client.transition("activate")
    client.release_pub.publish(to_message(release(2, now_s()), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 1)
    assert client.envelopes[0].cut_id == "C2"  # the inactive-time release left no trace


def test_late_joining_display_gets_the_latest_envelopes(node) -> None:
    _, client = node
    t = now_s()
    for i in range(3):
        client.release_pub.publish(to_message(release(i + 1, t + i), MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) == 3)
    late = YardClient("late_display")
    try:
        assert late.spin_until(lambda: len(late.envelopes) == 3, 10.0)
        assert [e.cut_id for e in late.envelopes] == ["C1", "C2", "C3"]
    finally:
        late.close()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_clean_shutdown_exits_zero(ros, params: Path, sig: int) -> None:
    process = NodeProcess(params)
    client = YardClient("shutdown_probe")
    try:
        client.wait_for_node()
    except TimeoutError:
        process.stop(signal.SIGKILL)
        raise
    finally:
        client.close()
    code, output = process.stop(sig)
    assert code == 0, output
    assert "Traceback" not in output


@pytest.mark.parametrize(
    ("override", "fragment"),
    [
        ({"calibration.summer.loaded_resistance_mean_permille": 0.0013}, "given as a ratio"),
        ({"track_bearing_deg": 180}, "write 180.0"),
        ({"calibration.active_season": "monsoon"}, "one of the calibrated seasons"),
        ({"decision.retarder_exit_speeds_mps": [4.5, 3.0]}, "decision.retarder_exit_speeds_mps"),
        ({"yard.file": "/nonexistent/yard.yaml"}, "yard.file = '/nonexistent/yard.yaml' [file]"),
    ],
)
def test_bad_parameter_file_refuses_to_start(
    tmp_path: Path, override: dict, fragment: str
) -> None:
    params = write_params(tmp_path / "bad.yaml", override)
    out = subprocess.run(
        node_argv(params),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert "refusing to start" in out.stderr and fragment in out.stderr
    assert "Traceback" not in out.stderr


def _yard_section(data: dict, name: str) -> dict:
    return next(s for s in data["yard"]["sections"] if s["name"] == name)


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (
            lambda d: _yard_section(d, "hump").update(gradient_permille=0.018),
            "section hump.gradient_permille = 0.018 [permille] rejected: expected per mille, "
            "not a ratio",
        ),
        (
            lambda d: _yard_section(d, "fan_b2").update(length_m=-70.0),
            "section fan_b2.length_m = -70.0 [m] rejected",
        ),
        (
            lambda d: _yard_section(d, "bundle_b").update(parent="nowhere"),
            "section bundle_b.parent = 'nowhere' [-] rejected: expected one of the sections",
        ),
        (
            lambda d: _yard_section(d, "track_5").pop("track"),
            "section track_5.track = None [-] rejected: expected a track name",
        ),
        (
            lambda d: _yard_section(d, "fan_a1").update(parent="entry_1"),
            "yard.sections = ['fan_a1', 'entry_1', 'track_1', 'entry_2', 'track_2'] [-] "
            "rejected: expected a tree: these sections form a cycle",
        ),
    ],
    ids=["ratio_gradient", "negative_length", "no_parent", "leaf_without_track", "cycle"],
)
def test_bad_yard_file_refuses_to_start(tmp_path: Path, edit, fragment: str) -> None:
    """The yard is validated as a whole at start-up: exit 2, one line naming the file, the
    element, its value and its unit."""
    data = yaml.safe_load(DEFAULT_YARD_FILE.read_text())
    edit(data)
    yard = tmp_path / "yard.yaml"
    yard.write_text(yaml.safe_dump(data))
    params = write_params(tmp_path / "params.yaml", {"yard.file": str(yard)})
    out = subprocess.run(
        node_argv(params),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith(f"hump_predictor_node: refusing to start: yard.file {str(yard)!r}")
    assert fragment in lines[0]


def test_a_synthetic_stream_replayed_over_dds(node, tmp_path: Path) -> None:
    """synth-stream in a third process: every release and re-route answered, on the truth's
    track; every reading received and scored; every occupancy report taken."""
    _, client = node
    truth = tmp_path / "truth.jsonl"
    stream = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hump_predictor.ros.stream",
            "--duration-s",
            "200",
            "--rate",
            "20",
            "--seed",
            "5",
            "--release-interval-s",
            "15",
            "--truth-out",
            str(truth),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # keep spinning while it publishes: a KEEP_LAST queue unread would drop envelopes
        assert client.spin_until(lambda: stream.poll() is not None, 120.0)
    finally:
        if stream.poll() is None:
            stream.kill()
    out, err = stream.communicate()
    assert stream.returncode == 0, err
    reports = int(re.search(r"(\d+) occupancy reports", out).group(1))
    assert reports > 0
    records = [json.loads(line) for line in truth.read_text().splitlines()]
    cuts = {r["cut_id"] for r in records}
    assert len(cuts) >= 10
    assert client.spin_until(lambda: {e.cut_id for e in client.envelopes} >= cuts, 30.0)
    client.spin_for(1.0)
    at_release = [
        e for e in client.envelopes if not Status(e.status) & Status.UPDATED_FROM_MEASUREMENT
    ]
    updated = [e for e in client.envelopes if Status(e.status) & Status.UPDATED_FROM_MEASUREMENT]
    # one per release event, no duplicate: a re-routed cut has a second, for its new track
    events = Counter(r["cut_id"] for r in records)
    events.update(r["cut_id"] for r in records if r["reroute_stamp_s"] is not None)
    assert Counter(e.cut_id for e in at_release) == events
    assert len(events) < sum(events.values())  # the stream re-routes some cuts
    last = {e.cut_id: e.destination_track for e in at_release}
    assert last == {r["cut_id"]: r["destination_track"] for r in records}
    assert len(set(last.values())) > 1
    assert updated and {e.cut_id for e in updated} <= cuts  # and the online updates
    readings = sum(
        sum(1 for v in r["speed_mps"].values() if v is not None and math.isfinite(v))
        for r in records
    )

    def received() -> bool:
        rel = client.diagnostic_values().get("hump_predictor: releases", {})
        return int(rel.get("measurements_received", "0")) == readings

    assert client.spin_until(received, 15.0)

    def scored() -> bool:
        rel = client.diagnostic_values().get("hump_predictor: releases", {})
        return int(rel.get("measurements_scored", "0")) == readings

    assert client.spin_until(scored, 15.0)
    diagnostics = client.diagnostic_values()
    validation = diagnostics["hump_predictor: validation"]
    counts = {k: int(v) for k, v in validation.items() if k.endswith(".n")}
    # scored once per season and loading, and once per route group (group retarder)
    assert sum(v for k, v in counts.items() if not k.startswith("group.")) == readings
    groups = {k: v for k, v in counts.items() if k.startswith("group.")}
    assert sum(groups.values()) == readings and len(groups) > 1
    tracks = diagnostics["hump_predictor: tracks"]
    assert tracks["occupancy_received"] == str(reports)
    assert not any(k.startswith("occupancy_rejected") for k in tracks)


def test_envelope_carries_the_advice_of_every_retarder_and_an_update_recomputes_it(
    node,
) -> None:
    # issue 13 over DDS: one advice entry per retarder on the route, in route order; a reading
    # at the track retarder's radar re-advises that retarder (from the posterior) and keeps
    # the advice of the retarders the cut has passed
    _, client = node
    t0 = now_s() - 30
    publish_wind(client, t0)
    cut = release(1, t0 + 25, destination_track="4", speed_mps=1.2)
    client.release_pub.publish(to_message(cut, MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) >= 1)
    first = client.envelopes[0]
    route = PredictorConfig.from_parameters(defaults()).yard.route("4")
    names = [r.name for r in route.retarders]
    assert list(first.retarder_name) == names and len(names) == 3
    np.testing.assert_array_equal(first.retarder_chainage, [r.chainage_m for r in route.retarders])
    for field in (
        "exit_speed_advice",
        "retarder_energy_removed_p50",
        "retarder_energy_removed_p95",
    ):
        values = np.asarray(getattr(first, field))
        assert values.shape == (3,) and np.all(np.isfinite(values)), field
    low, high = np.asarray(first.exit_speed_low), np.asarray(first.exit_speed_high)
    # a window is open (both ends, advice inside) or empty (NaN at both ends, and flagged)
    assert np.array_equal(np.isnan(low), np.isnan(high))
    open_ = ~np.isnan(low)
    assert np.all(low[open_] <= np.asarray(first.exit_speed_advice)[open_] + 1e-9)
    assert np.all(np.asarray(first.exit_speed_advice)[open_] <= high[open_] + 1e-9)
    if not open_.all():
        assert first.status & Status.NO_FEASIBLE_EXIT_SPEED
    assert first.retarder_energy_p50 == first.retarder_energy_removed_p50[0]
    # the cut's track radar reads it much slower than predicted: re-advised from the posterior
    j = list(first.chainage_name).index("track_radar_4")
    measured = 0.8 * first.speed_p50[j]
    # stamped now: the node refuses stamps from the future (the cut is faster than the clock)
    reading = Measurement(now_s(), "C1", "track_radar_4", 335.0, measured)
    client.measure_pub.publish(to_message(reading, MESSAGES))
    assert client.spin_until(lambda: len(client.envelopes) >= 2)
    updated = client.envelopes[1]
    assert updated.cut_id == "C1" and updated.status & Status.UPDATED_FROM_MEASUREMENT
    assert list(updated.retarder_name) == names
    # the master and group retarders are behind it: their advice stands
    np.testing.assert_array_equal(updated.exit_speed_advice[:2], first.exit_speed_advice[:2])
    # the track retarder's is recomputed from the posterior: the cut is slower and rolls
    # worse than expected, so it is advised no slower, and the retarder removes less energy
    assert updated.exit_speed_advice[2] >= first.exit_speed_advice[2]
    assert first.retarder_energy_removed_p50[2] > 0.0
    assert updated.retarder_energy_removed_p50[2] < first.retarder_energy_removed_p50[2]
