"""The dashboard without a browser: its model of the yard, the yard drawing, the bag player,
the read-only hub, the command line and the recorded day's verification.

The browser tier (test/browser) checks the page itself in Chromium.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from helpers.envelopes import assert_same_envelope
from helpers.releases import release
from hump_predictor.bags.reader import read_bag
from hump_predictor.bags.replay import replay_records
from hump_predictor.bags.writer import write_bag
from hump_predictor.checks import InputError
from hump_predictor.cli.dashboard import DEFAULT_BIND, DEFAULT_PORT, add_arguments
from hump_predictor.dashboard.layout import yard_layout
from hump_predictor.dashboard.player import (
    DIAGNOSTICS_PERIOD_S,
    BagPlayer,
    Diagnostics,
    Refused,
    apply_value,
    load_timeline,
    replay_with_diagnostics,
)
from hump_predictor.dashboard.process import DashboardProcess
from hump_predictor.dashboard.server import Hub, check_bind, dumps
from hump_predictor.dashboard.state import (
    FLAG_WORDS,
    YardState,
    envelope_view,
    flag_words,
)
from hump_predictor.params.config import PredictorConfig, load_yard
from hump_predictor.params.declarations import defaults
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Measurement, Occupancy, WindSample
from hump_predictor.service.predictor import Predictor

T0 = 1_790_000_000.0  # [s since epoch]
DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.fixture(scope="module")
def yard_drawing() -> dict[str, object]:
    return yard_layout(load_yard(""))


@pytest.fixture(scope="module")
def envelopes() -> list[Envelope]:
    """Envelopes of three cuts (tracks 3, 6 and 8) from the predictor, 400 samples each."""
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 400})
    predictor = Predictor(config, T0)
    out = []
    for i, track in enumerate(("3", "6", "8")):
        stamp = T0 + 20.0 * i
        outcome = predictor.on_release(release(i + 1, stamp, destination_track=track), stamp)
        assert outcome.envelope is not None, outcome.rejected
        out.append(outcome.envelope)
    return out


def state(layout: dict[str, object], **kw: object) -> YardState:
    return YardState(layout, **kw)  # type: ignore[arg-type]


# ------------------------------------------------------------------------- the model
def test_an_envelope_is_shown_with_its_own_values_and_its_flags_in_words(
    envelopes: list[Envelope],
) -> None:
    env = dataclasses.replace(
        envelopes[0],
        status=Status.WIND_STALE | Status.STALL_RISK,
        catch_up_gap_p05_s=-math.inf,
        catch_up_switch="sw1",
    )
    view = envelope_view(env)
    assert view["speed_p50_mps"] == env.speed_mps[1].tolist()
    assert view["speed_p05_mps"] == env.speed_mps[0].tolist()
    assert view["chainage_m"] == env.chainage_m.tolist()
    assert view["advice"]["name"] == list(env.advice.name)
    assert view["advice"]["advice_mps"] == [
        None if not math.isfinite(v) else v for v in env.advice.advice_mps.tolist()
    ]
    assert view["flags"] == [FLAG_WORDS[Status.WIND_STALE], FLAG_WORDS[Status.STALL_RISK]]
    assert view["warning"] is True
    # -inf gap: no number (JSON has none), and the flag that says what it means
    assert (view["catch_up_gap_p05_s"], view["catch_up_blocked"]) == (None, True)
    dumps(view)  # JSON without NaN or infinities


def test_flag_words_name_every_bit_and_unknown_bits_by_number() -> None:
    assert flag_words(0) == []
    assert flag_words(int(Status.OVERSPEED_RISK)) == ["may couple too fast"]
    assert flag_words(1 << 15)[-1] == "status bit 15"


def test_a_nan_left_in_a_patch_is_refused_rather_than_sent() -> None:
    with pytest.raises(ValueError):
        dumps({"x": math.nan})


def test_a_reading_is_placed_against_the_band_and_the_update_follows_it(
    yard_drawing: dict[str, object], envelopes: list[Envelope]
) -> None:
    s = state(yard_drawing)
    env = envelopes[0]
    s.on_envelope(env, T0)
    k = 2
    at = float(env.chainage_m[k])
    s.on_measurement(Measurement(T0 + 30, env.cut_id, "det", at, 1.234), T0 + 30)
    updated = dataclasses.replace(env, status=env.status | Status.UPDATED_FROM_MEASUREMENT)
    (patch,) = s.on_envelope(updated, T0 + 30.1)[:1]
    cut = patch["cut"]
    (reading,) = cut["readings"]
    assert reading["speed_mps"] == 1.234
    assert [reading["p05_mps"], reading["p50_mps"], reading["p95_mps"]] == [
        float(env.speed_mps[i, k]) for i in range(3)
    ]
    # the update joins the cut; its release-time envelope stays what the band shows
    assert cut["update_count"] == 1 and cut["update"]["status"] == int(updated.status)
    assert cut["envelope"]["status"] == int(env.status)


def test_a_refused_envelope_is_counted_and_never_shown(yard_drawing: dict[str, object]) -> None:
    s = state(yard_drawing)
    s.on_refused("FORGED", "unauthenticated", T0)
    (patch,) = s.on_refused("FORGED2", "unauthenticated", T0)
    assert patch["verification"]["refused"] == {"unauthenticated": 2}
    assert s.snapshot()["cuts"] == []


def test_the_oldest_cuts_go_first(yard_drawing: dict[str, object]) -> None:
    s = state(yard_drawing, max_cuts=3)
    for i in range(5):
        s.on_release(release(i + 1, T0 + i), T0 + i)
    assert list(s.cuts) == ["C3", "C4", "C5"]


def test_the_wind_panel_warns_when_the_node_says_stale(yard_drawing: dict[str, object]) -> None:
    s = state(yard_drawing)
    values = {"status": "stale", "along_track_mps": "-1.25", "sigma_mps": "2.00", "age_s": "7.5"}
    s.on_wind(WindSample(T0, "a1", 3.0, 200.0, math.nan), T0)
    (patch,) = s.on_diagnostics([("hump_predictor: wind", "WARN", "wind stale", values)], T0)
    wind = patch["wind"]
    assert (wind["level"], wind["status"]) == ("WARN", "stale")
    assert (wind["along_track_mps"], wind["sigma_mps"], wind["age_s"]) == (-1.25, 2.0, 7.5)
    assert wind["sample"]["gust_mps"] is None  # NaN: no gust reading


def test_without_diagnostics_the_wind_panel_reads_the_latest_envelope(
    yard_drawing: dict[str, object], envelopes: list[Envelope]
) -> None:
    s = state(yard_drawing)
    assert s.wind_view()["level"] == "STALE"  # nothing yet
    s.on_envelope(dataclasses.replace(envelopes[0], status=Status.WIND_MISSING), T0)
    assert (s.wind_view()["level"], s.wind_view()["status"]) == ("WARN", "missing")


def test_metrics_tracks_and_calibration_come_from_the_nodes_diagnostics(
    yard_drawing: dict[str, object],
) -> None:
    s = state(yard_drawing)
    validation = {
        "summer.loaded.n": "12",
        "summer.loaded.coverage_p05_p95": "0.917",
        "summer.loaded.bias_mps": "-0.0123",
        "summer.loaded.mae_mps": "0.0456",
        "summer.loaded.rmse_mps": "0.0600",
        "summer.loaded.detector.det1.readings": "4",
    }
    tracks = {"3.free_length_m": "250.0", "3.status": "ok", "3.pending_cuts": "2"}
    calibration = {"season": "winter", "calibration_id": "w-7"}
    (patch,) = s.on_diagnostics(
        [
            ("hump_predictor: validation", "OK", "1 classes scored", validation),
            ("hump_predictor: tracks", "OK", "tracks", tracks),
            ("hump_predictor: calibration", "OK", "season winter", calibration),
        ],
        T0,
    )
    assert patch["metrics"] == [
        {
            "class": "summer.loaded",
            "n": 12,
            "coverage": 0.917,
            "bias_mps": -0.0123,
            "mae_mps": 0.0456,
            "rmse_mps": 0.06,
        }
    ]
    assert patch["tracks"]["3"]["free_length_m"] == 250.0
    assert patch["tracks"]["3"]["pending_cuts"] == 2
    assert patch["tracks"]["1"]["source"] == "unknown"
    assert patch["calibration"]["season"] == "winter"
    assert set(patch["diagnostics"]) == {"validation", "tracks", "calibration"}
    # an occupancy report fills a track the node has not estimated
    (patch,) = s.on_occupancy(Occupancy(T0, "1", 321.5, 4), T0)
    assert (patch["tracks"]["1"]["free_length_m"], patch["tracks"]["1"]["wagons_standing"]) == (
        321.5,
        4,
    )


# ------------------------------------------------------------------------- the drawing
def test_the_yard_is_drawn_to_scale(yard_drawing: dict[str, object]) -> None:
    yard = load_yard("")
    layout = yard_drawing
    by_name = {s["name"]: s for s in layout["sections"]}  # type: ignore[attr-defined]
    for section in yard.sections:
        drawn = by_name[section.name]
        assert drawn["end_m"] - drawn["start_m"] == pytest.approx(section.length_m)
        assert drawn["polyline"][-1][0] == pytest.approx(drawn["end_m"])
        if section.parent is not None:  # it starts where its parent ends
            assert drawn["start_m"] == pytest.approx(by_name[section.parent]["end_m"])
    for track in yard.tracks:
        route = yard.route(track)
        assert layout["tracks"][track]["end_m"] == pytest.approx(route.length_m)  # type: ignore[index]
    lanes = sorted(t["lane"] for t in layout["tracks"].values())  # type: ignore[attr-defined]
    assert lanes == list(range(len(yard.tracks)))  # one lane per track, none shared
    json.dumps(layout, allow_nan=False)


# ------------------------------------------------------------------------- bag player
def player_of(yard_drawing: dict[str, object], envelopes: list[Envelope]) -> BagPlayer:
    timeline = [(int((e.stamp_s + 1.0) * 1e9), e) for e in envelopes]  # 20 s apart, first at 0 s
    return BagPlayer(timeline, lambda: state(yard_drawing, mode="bag"))  # type: ignore[arg-type]


def test_the_player_seeks_plays_pauses_and_stops_at_the_end(
    yard_drawing: dict[str, object], envelopes: list[Envelope]
) -> None:
    p = player_of(yard_drawing, envelopes)
    assert p.duration_s == pytest.approx(40.0)
    s = p.seek(25.0)
    assert list(s.cuts) == ["C1", "C2"]
    assert p.advance(s, 100.0) == []  # paused: nothing moves
    assert p.position_s == 25.0
    p.set_rate(10.0)
    p.play()
    p.advance(s, 1.0)  # 10 s of the day
    assert list(s.cuts) == ["C1", "C2"] and p.position_s == pytest.approx(35.0)
    p.advance(s, 5.0)
    assert list(s.cuts) == ["C1", "C2", "C3"]
    assert (p.position_s, p.playing) == (pytest.approx(40.0), False)  # the end: it stops
    assert list(p.seek(-5.0).cuts) == ["C1"] and p.position_s == 0.0  # clamped
    for bad in (0.0, -1.0, math.nan, 1e6):
        p.set_rate(bad)
        assert p.rate == 10.0


def test_the_hub_is_read_only_live_and_moves_only_the_player_in_bag_mode(
    yard_drawing: dict[str, object], envelopes: list[Envelope]
) -> None:
    live = Hub(state(yard_drawing))
    before = live.snapshot()
    for command in ({"control": "seek", "value": 10}, {"control": "play"}, {"x": 1}):
        live.control(command)
    assert live.snapshot() == before
    p = player_of(yard_drawing, envelopes)
    bag = Hub(p.seek(0.0), p)
    bag.control({"control": "seek", "value": 21})
    assert list(bag.state.cuts) == ["C1", "C2"]
    bag.control({"control": "rate", "value": 30})
    bag.control({"control": "play"})
    assert (p.rate, p.playing) == (30.0, True)
    bag.control({"control": "seek", "value": math.inf})  # refused: stays
    assert p.position_s == 21.0


# ------------------------------------------------------------------------- command line
def test_the_dashboard_binds_to_loopback_unless_told_otherwise() -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args([])
    assert (args.bind, args.port) == (DEFAULT_BIND, DEFAULT_PORT) == ("127.0.0.1", 8080)
    assert parser.parse_args(["--bind", "0.0.0.0"]).bind == "0.0.0.0"


@pytest.mark.parametrize(("host", "port", "field"), [("", 8080, "--bind"), ("::1", 0, "--port")])
def test_a_bad_bind_address_or_port_is_refused(host: str, port: int, field: str) -> None:
    with pytest.raises(InputError) as err:
        check_bind(host, port)
    assert err.value.field == field
    with pytest.raises(InputError):
        DashboardProcess(port, host)


# ------------------------------------------------------------------------- recorded days
def test_recorded_envelopes_are_verified_and_unsigned_ones_refused(
    tmp_path: Path, envelopes: list[Envelope], monkeypatch: pytest.MonkeyPatch
) -> None:
    bag = tmp_path / "day"
    write_bag(bag, [("envelope", int(e.stamp_s * 1e9), e) for e in envelopes])
    # with the trusted keys (the session's, from $HUMP_PREDICTOR_TRUSTED_KEYS)
    verified = load_timeline(bag)
    refused = [v for _, v in verified.entries if isinstance(v, Refused)]
    assert [r.cut_id for r in refused] == ["C1", "C2", "C3"]
    assert {r.reason for r in refused} == {"envelope unauthenticated"}
    assert "verified" in verified.verification
    # the explicit unverified mode shows them, and says so
    shown = load_timeline(bag, trusted_keys="")
    assert [v.cut_id for _, v in shown.entries if isinstance(v, Envelope)] == ["C1", "C2", "C3"]
    assert shown.verification == "recorded envelopes, not verified: no trusted keys"
    np.testing.assert_array_equal(
        next(v for _, v in shown.entries if isinstance(v, Envelope)).speed_mps,
        envelopes[0].speed_mps,
    )


def test_the_offline_replay_of_a_day_gives_the_replays_envelopes_and_diagnostics() -> None:
    records = read_bag(DATA / "yard_mcap")[:120]
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 300})
    entries = replay_with_diagnostics(records, config)
    want = replay_records(records, config)
    got = [(t, v) for t, v in entries if isinstance(v, Envelope)]
    assert [t for t, _ in got] == [t for t, _ in want.envelopes] and got
    for (_, a), (_, b) in zip(got, want.envelopes, strict=True):
        assert_same_envelope(a, b)
    diagnostics = [(t, v) for t, v in entries if isinstance(v, Diagnostics)]
    times_s = [t * 1e-9 for t, _ in diagnostics]
    assert all(b - a >= DIAGNOSTICS_PERIOD_S for a, b in itertools.pairwise(times_s))
    assert {r.name for r in diagnostics[-1][1].reports} >= {"wind", "tracks", "validation"}
    # the state reads them: the page's wind panel is the node's
    s = YardState(yard_layout(load_yard("")), mode="bag")
    for t, v in entries:
        apply_value(s, v, t * 1e-9)
    assert s.wind_view()["source"] == "node diagnostics"
