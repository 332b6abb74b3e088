"""rosbag2 bag I/O with rosbags (pure: no ROS): round trips, atomic writes, refused bags."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sqlite3
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

from hump_predictor.bags.reader import bag_info, read_bag, read_raw
from hump_predictor.bags.records import DEFAULT_TOPICS
from hump_predictor.bags.typestore import MSG_DIR, message_factory, typestore
from hump_predictor.bags.writer import BagWriter, write_bag
from hump_predictor.checks import InputError
from hump_predictor.interface import (
    ENVELOPE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    RELEASE_TYPE,
    ROLE_TYPES,
    WIND_TYPE,
    from_message,
    stamp_ns,
    to_message,
)
from hump_predictor.params.config import DEFAULT_YARD_FILE
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import Yard
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.synthetic.days import synth_bag, truth_path_for

DATA = Path(__file__).resolve().parents[1] / "data"
STORAGES = ("mcap", "sqlite3")
T0 = 1_767_592_800.25
YARD = Yard.from_file(DEFAULT_YARD_FILE)


def envelope(cut: str, stamp_s: float, status: Status = Status.OK) -> Envelope:
    k = 3
    return Envelope(
        cut_id=cut,
        stamp_s=stamp_s,
        chainage_name=("a", "b", "c"),
        chainage_m=np.array([10.0, 60.5, 120.0]),
        speed_mps=np.array([[1.0, 2.0, 0.0], [1.5, 2.5, 0.1], [2.0, 3.0, 0.2]]),
        time_s=np.array([[1.0, 5.0, math.nan], [1.1, 5.5, math.nan], [1.2, 6.0, math.nan]]),
        energy_j=np.arange(9.0).reshape(3, k) * 1e4,
        arrival_probability=np.array([1.0, 0.97, 0.0]),
        wind_along_track_mps=-3.25,
        coupling_speed_limit_mps=1.5,
        coupling_overspeed_probability=0.125,
        retarder_energy_p50_j=1.5e5,
        retarder_energy_p95_j=2.5e5,
        catch_up_gap_p05_s=math.nan,
        season="winter",
        calibration_id="yard-2026-winter-v2",
        samples=2000,
        status=status | Status.LOW_ARRIVAL_PROBABILITY,
        destination_track="7",
        coupling_chainage_m=742.5,
        catch_up_switch="switch_3b1",
    )


def sample_records() -> list:
    """Every message type, NaN optionals, every loading, an override, two occupancy reports,
    a second envelope."""
    return [
        ("wind", stamp_ns(T0), WindSample(T0, "anemometer_1", 4.5, 250.0, 6.25)),
        ("wind", stamp_ns(T0 + 1), WindSample(T0 + 1, "anemometer_1", 0.0, 359.5)),
        (
            "release",
            stamp_ns(T0 + 2),
            Release(
                T0 + 2, "D01-C0001", 1, 0.9, 68_000.0, 1, Loading.LOADED, destination_track="7"
            ),
        ),
        (
            "release",
            stamp_ns(T0 + 3),
            Release(T0 + 3, "D01-C0002", 2, 1.1, 44_500.5, 2, Loading.UNKNOWN, 10.5, 1.3, "1"),
        ),
        (
            "release",
            stamp_ns(T0 + 4),
            Release(T0 + 4, "D01-C0003", 3, 1.2, 24_000.0, 1, Loading.EMPTY, destination_track=""),
        ),
        (
            "measured_speed",
            stamp_ns(T0 + 30),
            Measurement(T0 + 30, "D01-C0001", "retarder_1_entry", 60.0, 4.25),
        ),
        ("track_occupancy", stamp_ns(T0 + 20), Occupancy(T0 + 19.5, "7", 412.75, 23)),
        ("track_occupancy", stamp_ns(T0 + 21), Occupancy(T0 + 21, "1", 0.0, 0)),
        ("envelope", stamp_ns(T0 + 2) + 12_345, envelope("D01-C0001", T0 + 2)),
        (
            "envelope",
            stamp_ns(T0 + 31),
            envelope("D01-C0001", T0 + 2, Status.UPDATED_FROM_MEASUREMENT),
        ),
    ]


def assert_same_value(got: object, want: object) -> None:
    """Field by field; arrays and floats NaN-aware and exact."""
    assert type(got) is type(want)
    for f in dataclasses.fields(want):
        a, b = getattr(got, f.name), getattr(want, f.name)
        if dataclasses.is_dataclass(b):
            assert_same_value(a, b)
        elif isinstance(b, np.ndarray):
            assert isinstance(a, np.ndarray) and a.dtype == np.float64, f.name
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        elif isinstance(b, float) and math.isnan(b):
            assert math.isnan(a), f.name
        elif f.name == "stamp_s":
            assert a == pytest.approx(b, abs=1e-9), f.name
        else:
            assert a == b and type(a) is type(b), f.name


def assert_same_message(got: object, want: object, path: str = "msg") -> None:
    """Two rosbags messages equal field by field (recursing into nested messages)."""
    assert got.__msgtype__ == want.__msgtype__, path
    for name in want.__dataclass_fields__:
        if name == "__msgtype__" or name.isupper():
            continue
        a, b = getattr(got, name), getattr(want, name)
        where = f"{path}.{name}"
        if hasattr(b, "__msgtype__"):
            assert_same_message(a, b, where)
        elif isinstance(b, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=where)
        elif isinstance(b, float) and math.isnan(b):
            assert math.isnan(a), where
        else:
            assert a == b, where


def hidden_leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("storage", STORAGES)
def test_every_message_type_round_trips_field_by_field(tmp_path: Path, storage: str) -> None:
    records = sorted(sample_records(), key=lambda r: r[1])  # a bag reads in time order
    counts = write_bag(tmp_path / "bag", sample_records(), storage)
    assert counts == {
        "/wind": 2,
        "/release": 3,
        "/measured_speed": 1,
        "/track_occupancy": 2,
        "/envelope": 2,
    }
    back = read_bag(tmp_path / "bag")
    assert [(t, n) for t, n, _ in back] == [(DEFAULT_TOPICS[t], n) for t, n, _ in records]
    for (_, _, got), (_, _, want) in zip(back, records, strict=True):
        assert_same_value(got, want)
    # the deserialised rosbags messages equal the ones written, field by field
    store = typestore()
    raw = read_raw(tmp_path / "bag")
    for rec, (_, _, want) in zip(raw, records, strict=True):
        assert (
            rec.msgtype == ROLE_TYPES[next(k for k, v in DEFAULT_TOPICS.items() if v == rec.topic)]
        )
        assert_same_message(
            store.deserialize_cdr(rec.data, rec.msgtype), to_message(want, message_factory(store))
        )


def test_message_mapping_matches_the_msg_fields_and_readers() -> None:
    store = typestore()
    for _, _, value in sample_records():
        msg = to_message(value, message_factory(store))
        assert_same_value(from_message(msg), value)
    wind = to_message(sample_records()[0][2], message_factory(store))
    assert (wind.header.stamp.sec, wind.header.stamp.nanosec) == (1_767_592_800, 250_000_000)
    assert wind.header.frame_id == "anemometer_1"
    meas = to_message(sample_records()[5][2], message_factory(store))
    assert meas.header.frame_id == meas.detector_id == "retarder_1_entry"
    occupancy = to_message(sample_records()[6][2], message_factory(store))
    assert (occupancy.track, occupancy.free_length, occupancy.wagons_standing) == ("7", 412.75, 23)
    assert occupancy.__msgtype__ == OCCUPANCY_TYPE
    release = to_message(sample_records()[2][2], message_factory(store))
    assert release.destination_track == "7"
    env = to_message(sample_records()[8][2], message_factory(store))
    assert (env.destination_track, env.coupling_chainage, env.catch_up_switch) == (
        "7",
        742.5,
        "switch_3b1",
    )
    with pytest.raises(InputError, match="WindSample, Release, Measurement, Occupancy or Env"):
        to_message("not a value", message_factory(store))


@pytest.mark.parametrize("storage", STORAGES)
def test_connections_carry_definition_and_rosidl_type_hash(tmp_path: Path, storage: str) -> None:
    write_bag(tmp_path / "bag", sample_records(), storage)
    info = bag_info(tmp_path / "bag")
    assert info.storage == storage and info.message_count == 10
    installed = Path(sys.prefix) / "share" / "hump_predictor_msgs" / "msg"
    for role, msgtype in ROLE_TYPES.items():
        topic = info.topics[DEFAULT_TOPICS[role]]
        assert topic.msgtype == msgtype
        assert topic.digest.startswith("RIHS01_") and len(topic.digest) == 7 + 64
        source = (MSG_DIR / f"{msgtype.rsplit('/')[-1]}.msg").read_text().splitlines()
        first_field = next(line for line in source if line.strip() and line[0] != "#")
        assert topic.definition.splitlines()[0].split() == first_field.split("#")[0].split()
        assert "MSG: std_msgs/Header" in topic.definition
        assert "builtin_interfaces/Time stamp" in topic.definition
        assert topic.qos, "offered QoS stored"
        # the hash rosidl generated when msg_defs was built (make setup installs it)
        generated = installed / f"{msgtype.rsplit('/')[-1]}.json"
        if generated.is_file():
            hashes = {
                h["type_name"]: h["hash_string"]
                for h in json.loads(generated.read_text())["type_hashes"]
            }
            assert topic.digest == hashes[msgtype]
    assert "float64[] speed_p05" in info.topics["/envelope"].definition
    # what ros2 bag reads: rosbags' own reader, the metadata and the storage tables
    with Reader(tmp_path / "bag") as reader:
        for conn in reader.connections:
            assert conn.msgdef.data and conn.msgdef.format.name == "MSG"
            assert conn.digest == typestore().hash_rihs01(conn.msgtype)
    meta = (tmp_path / "bag" / "metadata.yaml").read_text()
    assert "version: 9" in meta and meta.count("type_description_hash") == len(ROLE_TYPES) == 5
    if storage == "sqlite3":
        with sqlite3.connect(tmp_path / "bag" / "bag.db3") as db:
            rows = db.execute(
                "SELECT topic_type, encoding, encoded_message_definition, "
                "type_description_hash FROM message_definitions"
            ).fetchall()
        assert {r[0] for r in rows} == set(ROLE_TYPES.values())
        assert all(r[1] == "ros2msg" and r[2] and r[3].startswith("RIHS01_") for r in rows)


def test_stored_test_bags_have_the_hashes_of_this_build() -> None:
    store = typestore()
    for name in ("yard_mcap", "yard_sqlite3"):
        info = bag_info(DATA / name)
        assert set(info.topics) == {"/wind", "/release", "/measured_speed", "/track_occupancy"}
        for topic in info.topics.values():
            assert topic.digest == store.hash_rihs01(topic.msgtype), (name, topic.name)


def test_a_failed_write_leaves_nothing(tmp_path: Path) -> None:
    def records():
        yield from sample_records()[:3]
        raise RuntimeError("sensor feed broke")

    with pytest.raises(RuntimeError, match="sensor feed broke"):
        write_bag(tmp_path / "bag", records())
    assert not (tmp_path / "bag").exists()
    assert hidden_leftovers(tmp_path) == []
    bad = [*sample_records()[:2], ("release", 5, "not a release")]
    with pytest.raises(InputError, match="WindSample, Release, Measurement, Occupancy or Env"):
        write_bag(tmp_path / "bag", bad, "sqlite3")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match="one type per topic"):
        write_bag(tmp_path / "bag", [sample_records()[0], ("wind", 9, sample_records()[2][2])])
    assert list(tmp_path.iterdir()) == []


def test_existing_output_is_refused_and_untouched(tmp_path: Path) -> None:
    out = tmp_path / "bag"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(InputError, match="does not exist yet"):
        write_bag(out, sample_records())
    assert (out / "keep.txt").read_text() == "mine" and len(list(out.iterdir())) == 1
    with pytest.raises(InputError, match="existing directory"):
        write_bag(tmp_path / "missing" / "bag", sample_records())
    with pytest.raises(InputError, match="storage"):
        write_bag(tmp_path / "other", sample_records(), "bag")


def test_writer_used_directly_is_atomic(tmp_path: Path) -> None:
    out = tmp_path / "bag"
    writer = BagWriter(out, "mcap").open()
    writer.add_topic("envelope", ENVELOPE_TYPE)
    writer.write("envelope", 7, envelope("X", T0))
    assert not out.exists() and len(hidden_leftovers(tmp_path)) == 1  # still partial
    assert writer.close() == out
    assert hidden_leftovers(tmp_path) == [] and [r[1] for r in read_bag(out)] == [7]
    with pytest.raises(InputError, match="time_ns"):
        with BagWriter(tmp_path / "b2") as w:
            w.add_topic("wind", WIND_TYPE)
            w.write_raw("wind", -1, b"\x00")
    assert not (tmp_path / "b2").exists() and hidden_leftovers(tmp_path) == []


def test_not_a_bag_is_refused_with_the_path(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="existing bag") as err:
        read_bag(tmp_path / "nowhere")
    assert str(tmp_path / "nowhere") in str(err.value)
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "notes.txt").write_text("hello")
    with pytest.raises(InputError, match=r"no metadata\.yaml") as err:
        read_bag(tmp_path / "dir")
    assert str(tmp_path / "dir") in str(err.value)
    (tmp_path / "file.txt").write_text("hello")
    with pytest.raises(InputError, match="readable rosbag2 bag"):
        read_bag(tmp_path / "file.txt")
    shutil.copytree(DATA / "yard_mcap", tmp_path / "meta")
    (tmp_path / "meta" / "metadata.yaml").write_text("rosbag2_bagfile_information: [::")
    with pytest.raises(InputError, match="intact metadata"):
        read_bag(tmp_path / "meta")
    shutil.copytree(DATA / "yard_mcap", tmp_path / "nofile")
    (tmp_path / "nofile" / "yard_mcap.mcap").unlink()
    with pytest.raises(InputError, match="missing"):
        read_bag(tmp_path / "nofile")


@pytest.mark.parametrize(
    ("name", "storage_file"),
    [("yard_mcap", "yard_mcap.mcap"), ("yard_sqlite3", "yard_sqlite3.db3")],
)
@pytest.mark.parametrize("keep", [0.5, 0.98])
def test_truncated_storage_file_is_refused(
    tmp_path: Path, name: str, storage_file: str, keep: float
) -> None:
    bag = tmp_path / name
    shutil.copytree(DATA / name, bag)
    size = (bag / storage_file).stat().st_size
    os.truncate(bag / storage_file, int(size * keep))
    with pytest.raises(InputError, match="intact") as err:
        read_bag(bag)
    assert str(bag) in str(err.value)
    assert len(read_bag(DATA / name)) > 0  # the original is fine


def test_corrupt_message_is_refused(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("release", RELEASE_TYPE)
        writer.write_raw("release", 1, b"\x00\x01\x00\x00\x05")  # a CDR header and 1 byte
    with pytest.raises(InputError, match=r"intact storage file .*reading failed near time_ns 1"):
        read_bag(tmp_path / "bag")


def test_wrong_type_on_a_topic_is_refused(tmp_path: Path) -> None:
    store = typestore()
    string = store.types["std_msgs/msg/String"]
    with BagWriter(tmp_path / "bag", "sqlite3") as writer:
        writer.write("wind", stamp_ns(T0), sample_records()[0][2])
        writer.add_topic("release", "std_msgs/msg/String")
        writer.write_raw(
            "release",
            stamp_ns(T0) + 1,
            store.serialize_cdr(string(data="C0001"), "std_msgs/msg/String"),
        )
    with pytest.raises(
        InputError,
        match=r"topic /release of type "
        r"hump_predictor_msgs/msg/ReleaseEvent \(it is std_msgs/msg/String\)",
    ):
        read_bag(tmp_path / "bag")
    with pytest.raises(InputError, match="/release"):
        read_bag(tmp_path / "bag", required=("release",), topics=["wind"])
    # not asked for and not expected: another type is skipped, as /diagnostics would be
    assert [t for t, _, _ in read_bag(tmp_path / "bag", expected={})] == ["/wind"]
    assert [t for t, _, _ in read_bag(tmp_path / "bag", topics=["wind"])] == ["/wind"]
    # a known type on the wrong topic name
    write_bag(tmp_path / "swapped", [("release", 5, sample_records()[0][2])])
    with pytest.raises(InputError, match="of type hump_predictor_msgs/msg/ReleaseEvent"):
        read_bag(tmp_path / "swapped")


def test_type_recorded_with_another_definition_is_refused(tmp_path: Path) -> None:
    store = typestore()
    msg = to_message(sample_records()[0][2], message_factory(store))
    with Writer(tmp_path / "bag", version=9) as writer:
        conn = writer.add_connection(
            "/wind", WIND_TYPE, msgdef="float64 speed", rihs01="RIHS01_" + "0" * 64
        )
        writer.write(conn, 1, store.serialize_cdr(msg, WIND_TYPE))
    with pytest.raises(InputError, match="recorded with this build's definition"):
        read_bag(tmp_path / "bag")


def test_missing_required_topics_are_named(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", sample_records()[:2])
    with pytest.raises(
        InputError,
        match=r"required topic\(s\) \['/measured_speed', "
        r"'/release'\]",
    ) as err:
        read_bag(tmp_path / "bag", required=("release", "/measured_speed"))
    assert str(tmp_path / "bag") in str(err.value)
    assert len(read_bag(tmp_path / "bag", required=("wind",))) == 2
    # an empty topic counts as missing
    with BagWriter(tmp_path / "empty") as writer:
        writer.add_topic("release", RELEASE_TYPE)
    with pytest.raises(InputError, match="/release"):
        read_bag(tmp_path / "empty", required=("release",))


def test_topic_selection_and_names(tmp_path: Path) -> None:
    write_bag(tmp_path / "bag", sample_records(), "sqlite3")
    only = read_bag(tmp_path / "bag", topics=["/release", "measured_speed"])
    assert [t for t, _, _ in only] == ["/release"] * 3 + ["/measured_speed"]
    assert isinstance(only[0][2], Release) and isinstance(only[-1][2], Measurement)
    assert read_bag(tmp_path / "bag", topics=["nothing_here"]) == []


def test_synth_bag_writes_days_with_their_truth(tmp_path: Path) -> None:
    out = tmp_path / "days"
    result = synth_bag(
        out,
        days=3,
        seasons=["winter", "summer"],
        duration_s=120.0,
        release_interval_s=30.0,
        seed=4,
        storage="sqlite3",
    )
    assert (
        result.bag == out and result.truth == truth_path_for(out) == tmp_path / "days.truth.jsonl"
    )
    records = read_bag(out, required=("wind", "release", "measured_speed", "track_occupancy"))
    releases = [v for _, _, v in records if isinstance(v, Release)]
    assert len(releases) == result.releases >= 9
    assert all(t == stamp_ns(v.stamp_s) for _, t, v in records)  # recorded at the stamp
    assert [t for _, t, _ in records] == sorted(t for _, t, _ in records)
    assert [r.sequence for r in releases] == list(range(1, len(releases) + 1))
    # each cut once, and a later event re-routes a cut to another track
    firsts: dict[str, Release] = {}
    for r in releases:
        earlier = firsts.setdefault(r.cut_id, r)
        if earlier is not r:
            assert r.destination_track != earlier.destination_track
    truth = [json.loads(line) for line in result.truth.read_text().splitlines()]
    assert [t["cut_id"] for t in truth] == list(firsts)
    assert [t["release_time_ns"] for t in truth] == [stamp_ns(r.stamp_s) for r in firsts.values()]
    assert [t["sequence"] for t in truth] == [r.sequence for r in firsts.values()]
    assert sum(t["reroute_stamp_s"] is not None for t in truth) == len(releases) - len(firsts)
    tracks = {r.destination_track for r in releases}
    assert len(tracks) > 1 and tracks <= set(YARD.tracks)  # a multi-track day
    reports = [v for _, _, v in records if isinstance(v, Occupancy)]
    assert result.occupancy == len(reports) > 0
    assert {o.track for o in reports} <= set(YARD.tracks)
    by_day = {t["day"]: t["season"] for t in truth}
    assert by_day == {0: "winter", 1: "summer", 2: "winter"}
    assert {t["wind_regime"] for t in truth} <= {"calm", "breezy", "windy"}
    day_starts = sorted({t["cut_id"][:3] for t in truth})
    assert day_starts == ["D01", "D02", "D03"]
    measured = {v.cut_id for _, _, v in records if isinstance(v, Measurement)}
    assert measured <= {r.cut_id for r in releases}
    # deterministic, and never overwriting
    again = synth_bag(
        tmp_path / "again",
        days=3,
        seasons=["winter", "summer"],
        duration_s=120.0,
        release_interval_s=30.0,
        seed=4,
    )
    for (_, t1, v1), (_, t2, v2) in zip(read_bag(again.bag), records, strict=True):
        assert t1 == t2
        assert_same_value(v1, v2)
    with pytest.raises(InputError, match="does not exist yet"):
        synth_bag(out, duration_s=60.0)
    with pytest.raises(InputError, match="seasons"):
        synth_bag(tmp_path / "x", seasons=["monsoon"])
    with pytest.raises(InputError, match="days"):
        synth_bag(tmp_path / "x", days=0)
    assert not (tmp_path / "x").exists()


def test_typestore_is_jazzy_plus_our_types() -> None:
    store = typestore()
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert "std_msgs/msg/String" in store.types and "std_msgs/msg/String" in jazzy.types
    for msgtype in (WIND_TYPE, RELEASE_TYPE, MEASUREMENT_TYPE, OCCUPANCY_TYPE, ENVELOPE_TYPE):
        assert msgtype in store.types and msgtype not in jazzy.types
    assert store.types[RELEASE_TYPE].LOADING_LOADED == Loading.LOADED
    assert store.types[ENVELOPE_TYPE].UPDATED_FROM_MEASUREMENT == Status.UPDATED_FROM_MEASUREMENT
    assert store.types[ENVELOPE_TYPE].TRACK_FILL_UNKNOWN == Status.TRACK_FILL_UNKNOWN
    with pytest.raises(InputError, match=r"WindObservation\.msg.*TrackOccupancy\.msg"):
        typestore(Path("/nonexistent"))
