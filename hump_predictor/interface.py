"""The yard's wire format, written once: topics, QoS, message mappings and stamps.

Everything here is plain Python, without ROS: the node, the tools and the tests use it with
rclpy's message classes (:data:`hump_predictor.ros.messages.MESSAGES`, QoS profiles from
:mod:`hump_predictor.ros.qos`), the bags with rosbags' (:func:`hump_predictor.bags.typestore.
message_factory`, QoS from :func:`hump_predictor.bags.writer.offered_qos`).

- Topics: :data:`ROLES` name the five yard topics and are also their (relative, remappable)
  names; :data:`TOPICS` adds ``/diagnostics``.  :data:`ROLE_TYPES` gives each its type.
- QoS: :data:`QOS` is the profile of each role as plain data (:class:`TopicQos`).
- Mappings: :func:`to_message` builds a message from a core value with a
  :class:`MessageFactory`; the ``*_from_msg`` readers only read fields, so they take an
  rclpy message and one deserialised by rosbags alike.  Every unit is SI in both worlds,
  so nothing is rescaled.
- Stamps: float seconds since the epoch [s] <-> ROS ``(sec, nanosec)``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.diagnostics import DiagnosticReport
from hump_predictor.service.envelope import Envelope, RetarderAdvice, Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample

# -- topics and types ----------------------------------------------------------------------
PACKAGE = "hump_predictor_msgs"
WIND_TYPE = f"{PACKAGE}/msg/WindObservation"
RELEASE_TYPE = f"{PACKAGE}/msg/ReleaseEvent"
MEASUREMENT_TYPE = f"{PACKAGE}/msg/SpeedMeasurement"
ENVELOPE_TYPE = f"{PACKAGE}/msg/SpeedEnvelope"
OCCUPANCY_TYPE = f"{PACKAGE}/msg/TrackOccupancy"
TIME_TYPE = "builtin_interfaces/msg/Time"
HEADER_TYPE = "std_msgs/msg/Header"
DIAGNOSTIC_ARRAY_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
DIAGNOSTIC_STATUS_TYPE = "diagnostic_msgs/msg/DiagnosticStatus"
KEY_VALUE_TYPE = "diagnostic_msgs/msg/KeyValue"

ROLES = ("wind", "release", "measured_speed", "track_occupancy", "envelope")
"""The yard topics' roles, also their names (relative, so a namespace or remap applies)."""
INPUT_ROLES = ("wind", "release", "measured_speed", "track_occupancy")
"""The roles the node subscribes to."""
ROLE_TYPES = {
    "wind": WIND_TYPE,
    "release": RELEASE_TYPE,
    "measured_speed": MEASUREMENT_TYPE,
    "track_occupancy": OCCUPANCY_TYPE,
    "envelope": ENVELOPE_TYPE,
}
TYPE_ROLES = {msgtype: role for role, msgtype in ROLE_TYPES.items()}
TOPICS = {**{role: role for role in ROLES}, "diagnostics": "/diagnostics"}
"""Role -> topic name the node uses; ``/diagnostics`` is absolute, as ROS tools expect it."""

Value = WindSample | Release | Measurement | Occupancy | Envelope
"""A core value that travels as one hump_predictor_msgs message."""


# -- QoS --------------------------------------------------------------------------------------
class Reliability(enum.Enum):
    """Delivery guarantee; member names equal rclpy's and rosbags' policy names."""

    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"


class Durability(enum.Enum):
    """Whether a late subscriber gets past messages; names as rclpy's and rosbags'."""

    VOLATILE = "volatile"
    TRANSIENT_LOCAL = "transient_local"


@dataclass(frozen=True)
class TopicQos:
    """The QoS of one topic; history is always KEEP_LAST.

    Attributes
    ----------
    reliability : Reliability
    durability : Durability
    depth : int
        History depth [messages].
    deadline_s : float or None
        Longest expected period between messages [s]; None: no deadline (the middleware's
        default).
    """

    reliability: Reliability
    durability: Durability
    depth: int
    deadline_s: float | None = None


