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
from hump_predictor.service.envelope import Envelope
from hump_predictor.service.events import Measurement, Release, WindSample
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
    releases = [v for _, _, v in read_bag(DATA / "yard_mcap") if isinstance(v, Release)]
    assert result.inputs["release"] == len(releases) == 30
    assert [e.cut_id for e in result.release_envelopes] == [r.cut_id for r in releases]
    assert result.counters["envelopes"] == len(releases)
    assert result.counters["wind_received"] == result.inputs["wind"] == 799
    assert not any(k.startswith(("wind_rejected", "release_rejected")) for k in result.counters)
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
    assert names == ["wind", "releases", "calibration", "validation"]
    assert result.span_s == pytest.approx(
        (read_bag(DATA / "yard_mcap")[-1][1] - read_bag(DATA / "yard_mcap")[0][1]) * 1e-9
    )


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
    chainages = len(result.envelopes[0][1].chainage_name)
    assert len(rows) - 1 == len(result.envelopes) * chainages
    col = {name: i for i, name in enumerate(CSV_HEADER)}
    for k, (_, env) in enumerate(result.envelopes):
        for j in range(chainages):
            row = rows[1 + k * chainages + j]
            assert row[col["cut_id"]] == env.cut_id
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
        releases = [(t, v) for _, t, v in read_bag(DATA / name) if isinstance(v, Release)]
        truth = [
            json.loads(line) for line in (DATA / f"{name}.truth.jsonl").read_text().splitlines()
        ]
        assert [(t["cut_id"], t["release_time_ns"], t["sequence"]) for t in truth] == [
            (v.cut_id, t, v.sequence) for t, v in releases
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
