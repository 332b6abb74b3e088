"""hump_predictor_msgs: the interface contract (every field name, type and constant of the
four message types, in the order of the .msg files) and serialization; the round trip over
real Fast DDS is test/dds/test_messages.py."""

from __future__ import annotations

import math

import pytest
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, WindObservation
from rclpy.serialization import deserialize_message, serialize_message

from helpers import msg_samples

D = "double"

S = "string"

FIELDS = {
    WindObservation: {
        "header": "std_msgs/Header",
        "speed": D,
        "direction_from": D,
        "gust": D,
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
    },
    SpeedMeasurement: {
        "header": "std_msgs/Header",
        "cut_id": S,
        "detector_id": S,
        "chainage": D,
        "speed": D,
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