_EVENTS = TopicQos(Reliability.RELIABLE, Durability.VOLATILE, 1000)
QOS: Mapping[str, TopicQos] = {
    # The anemometer's samples are many and each is soon outdated: best effort.
    "wind": TopicQos(Reliability.BEST_EFFORT, Durability.VOLATILE, 200),
    # Deep enough that a burst of releases or measurements is never dropped silently.
    "release": _EVENTS,
    "measured_speed": _EVENTS,
    # A track's last report stays valid until the next: a node that (re)starts late gets
    # the last one of every track (a publisher per track keeps one; 100 leaves room for
    # yards of many tracks).
    "track_occupancy": TopicQos(Reliability.RELIABLE, Durability.TRANSIENT_LOCAL, 100),
    # A late-joining display gets the latest envelopes.
    "envelope": TopicQos(Reliability.RELIABLE, Durability.TRANSIENT_LOCAL, 50),
    "diagnostics": TopicQos(Reliability.RELIABLE, Durability.VOLATILE, 10),
}
"""Role (a key of :data:`TOPICS`) -> the QoS its publisher offers and its subscriber asks."""


# -- stamps -----------------------------------------------------------------------------------
MAX_STAMP_SEC = 2**31 - 1
"""Largest ``sec`` of a ROS time (int32) [s]."""


def s_to_sec_nanosec(seconds: float) -> tuple[int, int]:
    """Seconds since the epoch [s] to a ROS time's ``(sec, nanosec)``.

    Non-finite or negative seconds give (0, 0); ``sec`` is clamped to :data:`MAX_STAMP_SEC`.
    """
    if not math.isfinite(seconds) or seconds < 0:
        return 0, 0
    sec = math.floor(seconds)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return min(int(sec), MAX_STAMP_SEC), int(nanosec)


def stamp_ns(seconds: float) -> int:
    """The stamp of ``seconds`` [s since epoch] as integer nanoseconds [ns]."""
    sec, nanosec = s_to_sec_nanosec(seconds)
    return sec * 1_000_000_000 + nanosec


