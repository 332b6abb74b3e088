"""Offline replay of the stored test bags through the predictor (pure: no ROS)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.command_line import cli
from helpers.envelopes import assert_same_envelope
from hump_predictor.bags.reader import read_bag
from hump_predictor.bags.replay import CSV_HEADER, load_config, replay_offline
from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor

DATA = Path(__file__).resolve().parents[1] / "data"
ROOT = Path(__file__).resolve().parents[2]
SAMPLES = 2000  # small ensembles keep the suite quick; the benchmark uses 10,000


@pytest.fixture(scope="module")
def params(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import yaml

    data = yaml.safe_load((ROOT / "config" / "hump_predictor.yaml").read_text())
    data["hump_predictor"]["ros__parameters"]["ensemble"]["samples"] = SAMPLES
    path = tmp_path_factory.mktemp("params") / "params.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def replayed(params: Path, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("replay")
    result = replay_offline(
        DATA / "yard_mcap", params, out_bag=out / "envelopes", csv_path=out / "envelopes.csv"
    )
    return result, out


def by_hand(bag: Path, params: Path) -> tuple[list[Envelope], Predictor]:
    """The node's code path, written out: one Predictor, receive-time order, now = receive."""
    config = PredictorConfig.from_parameters(parameters_from_file(params))
    records = read_bag(bag)
    predictor = Predictor(config, records[0][1] * 1e-9)
    out = []
    for _, time_ns, value in records:
        now_s = time_ns * 1e-9
        if isinstance(value, WindSample):
            predictor.on_wind(value, now_s)
        elif isinstance(value, Occupancy):
            predictor.on_occupancy(value, now_s)
        elif isinstance(value, Release):
            outcome = predictor.on_release(value, now_s)
            if outcome.envelope is not None:
                out.append(outcome.envelope)
        elif isinstance(value, Measurement):
            updated = getattr(predictor.on_measurement(value, now_s), "updated", None)
            if updated is not None:
                out.append(updated)
    return out, predictor


def test_one_envelope_per_release_and_equal_to_a_predictor_run_by_hand(
    replayed, params: Path
) -> None:
    result, _ = replayed
    recorded = [v for _, _, v in read_bag(DATA / "yard_mcap")]
    releases = [v for v in recorded if isinstance(v, Release)]
    reports = [v for v in recorded if isinstance(v, Occupancy)]
    assert result.inputs["release"] == len(releases) >= 30
    assert result.inputs["track_occupancy"] == len(reports) > 0
    assert result.counters["wind_received"] == result.inputs["wind"]
    assert result.inputs["wind"] == sum(isinstance(v, WindSample) for v in recorded) > 0
    assert not any(
        k.startswith(("wind_rejected", "release_rejected", "occupancy_rejected"))
        for k in result.counters
    )
    # one envelope per cut at its release, one more per re-route of a cut to another track
    firsts = list(dict.fromkeys(r.cut_id for r in releases))
    reroutes = result.counters.get("reroutes", 0)
    assert result.counters["envelopes"] == len(firsts) + reroutes == len(releases)
    assert [e.cut_id for e in result.release_envelopes] == [r.cut_id for r in releases]
    last = {r.cut_id: r.destination_track for r in releases}  # the track after re-routing
    final = {e.cut_id: e.destination_track for e in result.release_envelopes}
    assert final == last and len(set(last.values())) > 1  # a multi-track day
    updated = len(result.envelopes) - len(result.release_envelopes)
    assert updated == result.counters.get("updates", 0)  # envelopes updated from measurements
    assert all(e.samples == SAMPLES for _, e in result.envelopes)
    assert {e.season for _, e in result.envelopes} == {"summer"}  # the params' season
    expected, predictor = by_hand(DATA / "yard_mcap", params)
    assert len(expected) == len(result.envelopes)
    for (_, got), want in zip(result.envelopes, expected, strict=True):
        assert_same_envelope(got, want)
    assert result.counters == dict(predictor.counters)
    names = [d.name for d in result.diagnostics]
    assert names == ["wind", "releases", "tracks", "calibration", "validation"]
    assert result.span_s == pytest.approx(
        (read_bag(DATA / "yard_mcap")[-1][1] - read_bag(DATA / "yard_mcap")[0][1]) * 1e-9
    )


