"""Sample hump_predictor_msgs messages with every field set to a distinctive, non-default value.

Shared by test/helpers/publish_all.py (which publishes them) and test/dds/test_messages.py
(which checks what arrives). EXPECTED is the single source of the values; ``build`` turns it
into messages, ``mismatches`` compares a received message with it field by field.
"""

from __future__ import annotations

import math

NAN = float("nan")

# Topic suffix -> message type name. The topics live under a per-run prefix.
TOPICS = {
    "wind": "WindObservation",
    "release": "ReleaseEvent",
    "measurement": "SpeedMeasurement",
    "occupancy": "TrackOccupancy",
    "envelope": "SpeedEnvelope",
}


def _header(sec: int, nanosec: int, frame_id: str) -> dict:
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": frame_id}


def _auth(n: int, sequence: bool = True) -> dict:
    """Distinctive authentication fields (a 64-byte code: an Ed25519 signature's length)."""
    fields = {
        "source_id": f"source-{n}",
        "key_id": f"2026-key-{n}",
        "auth_code": [(n * 37 + i) % 256 for i in range(64)],
    }
    return {"sequence": 3_000_000_000 + n, **fields} if sequence else fields


EXPECTED: dict[str, dict] = {
    "WindObservation": {
        "header": _header(1_700_000_101, 101_000_001, "anemometer-7"),
        "speed": 6.25,
        "direction_from": 247.5,
        "gust": 11.875,
        **_auth(1),
    },
    "ReleaseEvent": {
        "header": _header(1_700_000_202, 202_000_002, "hump-crest"),
        "cut_id": "cut-0042",
        "sequence": 4_000_000_123,  # above 2**31: checks the unsigned 32-bit range
        "speed": 1.375,
        "mass": 81_234.5,
        "wagon_count": 3,
        "loading_state": 2,  # LOADING_LOADED
        "frontal_area": NAN,  # NaN = use the configured value
        "drag_coefficient": 1.35,
        "destination_track": "Gleis 7b",
        **_auth(2, sequence=False),
    },
    "SpeedMeasurement": {
        "header": _header(1_700_000_303, 303_000_003, "radar-frame"),
        "cut_id": "cut-0042",
        "detector_id": "radar-R2",
        "chainage": 187.25,
        "speed": 4.625,
        **_auth(3),
    },
    "TrackOccupancy": {
        "header": _header(1_700_000_505, 505_000_005, "track-circuits"),
        "track": "Gleis 7b",
        "free_length": 412.75,
        "wagons_standing": 23,
        **_auth(5),
    },
    "SpeedEnvelope": {
        "header": _header(1_700_000_404, 404_000_004, "yard"),
        "cut_id": "cut-0043",
        "chainage_name": ["crest", "retarder-exit", "Weiche-Süd 12"],
        "chainage": [0.0, 120.5, 310.25],
        "speed_p05": [1.25, 4.5, 2.0625],
        "speed_p50": [1.5, 5.0, 2.5],
        "speed_p95": [1.75, 5.5, 2.9375],
        "time_p05": [0.0, 31.5, 88.25],
        "time_p50": [0.0, 33.0, 92.5],
        "time_p95": [0.0, 35.25, 97.75],
        "energy_p05": [63_281.25, 1_025_156.25, 172_783.203125],
        "energy_p50": [91_125.0, 1_265_625.0, 253_125.0],
        "energy_p95": [124_031.25, 1_531_406.25, 349_602.5],
        "arrival_probability": [1.0, 0.9975, 0.875],
        "wind_along_track": -3.5,
        "coupling_speed_limit": 1.5,
        "coupling_overspeed_probability": 0.0625,
        "retarder_energy_p50": 412_500.5,
        "retarder_energy_p95": 618_750.75,
        "catch_up_gap_p05": NAN,  # NaN = no switch chainage shared with the preceding cut
        "season": "winter",
        "calibration_id": "calib-2026-11-a",
        "samples": 100_003,
        "status": 1 | 8 | 256 | 1024,  # WIND_STALE | CATCH_UP_RISK | OVERRIDE_APPLIED | UNKNOWN
        "destination_track": "Gleis 7b",
        "coupling_chainage": 742.125,
        "catch_up_switch": "switch_3a1",
        "retarder_name": ["master_retarder", "Gleisbremse 7b"],
        "retarder_chainage": [60.0, 345.5],
        "exit_speed_advice": [4.25, 1.375],
        "exit_speed_low": [3.5, NAN],  # NaN = empty window
        "exit_speed_high": [5.125, NAN],
        "retarder_energy_removed_p50": [150_000.25, 20_000.5],
        "retarder_energy_removed_p95": [250_000.75, 40_000.125],
        **_auth(4),
    },
}


def msg_classes() -> dict:
    """Message type name -> class (imported lazily so this module loads without ROS)."""
    from hump_predictor_msgs import msg

    return {name: getattr(msg, name) for name in EXPECTED}


def build(type_name: str):
    """A message of ``type_name`` filled from EXPECTED."""
    cls = msg_classes()[type_name]
    m = cls()
    for field, value in EXPECTED[type_name].items():
        if field == "header":
            m.header.stamp.sec = value["stamp"]["sec"]
            m.header.stamp.nanosec = value["stamp"]["nanosec"]
            m.header.frame_id = value["frame_id"]
        else:
            setattr(m, field, value)
    return m


def _same(a, b) -> bool:
    if isinstance(b, float) and math.isnan(b):
        return isinstance(a, float) and math.isnan(a)
    return type(a) is type(b) and a == b


def mismatches(type_name: str, m) -> list[str]:
    """Differences between message ``m`` and EXPECTED[type_name]; [] when all fields match.

    Every field of the message type must appear in EXPECTED, so a field added to the .msg
    without a sample value is reported too.
    """
    expected = EXPECTED[type_name]
    fields = list(m.get_fields_and_field_types())
    problems = [f"field {f!r} has no expected value" for f in fields if f not in expected]
    problems += [f"expected field {f!r} not in message" for f in expected if f not in fields]
    for field in fields:
        if field not in expected:
            continue
        want = expected[field]
        got = getattr(m, field)
        if field == "header":
            got = {
                "stamp": {"sec": got.stamp.sec, "nanosec": got.stamp.nanosec},
                "frame_id": got.frame_id,
            }
            ok = got == want
        elif isinstance(want, list):
            got = list(got)
            ok = len(got) == len(want) and all(_same(a, b) for a, b in zip(got, want, strict=True))
        else:
            ok = _same(got, want)
        if not ok:
            problems.append(f"{type_name}.{field}: got {got!r}, expected {want!r}")
    return problems