def stamp_to_s(stamp: Any) -> float:
    """A ROS time (``sec``, ``nanosec``) to seconds since the epoch [s]; NaN if nanosec is
    not below 1e9."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        return math.nan
    return float(stamp.sec + stamp.nanosec * 1e-9)


# -- core values -> messages ----------------------------------------------------------------
@dataclass(frozen=True)
class MessageFactory:
    """How one message library builds messages.

    Attributes
    ----------
    types : mapping of str to callable
        Full type name (``hump_predictor_msgs/msg/WindObservation``, ``std_msgs/msg/Header``,
        ...) -> the class, called with every field as a keyword.
    float_array : callable
        A 1-D float64 array -> the value of a ``float64[]`` field (rosbags takes a numpy
        array, rclpy an ``array.array('d')``).
    byte_array : callable
        Bytes -> the value of a ``uint8[]`` field (rosbags: a numpy uint8 array, rclpy an
        ``array.array('B')``).
    """

    types: Mapping[str, Callable[..., Any]]
    float_array: Callable[[np.ndarray], Any]
    byte_array: Callable[[bytes], Any]


@dataclass(frozen=True)
class Authentication:
    """The authentication fields every hump_predictor_msgs message ends with (EN 50159).

    Attributes
    ----------
    source_id : str
        The sending source, as named in the receiver's key file; empty = unauthenticated.
    key_id : str
        The source's key that made ``code``.
    sequence : int
        Per-source sequence number [-]; :func:`to_message` leaves a release its own
        ``sequence`` (ReleaseEvent has one field for both).
    code : bytes
        The authentication code (an Ed25519 signature); empty = unauthenticated.
    """

    source_id: str = ""
    key_id: str = ""
    sequence: int = 0
    code: bytes = b""


UNAUTHENTICATED = Authentication()
"""Empty authentication fields: what a message carries before it is signed."""


def stamp_message(seconds: float, factory: MessageFactory) -> Any:
    """A ``builtin_interfaces/Time`` of ``seconds`` [s since epoch] (see s_to_sec_nanosec)."""
    sec, nanosec = s_to_sec_nanosec(seconds)
    return factory.types[TIME_TYPE](sec=sec, nanosec=nanosec)


def _header(factory: MessageFactory, stamp_s: float, frame_id: str = "") -> Any:
    return factory.types[HEADER_TYPE](stamp=stamp_message(stamp_s, factory), frame_id=frame_id)


def _not_a_value(value: object) -> InputError:
    return InputError(
        "record value",
        type(value).__name__,
        "-",
        "a WindSample, Release, Measurement, Occupancy or Envelope",
    )


def _auth_fields(auth: Authentication, factory: MessageFactory, sequence: bool) -> dict:
    fields = {
        "source_id": auth.source_id,
        "key_id": auth.key_id,
        "auth_code": factory.byte_array(auth.code),
    }
    return {**fields, "sequence": int(auth.sequence)} if sequence else fields


def to_message(
    value: Value, factory: MessageFactory, auth: Authentication = UNAUTHENTICATED
) -> Any:
    """A core value as a hump_predictor_msgs message: the inverse of the ``*_from_msg`` readers.

    Parameters
    ----------
    value : WindSample, Release, Measurement, Occupancy or Envelope
    factory : MessageFactory
        The message library's classes.
    auth : Authentication
        Its authentication fields (:mod:`hump_predictor.security` signs messages); by
        default empty: unauthenticated.  A release keeps its own sequence.

    Returns
    -------
    object
        A message of :func:`msgtype_of` ``(value)``; the envelope's rows P5, P50 and P95
        go to the ``_p05``, ``_p50`` and ``_p95`` arrays.
    """
    types = factory.types
    if isinstance(value, WindSample):
        return types[WIND_TYPE](
            header=_header(factory, value.stamp_s, value.anemometer_id),
            speed=float(value.speed_mps),
            direction_from=float(value.direction_from_deg),
            gust=float(value.gust_mps),
            **_auth_fields(auth, factory, sequence=True),
        )
    if isinstance(value, Release):
        return types[RELEASE_TYPE](
            header=_header(factory, value.stamp_s),
            cut_id=value.cut_id,
            sequence=int(value.sequence),
            speed=float(value.speed_mps),
            mass=float(value.mass_kg),
            wagon_count=int(value.wagon_count),
            loading_state=int(value.loading),
            frontal_area=float(value.frontal_area_m2),
            drag_coefficient=float(value.drag_coefficient),
            destination_track=value.destination_track,
            **_auth_fields(auth, factory, sequence=False),
        )
    if isinstance(value, Measurement):
        return types[MEASUREMENT_TYPE](
            header=_header(factory, value.stamp_s, value.detector_id),
            cut_id=value.cut_id,
            detector_id=value.detector_id,
            chainage=float(value.chainage_m),
            speed=float(value.speed_mps),
            **_auth_fields(auth, factory, sequence=True),
        )
    if isinstance(value, Occupancy):
        return types[OCCUPANCY_TYPE](
            header=_header(factory, value.stamp_s),
            track=value.track,
            free_length=float(value.free_length_m),
            wagons_standing=int(value.wagons_standing),
            **_auth_fields(auth, factory, sequence=True),
        )
    if isinstance(value, Envelope):
        return _envelope_message(value, factory, auth)
    raise _not_a_value(value)


def _envelope_message(value: Envelope, factory: MessageFactory, auth: Authentication) -> Any:
    def floats(values: object) -> Any:
        return factory.float_array(np.ascontiguousarray(values, dtype=np.float64))

    advice = value.advice
    speed, time, energy = (  # rows P5, P50, P95
        [floats(row) for row in np.asarray(a, dtype=np.float64)]
        for a in (value.speed_mps, value.time_s, value.energy_j)
    )
    return factory.types[ENVELOPE_TYPE](
        header=_header(factory, value.stamp_s),
        cut_id=value.cut_id,
        chainage_name=list(value.chainage_name),
        chainage=floats(value.chainage_m),
        speed_p05=speed[0],
        speed_p50=speed[1],
        speed_p95=speed[2],
        time_p05=time[0],
        time_p50=time[1],
        time_p95=time[2],
        energy_p05=energy[0],
        energy_p50=energy[1],
        energy_p95=energy[2],
        arrival_probability=floats(value.arrival_probability),
        wind_along_track=float(value.wind_along_track_mps),
        coupling_speed_limit=float(value.coupling_speed_limit_mps),
        coupling_overspeed_probability=float(value.coupling_overspeed_probability),
        retarder_energy_p50=float(value.retarder_energy_p50_j),
        retarder_energy_p95=float(value.retarder_energy_p95_j),
        catch_up_gap_p05=float(value.catch_up_gap_p05_s),
        season=value.season,
        calibration_id=value.calibration_id,
        samples=int(value.samples),
        status=int(value.status),
        destination_track=value.destination_track,
        coupling_chainage=float(value.coupling_chainage_m),
        catch_up_switch=value.catch_up_switch,
        retarder_name=list(advice.name),
        retarder_chainage=floats(advice.chainage_m),
        exit_speed_advice=floats(advice.advice_mps),
        exit_speed_low=floats(advice.low_mps),
        exit_speed_high=floats(advice.high_mps),
        retarder_energy_removed_p50=floats(advice.energy_p50_j),
        retarder_energy_removed_p95=floats(advice.energy_p95_j),
        **_auth_fields(auth, factory, sequence=True),
    )


def msgtype_of(value: Value) -> str:
    """The hump_predictor_msgs type name of a core value."""
    for cls, msgtype in (
        (WindSample, WIND_TYPE),
        (Release, RELEASE_TYPE),
        (Measurement, MEASUREMENT_TYPE),
        (Occupancy, OCCUPANCY_TYPE),
        (Envelope, ENVELOPE_TYPE),
    ):
        if isinstance(value, cls):
            return msgtype
    raise _not_a_value(value)


DIAGNOSTIC_LEVELS = ("OK", "WARN", "ERROR", "STALE")
"""DiagnosticReport levels: the names of DiagnosticStatus's level constants."""