def test_the_recorded_days_fill_their_tracks(replayed, params: Path) -> None:
    """Occupancy reports in the bag set each cut's coupling point; tracks fill as cuts come."""
    result, _ = replayed
    config = PredictorConfig.from_parameters(parameters_from_file(params))
    reported: set[str] = set()
    unknown = []  # per release, in order: whether its track had no report yet
    for _, _, value in read_bag(DATA / "yard_mcap"):
        if isinstance(value, Occupancy):
            reported.add(value.track)
        elif isinstance(value, Release):
            unknown.append(value.destination_track not in reported)
    envelopes = result.release_envelopes
    assert len(envelopes) == len(unknown) and any(unknown) and not all(unknown)
    for env, no_report in zip(envelopes, unknown, strict=True):
        assert bool(env.status & Status.TRACK_FILL_UNKNOWN) == no_report, env.cut_id
        route = config.yard.route(env.destination_track)
        assert route.clearance_m < env.coupling_chainage_m <= route.length_m
        assert env.chainage_name[-1] == "coupling_point"
        assert env.chainage_m[-1] == env.coupling_chainage_m
    # on some track a later cut couples nearer the crest than an earlier one: it filled
    by_track: dict[str, list[float]] = {}
    for env in envelopes:
        by_track.setdefault(env.destination_track, []).append(env.coupling_chainage_m)
    assert any(later < first for first, *rest in by_track.values() for later in rest)


def test_envelopes_are_stamped_with_the_receive_time_of_their_input(replayed) -> None:
    result, _ = replayed
    received = {
        t for _, t, v in read_bag(DATA / "yard_mcap") if isinstance(v, Release | Measurement)
    }
    assert all(t in received for t, _ in result.envelopes)
    times = [t for t, _ in result.envelopes]
    assert times == sorted(times)


