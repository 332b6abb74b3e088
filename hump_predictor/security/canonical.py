"""The canonical encoding of a message: every field but ``auth_code``, in a fixed order.

What is signed must not depend on the message library (rclpy or rosbags), on CDR padding or
on the middleware, so the bytes are built here from the fields' values: a domain prefix
naming the scheme and the message type (a wind signature never verifies as a release), then
each field of :data:`FIELDS` in ``.msg`` order.  Integers are 8-byte big-endian signed,
float64 their 8 IEEE 754 bytes big-endian (a NaN's payload included), strings UTF-8 with a
4-byte length, arrays a 4-byte count and their elements.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from typing import Any

import numpy as np

from hump_predictor.interface import (
    ENVELOPE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    RELEASE_TYPE,
    WIND_TYPE,
)

SCHEME = b"hump_predictor/auth/ed25519/v1"
"""Domain prefix of every signed encoding; a new scheme gets a new prefix."""

AUTH_TAIL = (("sequence", "int"), ("source_id", "str"), ("key_id", "str"))
"""The authentication fields that are signed (all but ``auth_code``)."""

_ENVELOPE_ARRAYS = (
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
)
FIELDS: Mapping[str, tuple[tuple[str, str], ...]] = {
    WIND_TYPE: (
        ("header", "header"),
        ("speed", "f64"),
        ("direction_from", "f64"),
        ("gust", "f64"),
        *AUTH_TAIL,
    ),
    RELEASE_TYPE: (
        ("header", "header"),
        ("cut_id", "str"),
        ("sequence", "int"),
        ("speed", "f64"),
        ("mass", "f64"),
        ("wagon_count", "int"),
        ("loading_state", "int"),
        ("frontal_area", "f64"),
        ("drag_coefficient", "f64"),
        ("destination_track", "str"),
        *AUTH_TAIL[1:],  # its sequence is the release's own, above
    ),
    MEASUREMENT_TYPE: (
        ("header", "header"),
        ("cut_id", "str"),
        ("detector_id", "str"),
        ("chainage", "f64"),
        ("speed", "f64"),
        *AUTH_TAIL,
    ),
    OCCUPANCY_TYPE: (
        ("header", "header"),
        ("track", "str"),
        ("free_length", "f64"),
        ("wagons_standing", "int"),
        *AUTH_TAIL,
    ),
    ENVELOPE_TYPE: (
        ("header", "header"),
        ("cut_id", "str"),
        ("chainage_name", "str[]"),
        *((name, "f64[]") for name in _ENVELOPE_ARRAYS),
        ("wind_along_track", "f64"),
        ("coupling_speed_limit", "f64"),
        ("coupling_overspeed_probability", "f64"),
        ("retarder_energy_p50", "f64"),
        ("retarder_energy_p95", "f64"),
        ("catch_up_gap_p05", "f64"),
        ("season", "str"),
        ("calibration_id", "str"),
        ("samples", "int"),
        ("status", "int"),
        ("destination_track", "str"),
        ("coupling_chainage", "f64"),
        ("catch_up_switch", "str"),
        ("retarder_name", "str[]"),
        ("retarder_chainage", "f64[]"),
        ("exit_speed_advice", "f64[]"),
        ("exit_speed_low", "f64[]"),
        ("exit_speed_high", "f64[]"),
        ("retarder_energy_removed_p50", "f64[]"),
        ("retarder_energy_removed_p95", "f64[]"),
        *AUTH_TAIL,
    ),
}
"""Message type -> its fields but ``auth_code``, in ``.msg`` order, with their kind."""

_INT = struct.Struct(">q")
_COUNT = struct.Struct(">I")
_F64 = struct.Struct(">d")


def _text(value: str) -> bytes:
    raw = value.encode("utf-8", "surrogatepass")
    return _COUNT.pack(len(raw)) + raw


def _field(kind: str, value: Any) -> bytes:
    if kind == "int":
        return _INT.pack(int(value))
    if kind == "f64":
        return _F64.pack(float(value))
    if kind == "str":
        return _text(value)
    if kind == "f64[]":
        values = np.asarray(value, dtype=">f8")
        return _COUNT.pack(values.size) + values.tobytes()
    if kind == "str[]":
        return _COUNT.pack(len(value)) + b"".join(_text(v) for v in value)
    if kind == "header":
        stamp = value.stamp
        return _INT.pack(int(stamp.sec)) + _INT.pack(int(stamp.nanosec)) + _text(value.frame_id)
    raise ValueError(f"unknown field kind {kind!r}")


def canonical_bytes(msg: Any, msgtype: str) -> bytes:
    """The bytes that ``msg``'s authentication code covers.

    Parameters
    ----------
    msg : object
        A hump_predictor_msgs message (rclpy's or rosbags').
    msgtype : str
        Its full type name (a key of :data:`FIELDS`).

    Raises
    ------
    KeyError, TypeError, ValueError, OverflowError, struct.error
        When a field cannot be encoded (an integer beyond 64 bits, a missing field, ...):
        no genuine signer made such a message; the verifier counts it as bad_signature.
    """
    parts = [_text(SCHEME.decode()), _text(msgtype)]
    parts.extend(_field(kind, getattr(msg, name)) for name, kind in FIELDS[msgtype])
    return b"".join(parts)