def diagnostics_to_message(
    reports: Sequence[DiagnosticReport],
    stamp_s: float,
    node_name: str,
    hardware_id: str,
    factory: MessageFactory,
) -> Any:
    """Diagnostic reports as a DiagnosticArray, one status named '<node>: <report>' each.

    Parameters
    ----------
    reports : sequence of DiagnosticReport
    stamp_s : float
        Stamp of the array [s since epoch].
    node_name, hardware_id : str
    factory : MessageFactory
    """
    status_cls = factory.types[DIAGNOSTIC_STATUS_TYPE]
    key_value = factory.types[KEY_VALUE_TYPE]
    statuses = []
    for report in reports:
        if report.level not in DIAGNOSTIC_LEVELS:
            raise InputError("level", report.level, "-", f"one of {list(DIAGNOSTIC_LEVELS)}")
        statuses.append(
            status_cls(
                level=getattr(status_cls, report.level),
                name=f"{node_name}: {report.name}",
                message=report.message,
                hardware_id=hardware_id,
                values=[key_value(key=k, value=v) for k, v in report.values.items()],
            )
        )
    return factory.types[DIAGNOSTIC_ARRAY_TYPE](header=_header(factory, stamp_s), status=statuses)


# -- messages -> core values ----------------------------------------------------------------
def wind_from_msg(msg: Any) -> WindSample:
    """WindObservation -> WindSample."""
    return WindSample(
        stamp_s=stamp_to_s(msg.header.stamp),
        anemometer_id=msg.header.frame_id,
        speed_mps=msg.speed,
        direction_from_deg=msg.direction_from,
        gust_mps=msg.gust,
    )


def release_from_msg(msg: Any) -> Release:
    """ReleaseEvent -> Release; a loading_state outside LOADING_* stays a bare int, refused
    by the predictor as bad_loading_state (never silently taken as unknown)."""
    state = int(msg.loading_state)
    loading = Loading(state) if state in {m.value for m in Loading} else state
    return Release(
        stamp_s=stamp_to_s(msg.header.stamp),
        cut_id=msg.cut_id,
        sequence=int(msg.sequence),
        speed_mps=msg.speed,
        mass_kg=msg.mass,
        wagon_count=int(msg.wagon_count),
        loading=loading,
        frontal_area_m2=msg.frontal_area,
        drag_coefficient=msg.drag_coefficient,
        destination_track=msg.destination_track,
    )