def test_csv_has_the_header_and_one_row_per_envelope_and_chainage(replayed) -> None:
    result, out = replayed
    with open(out / "envelopes.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == CSV_HEADER
    assert len(rows) - 1 == sum(len(env.chainage_name) for _, env in result.envelopes)
    col = {name: i for i, name in enumerate(CSV_HEADER)}
    at = 1
    for _, env in result.envelopes:
        for j in range(len(env.chainage_name)):
            row = rows[at]
            at += 1
            assert row[col["cut_id"]] == env.cut_id
            assert row[col["destination_track"]] == env.destination_track != ""
            assert float(row[col["coupling_chainage_m"]]) == env.coupling_chainage_m
            assert float(row[col["chainage_m"]]) == env.chainage_m[j]
            assert row[col["chainage_name"]] == env.chainage_name[j]
            assert float(row[col["stamp_s"]]) == pytest.approx(env.stamp_s, abs=1e-6)
            assert (row[col["season"]], row[col["calibration_id"]]) == (
                env.season,
                env.calibration_id,
            )
            assert int(row[col["status"]]) == int(env.status)
            for i, pct in enumerate(("p05", "p50", "p95")):
                assert float(row[col[f"speed_{pct}"]]) == env.speed_mps[i, j]
                assert float(row[col[f"energy_{pct}"]]) == env.energy_j[i, j]
                text = row[col[f"time_{pct}"]]
                assert (text == "" and math.isnan(env.time_s[i, j])) or float(text) == env.time_s[
                    i, j
                ]
            assert float(row[col["arrival_probability"]]) == env.arrival_probability[j]


def test_output_bag_reads_back_equal(replayed) -> None:
    result, out = replayed
    back = read_bag(out / "envelopes", required=("envelope",))
    assert [(t, n) for t, n, _ in back] == [("/envelope", n) for n, _ in result.envelopes]
    for (_, _, got), (_, want) in zip(back, result.envelopes, strict=True):
        assert_same_envelope(got, want)


def test_the_sqlite3_bag_replays_too(params: Path, tmp_path: Path) -> None:
    result = replay_offline(
        DATA / "yard_sqlite3", params, out_bag=tmp_path / "e", storage="sqlite3"
    )
    truth = [
        json.loads(line) for line in (DATA / "yard_sqlite3.truth.jsonl").read_text().splitlines()
    ]
    assert [e.cut_id for e in result.release_envelopes] == [t["cut_id"] for t in truth]
    expected, _ = by_hand(DATA / "yard_sqlite3", params)
    for (_, got), want in zip(result.envelopes, expected, strict=True):
        assert_same_envelope(got, want)
    assert (tmp_path / "e" / "e.db3").is_file()
    assert len(read_bag(tmp_path / "e")) == len(result.envelopes)


def test_truth_sidecars_match_their_bags() -> None:
    for name in ("yard_mcap", "yard_sqlite3"):
        firsts: dict[str, tuple[int, Release]] = {}  # each cut's release (then re-routes)
        for _, t, v in read_bag(DATA / name):
            if isinstance(v, Release):
                firsts.setdefault(v.cut_id, (t, v))
        truth = [
            json.loads(line) for line in (DATA / f"{name}.truth.jsonl").read_text().splitlines()
        ]
        assert [(t["cut_id"], t["release_time_ns"], t["sequence"]) for t in truth] == [
            (v.cut_id, t, v.sequence) for t, v in firsts.values()
        ]


def test_outputs_are_checked_before_the_work(params: Path, tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    with pytest.raises(InputError, match="--out"):
        replay_offline(DATA / "yard_sqlite3", params, out_bag=tmp_path / "taken")
    with pytest.raises(InputError, match="required topic"):
        replay_offline(DATA / "yard_sqlite3", params, topics={"release": "releases"})
    with pytest.raises(InputError, match="params-file"):
        replay_offline(DATA / "yard_sqlite3", tmp_path / "missing.yaml")


def test_load_config_accepts_every_form(params: Path) -> None:
    config = load_config(params)
    assert config.ensemble.samples == SAMPLES
    assert load_config(config) is config
    assert load_config(None).ensemble.samples == 10_000
    assert load_config(dict(config.values)).ensemble.samples == SAMPLES


def test_replay_offline_command_loads_no_ros(params: Path, tmp_path: Path) -> None:
    script = (
        "import sys\n"
        "from hump_predictor.cli.main import main\n"
        f"code = main(['replay', {str(DATA / 'yard_sqlite3')!r}, '--offline', '--params', "
        f"{str(params)!r}, '--out', {str(tmp_path / 'out')!r}, '--csv', "
        f"{str(tmp_path / 'e.csv')!r}])\n"
        "ros = sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy' "
        "or m.split('.')[0].endswith('_msgs'))\n"
        "print('ROS', ros)\n"
        "sys.exit(code)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert "ROS []" in out.stdout
    assert "9 envelopes at release" in out.stdout
    assert (tmp_path / "out" / "metadata.yaml").is_file() and (tmp_path / "e.csv").is_file()


def test_replay_command_errors_exit_2_with_one_line(tmp_path: Path) -> None:
    bad = cli("replay", str(tmp_path / "nope"), "--offline")
    assert bad.returncode == 2 and "bag = " in bad.stderr and "Traceback" not in bad.stderr
    mixed = cli("replay", str(DATA / "yard_sqlite3"), "--offline", "--fast")
    assert mixed.returncode == 2 and "--fast" in mixed.stderr
    live_with_params = cli("replay", str(DATA / "yard_sqlite3"), "--params", "p.yaml")
    assert live_with_params.returncode == 2 and "--offline only" in live_with_params.stderr


def test_synth_command_writes_a_bag_and_refuses_to_overwrite(tmp_path: Path) -> None:
    out = cli(
        "synth",
        str(tmp_path / "day"),
        "--duration-s",
        "60",
        "--seasons",
        "winter",
        "--storage",
        "sqlite3",
        "--seed",
        "3",
    )
    assert out.returncode == 0, out.stderr
    assert "wrote" in out.stdout and (tmp_path / "day.truth.jsonl").is_file()
    records = read_bag(tmp_path / "day", required=("release",))
    assert any(isinstance(v, Release) for _, _, v in records)
    again = cli("synth", str(tmp_path / "day"), "--duration-s", "60")
    assert again.returncode == 2 and "does not exist yet" in again.stderr
