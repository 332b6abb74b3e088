"""hump_predictor_msgs: the interface contract (every field name, type and constant of the
five message types, in the order of the .msg files) and serialization; the round trip over
real Fast DDS is test/dds/test_messages.py."""

from __future__ import annotations

import math

import pytest
from hump_predictor_msgs.msg import (
    ReleaseEvent,
    SpeedEnvelope,
    SpeedMeasurement,
    TrackOccupancy,
    WindObservation,
)
from rclpy.serialization import deserialize_message, serialize_message

from helpers import msg_samples

D = "double"

S = "string"
# every message ends with its authentication fields (issue 16); a release's sequence is its own
AUTH = {"sequence": "uint32", "source_id": S, "key_id": S, "auth_code": "sequence<uint8>"}
RELEASE_AUTH = {k: v for k, v in AUTH.items() if k != "sequence"}

FIELDS = {
    WindObservation: {
        "header": "std_msgs/Header",
        "speed": D,
        "direction_from": D,
        "gust": D,
        **AUTH,
    },
    ReleaseEvent: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "sequence": "uint32",
        "speed": D,
        "mass": D,
        "wagon_count": "uint16",
        "loading_state": "uint8",
        "frontal_area": D,
        "drag_coefficient": D,
        "destination_track": S,
        **RELEASE_AUTH,
    },
    SpeedMeasurement: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "detector_id": S,
        "chainage": D,
        "speed": D,
        **AUTH,
    },
    TrackOccupancy: {
        "header": "std_msgs/Header",
        "track": S,
        "free_length": D,
        "wagons_standing": "uint16",
        **AUTH,
    },
    SpeedEnvelope: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "chainage_name": "sequence<string>",
        **dict.fromkeys(
            (
                "chainage",
                "speed_p05",
                "speed_p50",
                "speed_p95",
                "time_p05",
                "time_p50",
                "time_p95",
                "energy_p05",
                "energy_p50",
                "energy_p95",
                "arrival_probability",
            ),
            "sequence<double>",
        ),
        "wind_along_track": D,
        "coupling_speed_limit": D,
        "coupling_overspeed_probability": D,
        "retarder_energy_p50": D,
        "retarder_energy_p95": D,
        "catch_up_gap_p05": D,
        "season": S,
        "calibration_id": S,
        "samples": "uint32",
        "status": "uint16",
        "destination_track": S,
        "coupling_chainage": D,
        "catch_up_switch": S,
        "retarder_name": "sequence<string>",
        "retarder_chainage": "sequence<double>",
        "exit_speed_advice": "sequence<double>",
        "exit_speed_low": "sequence<double>",
        "exit_speed_high": "sequence<double>",
        "retarder_energy_removed_p50": "sequence<double>",
        "retarder_energy_removed_p95": "sequence<double>",
        **AUTH,
    },
}


CONSTANTS = {
    ReleaseEvent: {"LOADING_UNKNOWN": 0, "LOADING_EMPTY": 1, "LOADING_LOADED": 2},
    SpeedEnvelope: {
        "STATUS_OK": 0,
        "WIND_STALE": 1,
        "WIND_MISSING": 2,
        "UPDATED_FROM_MEASUREMENT": 4,
        "CATCH_UP_RISK": 8,
        "OVERSPEED_RISK": 16,
        "STALL_RISK": 32,
        "LOW_ARRIVAL_PROBABILITY": 64,
        "LOADING_UNKNOWN_PRIOR": 128,
        "OVERRIDE_APPLIED": 256,
        "TRACK_FILL_STALE": 512,
        "TRACK_FILL_UNKNOWN": 1024,
    },
}


@pytest.mark.parametrize("cls", list(FIELDS), ids=lambda c: c.__name__)
def test_fields_and_types(cls):
    assert dict(cls.get_fields_and_field_types()) == FIELDS[cls]
    # Same order as in the .msg file (the contract lists them in that order too).
    assert list(cls.get_fields_and_field_types()) == list(FIELDS[cls])


@pytest.mark.parametrize("cls", list(CONSTANTS), ids=lambda c: c.__name__)
def test_constants(cls):
    for name, value in CONSTANTS[cls].items():
        assert getattr(cls, name) == value, name
    if cls is SpeedEnvelope:
        flags = [v for k, v in CONSTANTS[cls].items() if k != "STATUS_OK"]
        assert all(v & (v - 1) == 0 for v in flags), "status flags must be single bits"
        assert sum(flags) < 2**16