def measurement_from_msg(msg: Any) -> Measurement:
    """SpeedMeasurement -> Measurement."""
    return Measurement(
        stamp_s=stamp_to_s(msg.header.stamp),
        cut_id=msg.cut_id,
        detector_id=msg.detector_id,
        chainage_m=msg.chainage,
        speed_mps=msg.speed,
    )


def occupancy_from_msg(msg: Any) -> Occupancy:
    """TrackOccupancy -> Occupancy."""
    return Occupancy(
        stamp_s=stamp_to_s(msg.header.stamp),
        track=msg.track,
        free_length_m=msg.free_length,
        wagons_standing=int(msg.wagons_standing),
    )


def envelope_from_msg(msg: Any) -> Envelope:
    """SpeedEnvelope -> Envelope."""
    return Envelope(
        cut_id=msg.cut_id,
        stamp_s=stamp_to_s(msg.header.stamp),
        chainage_name=tuple(msg.chainage_name),
        chainage_m=np.asarray(msg.chainage, dtype=float),
        speed_mps=np.array([msg.speed_p05, msg.speed_p50, msg.speed_p95], dtype=float),
        time_s=np.array([msg.time_p05, msg.time_p50, msg.time_p95], dtype=float),
        energy_j=np.array([msg.energy_p05, msg.energy_p50, msg.energy_p95], dtype=float),
        arrival_probability=np.asarray(msg.arrival_probability, dtype=float),
        wind_along_track_mps=msg.wind_along_track,
        coupling_speed_limit_mps=msg.coupling_speed_limit,
        coupling_overspeed_probability=msg.coupling_overspeed_probability,
        retarder_energy_p50_j=msg.retarder_energy_p50,
        retarder_energy_p95_j=msg.retarder_energy_p95,
        catch_up_gap_p05_s=msg.catch_up_gap_p05,
        season=msg.season,
        calibration_id=msg.calibration_id,
        samples=int(msg.samples),
        status=Status(int(msg.status)),
        destination_track=msg.destination_track,
        coupling_chainage_m=msg.coupling_chainage,
        catch_up_switch=msg.catch_up_switch,
        advice=RetarderAdvice(
            name=tuple(msg.retarder_name),
            chainage_m=np.asarray(msg.retarder_chainage, dtype=float),
            advice_mps=np.asarray(msg.exit_speed_advice, dtype=float),
            low_mps=np.asarray(msg.exit_speed_low, dtype=float),
            high_mps=np.asarray(msg.exit_speed_high, dtype=float),
            energy_p50_j=np.asarray(msg.retarder_energy_removed_p50, dtype=float),
            energy_p95_j=np.asarray(msg.retarder_energy_removed_p95, dtype=float),
        ),
    )


def auth_from_msg(msg: Any) -> Authentication:
    """The authentication fields of any hump_predictor_msgs message (rclpy's or rosbags')."""
    return Authentication(
        source_id=msg.source_id,
        key_id=msg.key_id,
        sequence=int(msg.sequence),
        code=bytes(msg.auth_code),
    )


READERS: Mapping[str, Callable[[Any], Value]] = {
    WIND_TYPE: wind_from_msg,
    RELEASE_TYPE: release_from_msg,
    MEASUREMENT_TYPE: measurement_from_msg,
    OCCUPANCY_TYPE: occupancy_from_msg,
    ENVELOPE_TYPE: envelope_from_msg,
}
"""hump_predictor_msgs type name -> its reader."""


def from_message(msg: Any) -> Value:
    """A message that names its type (``__msgtype__``, as rosbags' do) as a core value."""
    msgtype = getattr(msg, "__msgtype__", None)
    reader = READERS.get(msgtype) if isinstance(msgtype, str) else None
    if reader is None:
        raise InputError("message type", msgtype, "-", f"one of {sorted(READERS)}")
    return reader(msg)