def test_samples_differ_from_defaults():
    """The DDS test only proves something if no sample value equals the field's default."""
    classes = msg_samples.msg_classes()
    for type_name, fields in msg_samples.EXPECTED.items():
        assert msg_samples.mismatches(type_name, msg_samples.build(type_name)) == []
        problems = msg_samples.mismatches(type_name, classes[type_name]())
        for field in fields:
            assert any(p.startswith(f"{type_name}.{field}:") for p in problems), (
                f"sample value of {type_name}.{field} equals its default"
            )


def test_nan_survives_serialization():
    for type_name in msg_samples.EXPECTED:
        m = msg_samples.build(type_name)
        back = deserialize_message(serialize_message(m), type(m))
        assert msg_samples.mismatches(type_name, back) == []
    back = deserialize_message(serialize_message(msg_samples.build("ReleaseEvent")), ReleaseEvent)
    assert math.isnan(back.frontal_area)


def test_core_values_round_trip_through_the_rclpy_messages():
    """interface.to_message with rclpy's classes, CDR and back: every route-tree field."""
    import dataclasses

    import numpy as np

    from hump_predictor.interface import READERS, msgtype_of, to_message
    from hump_predictor.physics.inputs import Loading
    from hump_predictor.ros.messages import MESSAGES
    from hump_predictor.service.envelope import Envelope, RetarderAdvice, Status
    from hump_predictor.service.events import Occupancy, Release

    release = Release(
        1_767_592_802.5, "C7", 7, 0.9, 68_000.0, 2, Loading.EMPTY, math.nan, 1.2, "5"
    )
    occupancy = Occupancy(1_767_592_803.25, "5", 512.5, 31)
    envelope = Envelope(
        cut_id="C7",
        stamp_s=1_767_592_802.5,
        chainage_name=("master_retarder", "coupling_point"),
        chainage_m=np.array([60.0, 812.5]),
        speed_mps=np.array([[4.0, 0.5], [4.5, 0.9], [5.0, 1.2]]),
        time_s=np.array([[10.0, 150.0], [11.0, 170.0], [12.0, math.nan]]),
        energy_j=np.array([[1e5, 1e4], [2e5, 2e4], [3e5, 3e4]]),
        arrival_probability=np.array([1.0, 0.93]),
        wind_along_track_mps=0.5,
        coupling_speed_limit_mps=1.5,
        coupling_overspeed_probability=0.0,
        retarder_energy_p50_j=1e5,
        retarder_energy_p95_j=2e5,
        catch_up_gap_p05_s=-math.inf,
        season="summer",
        calibration_id="c",
        samples=2000,
        status=Status.CATCH_UP_RISK | Status.TRACK_FILL_STALE,
        destination_track="5",
        coupling_chainage_m=812.5,
        catch_up_switch="switch_2b",
        advice=RetarderAdvice(
            name=("master_retarder", "track_retarder_5"),
            chainage_m=np.array([60.0, 345.0]),
            advice_mps=np.array([4.2, 1.4]),
            low_mps=np.array([3.0, math.nan]),
            high_mps=np.array([5.0, math.nan]),
            energy_p50_j=np.array([1e5, 2e4]),
            energy_p95_j=np.array([2e5, 3e4]),
        ),
    )
    classes = {Release: ReleaseEvent, Occupancy: TrackOccupancy, Envelope: SpeedEnvelope}
    for value in (release, occupancy, envelope):
        msg = to_message(value, MESSAGES)
        assert type(msg) is classes[type(value)]
        got = READERS[msgtype_of(value)](deserialize_message(serialize_message(msg), type(msg)))
        for field in dataclasses.fields(value):
            a, b = getattr(got, field.name), getattr(value, field.name)
            if isinstance(b, RetarderAdvice):
                for part in dataclasses.fields(b):
                    np.testing.assert_array_equal(
                        getattr(a, part.name), getattr(b, part.name), err_msg=part.name
                    )
            elif isinstance(b, np.ndarray):
                np.testing.assert_array_equal(a, b, err_msg=field.name)
            elif isinstance(b, float) and math.isnan(b):
                assert math.isnan(a), field.name
            else:
                assert a == b, field.name
