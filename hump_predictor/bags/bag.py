"""rosbag2 bags of the yard's topics, read and written without ROS (the ``rosbags`` library).

A bag holds WindObservation, ReleaseEvent, SpeedMeasurement and SpeedEnvelope messages as
CDR, exactly as ``ros2 bag record`` stores them; this module converts them from and to the
core values (:class:`~hump_predictor.service.events.WindSample`,
:class:`~hump_predictor.service.events.Release`,
:class:`~hump_predictor.service.events.Measurement`,
:class:`~hump_predictor.service.envelope.Envelope`).

Types: :func:`typestore` is rosbags' ROS 2 Jazzy store plus the four hump_predictor_msgs
types parsed from ``msg_defs/msg/*.msg``.  Every connection a bag gets from this module
carries the message definition (``ros2msg``, with its dependencies) and the RIHS01 type
hash; both are what rosidl generates for the same files, so ``ros2 bag info`` and
``ros2 bag play`` of a real Jazzy installation accept the bags.  The metadata is rosbag2
version 9 (Jazzy's) and each topic carries the QoS the node uses (:data:`ROLE_QOS`).

Topics are stored fully qualified (``/wind``), as ``ros2 bag record`` stores them; every
function here accepts ``wind`` and ``/wind`` alike.  A record is ``(topic, time_ns, value)``
where ``time_ns`` is the receive time [ns since epoch] (the rosbag2 message timestamp).

Writing is atomic (:class:`BagWriter`): the bag is built in a hidden sibling directory and
renamed into place when complete, so after any error nothing is left at the output path.
Reading (:func:`read_bag`) refuses, with an :class:`~hump_predictor.checks.InputError`
naming the path and the problem: a path that is not a bag, unreadable metadata, a truncated
or corrupt storage file, a topic of the wrong type, a type recorded with another message
definition, and missing required topics.

:func:`synth_bag` writes synthetic recorded days
(:func:`hump_predictor.synthetic.generator.generate_stream`) with their truth.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hump_predictor.checks import InputError, in_range
from hump_predictor.physics.profile import Profile
from hump_predictor.service.envelope import Envelope, envelope_from_msg
from hump_predictor.service.events import (
    Measurement,
    Release,
    WindSample,
    measurement_from_msg,
    release_from_msg,
    wind_from_msg,
)
from hump_predictor.synthetic.generator import SEASONS, WindModel, generate_stream, write_jsonl

PACKAGE = "hump_predictor_msgs"
WIND_TYPE = f"{PACKAGE}/msg/WindObservation"
RELEASE_TYPE = f"{PACKAGE}/msg/ReleaseEvent"
MEASUREMENT_TYPE = f"{PACKAGE}/msg/SpeedMeasurement"
ENVELOPE_TYPE = f"{PACKAGE}/msg/SpeedEnvelope"
MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
"""The .msg files of hump_predictor_msgs in a source checkout."""

ROLES = ("wind", "release", "measured_speed", "envelope")
"""The topic roles, also the default topic names (relative)."""
INPUT_ROLES = ("wind", "release", "measured_speed")
"""The roles the node subscribes to."""
ROLE_TYPES = {
    "wind": WIND_TYPE,
    "release": RELEASE_TYPE,
    "measured_speed": MEASUREMENT_TYPE,
    "envelope": ENVELOPE_TYPE,
}
TYPE_ROLES = {msgtype: role for role, msgtype in ROLE_TYPES.items()}
DEFAULT_TOPICS = {role: f"/{role}" for role in ROLES}
"""Role -> topic name as stored in a bag."""
ROLES_EXPECTED = dict(ROLE_TYPES)
"""Default ``expected`` of :func:`read_bag`: topic ``wind`` must be a WindObservation, etc."""
STORAGES = ("mcap", "sqlite3")
BAG_VERSION = 9  # rosbag2 metadata version written by ROS 2 Jazzy
SECONDS_PER_DAY = 86_400.0
DEFAULT_START_S = 1_767_592_800.0
"""Start of the first synthetic day: 2026-01-05 06:00:00 UTC [s since epoch]."""

Value = WindSample | Release | Measurement | Envelope
Record = tuple[str, int, Value]
"""(topic, receive time [ns since epoch], core value)."""


# -- types -----------------------------------------------------------------------------------
def _msg_dir_candidates() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    shares = [Path(p) / "share" / PACKAGE / "msg" for p in [*prefixes, sys.prefix]]
    return [MSG_DIR, *shares]


def find_msg_dir(msg_dir: str | Path | None = None) -> Path:
    """The directory of the hump_predictor_msgs ``.msg`` files.

    Parameters
    ----------
    msg_dir : str or Path, optional
        Explicit directory.  By default ``msg_defs/msg`` of the source tree, else
        ``share/hump_predictor_msgs/msg`` of an installed prefix (``AMENT_PREFIX_PATH``,
        then this interpreter's prefix).
    """
    candidates = [Path(msg_dir)] if msg_dir is not None else _msg_dir_candidates()
    for path in candidates:
        if all((path / f"{t.rsplit('/', 1)[1]}.msg").is_file() for t in ROLE_TYPES.values()):
            return path.resolve()
    raise InputError(
        "msg_dir",
        str(candidates[0]) if msg_dir is not None else [str(c) for c in candidates],
        "directory",
        "a directory holding WindObservation.msg, ReleaseEvent.msg, "
        "SpeedMeasurement.msg and SpeedEnvelope.msg",
    )


@functools.lru_cache(maxsize=4)
def _typestore(msg_dir: Path) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for msgtype in ROLE_TYPES.values():
        path = msg_dir / f"{msgtype.rsplit('/', 1)[1]}.msg"
        try:
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), msgtype))
        except Exception as err:  # a parse error of rosbags names the line
            raise InputError(
                "msg_dir", str(path), "file", f"a valid ROS 2 .msg definition ({err})"
            ) from None
    store.register(types)
    return store


def typestore(msg_dir: str | Path | None = None) -> Any:
    """rosbags' ROS 2 Jazzy typestore with the four hump_predictor_msgs types registered.

    Parameters
    ----------
    msg_dir : str or Path, optional
        Where the ``.msg`` files are (see :func:`find_msg_dir`).

    Returns
    -------
    rosbags.typesys.store.Typestore
        Cached per directory; computes the message definitions and RIHS01 type hashes.
    """
    return _typestore(find_msg_dir(msg_dir))


def canonical_topic(name: str) -> str:
    """``wind`` -> ``/wind``: the fully qualified form a bag stores."""
    if not isinstance(name, str) or not name.strip("/"):
        raise InputError("topic", name, "-", "a non-empty topic name")
    return name if name.startswith("/") else f"/{name}"


# -- core values <-> rosbags messages ------------------------------------------------------------
def s_to_sec_nanosec(seconds: float) -> tuple[int, int]:
    """Seconds since the epoch [s] to ROS (sec, nanosec); the rule of ``conversions.s_to_stamp``.

    Non-finite or negative seconds give (0, 0).
    """
    if not math.isfinite(seconds) or seconds < 0:
        return 0, 0
    sec = math.floor(seconds)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return min(int(sec), 2**31 - 1), int(nanosec)


def stamp_ns(seconds: float) -> int:
    """The message stamp of ``seconds`` [s since epoch] as integer nanoseconds [ns]."""
    sec, nanosec = s_to_sec_nanosec(seconds)
    return sec * 1_000_000_000 + nanosec


def _header(store: Any, stamp_s: float, frame_id: str = "") -> Any:
    sec, nanosec = s_to_sec_nanosec(stamp_s)
    time_cls = store.types["builtin_interfaces/msg/Time"]
    return store.types["std_msgs/msg/Header"](
        stamp=time_cls(sec=sec, nanosec=nanosec), frame_id=frame_id
    )


def _f64(values: Any) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64)


def to_message(value: Value, store: Any | None = None) -> Any:
    """A core value as a rosbags message: the inverse of the ``*_from_msg`` readers.

    Parameters
    ----------
    value : WindSample, Release, Measurement or Envelope
    store : Typestore, optional
        :func:`typestore` by default.

    Returns
    -------
    object
        A rosbags message instance of the matching hump_predictor_msgs type; field values
        as ``hump_predictor.ros.conversions`` sets them for rclpy.
    """
    store = typestore() if store is None else store
    types = store.types
    if isinstance(value, WindSample):
        return types[WIND_TYPE](
            header=_header(store, value.stamp_s, value.anemometer_id),
            speed=float(value.speed_mps),
            direction_from=float(value.direction_from_deg),
            gust=float(value.gust_mps),
        )
    if isinstance(value, Release):
        return types[RELEASE_TYPE](
            header=_header(store, value.stamp_s),
            cut_id=value.cut_id,
            sequence=int(value.sequence),
            speed=float(value.speed_mps),
            mass=float(value.mass_kg),
            wagon_count=int(value.wagon_count),
            loading_state=int(value.loading),
            frontal_area=float(value.frontal_area_m2),
            drag_coefficient=float(value.drag_coefficient),
        )
    if isinstance(value, Measurement):
        return types[MEASUREMENT_TYPE](
            header=_header(store, value.stamp_s, value.detector_id),
            cut_id=value.cut_id,
            detector_id=value.detector_id,
            chainage=float(value.chainage_m),
            speed=float(value.speed_mps),
        )
    if isinstance(value, Envelope):
        speed, time, energy = (_f64(a) for a in (value.speed_mps, value.time_s, value.energy_j))
        return types[ENVELOPE_TYPE](
            header=_header(store, value.stamp_s),
            cut_id=value.cut_id,
            chainage_name=list(value.chainage_name),
            chainage=_f64(value.chainage_m),
            speed_p05=speed[0],
            speed_p50=speed[1],
            speed_p95=speed[2],
            time_p05=time[0],
            time_p50=time[1],
            time_p95=time[2],
            energy_p05=energy[0],
            energy_p50=energy[1],
            energy_p95=energy[2],
            arrival_probability=_f64(value.arrival_probability),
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
        )
    raise InputError(
        "record value", type(value).__name__, "-", "a WindSample, Release, Measurement or Envelope"
    )


_READERS = {
    WIND_TYPE: wind_from_msg,
    RELEASE_TYPE: release_from_msg,
    MEASUREMENT_TYPE: measurement_from_msg,
    ENVELOPE_TYPE: envelope_from_msg,
}


def from_message(msg: Any) -> Value:
    """A deserialised hump_predictor_msgs message (rosbags or rclpy) as a core value."""
    msgtype = getattr(msg, "__msgtype__", None)
    if msgtype not in _READERS:
        raise InputError("message type", msgtype, "-", f"one of {sorted(_READERS)}")
    return _READERS[msgtype](msg)


def msgtype_of(value: Value) -> str:
    """The hump_predictor_msgs type name of a core value."""
    for cls, msgtype in (
        (WindSample, WIND_TYPE),
        (Release, RELEASE_TYPE),
        (Measurement, MEASUREMENT_TYPE),
        (Envelope, ENVELOPE_TYPE),
    ):
        if isinstance(value, cls):
            return msgtype
    raise InputError(
        "record value", type(value).__name__, "-", "a WindSample, Release, Measurement or Envelope"
    )


# -- QoS --------------------------------------------------------------------------------------
def _qos(reliable: bool, depth: int, transient_local: bool = False) -> Any:
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    zero = QosTime(0, 0)  # RMW_DURATION_UNSPECIFIED: the middleware default
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=zero,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


def role_qos(role: str) -> Any:
    """The offered QoS stored with a topic of ``role``: that of ``hump_predictor.ros.node``.

    ``wind``: BEST_EFFORT, KEEP_LAST 200, VOLATILE; ``release`` and ``measured_speed``:
    RELIABLE, KEEP_LAST 1000, VOLATILE; ``envelope``: RELIABLE, KEEP_LAST 50, TRANSIENT_LOCAL.
    """
    if role == "wind":
        return _qos(False, 200)
    if role in ("release", "measured_speed"):
        return _qos(True, 1000)
    if role == "envelope":
        return _qos(True, 50, transient_local=True)
    raise InputError("role", role, "-", f"one of {list(ROLES)}")


# -- writing ------------------------------------------------------------------------------------
def _storage_plugin(storage: str) -> Any:
    from rosbags.rosbag2 import StoragePlugin

    if storage not in STORAGES:
        raise InputError("storage", storage, "-", f"one of {list(STORAGES)}")
    return StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3


def check_new_path(path: str | Path, field: str = "out") -> Path:
    """``path`` as a Path if nothing exists there and its parent directory does."""
    path = Path(path)
    if not path.name or path.name in (".", ".."):
        raise InputError(field, str(path), "path", "a path ending in a file name")
    if path.exists() or path.is_symlink():
        raise InputError(
            field, str(path), "path", "a path that does not exist yet (bags are never overwritten)"
        )
    if not path.parent.is_dir():
        raise InputError(
            field,
            str(path),
            "path",
            f"a path in an existing directory ({path.parent} does not exist)",
        )
    return path


class BagWriter:
    """Writes one rosbag2 bag atomically; use as a context manager.

    The bag is written into a hidden sibling directory ``.<name>.<random>.partial/<name>``
    and renamed to ``path`` by :meth:`close`; :meth:`abort` (called on any exception in the
    ``with`` block) removes everything.  A process killed with SIGKILL can leave the hidden
    sibling behind, never a half-written bag at ``path``.

    Parameters
    ----------
    path : str or Path
        The bag directory to create; it must not exist (an existing path is refused).
    storage : str
        ``mcap`` (default, Jazzy's default) or ``sqlite3``.
    store : Typestore, optional
        :func:`typestore` by default.
    """

    def __init__(self, path: str | Path, storage: str = "mcap", store: Any | None = None) -> None:
        self.path = check_new_path(path)
        self.storage = storage
        self._plugin = _storage_plugin(storage)
        self.store = typestore() if store is None else store
        self._tmp: Path | None = None
        self._writer: Any = None
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}

    def open(self) -> BagWriter:
        """Create the hidden directory and open the storage."""
        from rosbags.rosbag2 import Writer

        self._tmp = Path(
            tempfile.mkdtemp(prefix=f".{self.path.name}.", suffix=".partial", dir=self.path.parent)
        )
        try:
            self._writer = Writer(
                self._tmp / self.path.name, version=BAG_VERSION, storage_plugin=self._plugin
            )
            self._writer.open()
        except BaseException:
            self.abort()
            raise
        return self

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Any] | None = None) -> str:
        """Register ``topic`` of ``msgtype`` (with its definition and hash); returns its name.

        ``qos`` are the offered QoS profiles to store; by default :func:`role_qos` of the
        type's role (none for a type of another package).
        """
        name = canonical_topic(topic)
        if self._writer is None:
            raise InputError("bag", str(self.path), "-", "an open BagWriter (call open())")
        if name in self._connections:
            if self._connections[name].msgtype != msgtype:
                raise InputError(
                    f"topic {name}",
                    msgtype,
                    "-",
                    f"one type per topic ({self._connections[name].msgtype})",
                )
            return name
        if msgtype not in self.store.types:
            raise InputError(f"topic {name}", msgtype, "-", "a message type of the typestore")
        if qos is None:
            qos = [role_qos(TYPE_ROLES[msgtype])] if msgtype in TYPE_ROLES else []
        self._connections[name] = self._writer.add_connection(
            name, msgtype, typestore=self.store, offered_qos_profiles=list(qos)
        )
        self.counts[name] = 0
        return name

    def write_raw(self, topic: str, time_ns: int, data: bytes | memoryview) -> None:
        """Write serialised CDR ``data`` received at ``time_ns`` [ns since epoch] on ``topic``."""
        name = canonical_topic(topic)
        connection = self._connections.get(name)
        if connection is None:
            raise InputError("topic", name, "-", f"a registered topic {sorted(self._connections)}")
        if (
            isinstance(time_ns, bool)
            or not isinstance(time_ns, int | np.integer)
            or not 0 <= time_ns < 2**63
        ):
            raise InputError("time_ns", time_ns, "ns", "an integer in [0, 2^63)")
        self._writer.write(connection, int(time_ns), data)
        self.counts[name] += 1

    def write(self, topic: str, time_ns: int, value: Value) -> None:
        """Serialise a core value and write it (the topic is registered on first use)."""
        msgtype = msgtype_of(value)
        name = self.add_topic(topic, msgtype)
        self.write_raw(
            name, time_ns, self.store.serialize_cdr(to_message(value, self.store), msgtype)
        )

    def close(self) -> Path:
        """Finish the bag and move it to ``path``; returns ``path``."""
        if self._writer is None or self._tmp is None:
            raise InputError("bag", str(self.path), "-", "an open BagWriter")
        try:
            self._writer.close()
            self._writer = None
            if self.path.exists() or self.path.is_symlink():
                raise InputError(
                    "out",
                    str(self.path),
                    "path",
                    "a path that does not exist yet (created while writing)",
                )
            os.rename(self._tmp / self.path.name, self.path)
        except BaseException:
            self.abort()
            raise
        shutil.rmtree(self._tmp, ignore_errors=True)
        self._tmp = None
        return self.path

    def abort(self) -> None:
        """Discard everything written so far."""
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.abort()
            except Exception:  # the files are removed below anyway
                pass
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_bag(
    path: str | Path, records: Iterable[Record], storage: str = "mcap", store: Any | None = None
) -> dict[str, int]:
    """Write core values to a new bag, atomically.

    Parameters
    ----------
    path : str or Path
        Bag directory to create; an existing path is refused.
    records : iterable of (topic, time_ns, value)
        ``topic`` any name (``wind`` is stored as ``/wind``), ``time_ns`` the receive time
        [ns since epoch], ``value`` a WindSample, Release, Measurement or Envelope; one type
        per topic.  Written in the given order.
    storage : str
        ``mcap`` or ``sqlite3``.
    store : Typestore, optional

    Returns
    -------
    dict of str to int
        Messages written per (fully qualified) topic.
    """
    with BagWriter(path, storage, store) as writer:
        for topic, time_ns, value in records:
            writer.write(topic, time_ns, value)
    return dict(writer.counts)


# -- reading -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    name : str
        As stored (fully qualified).
    msgtype : str
    count : int
        Messages, from the metadata.
    digest : str
        The RIHS01 type hash recorded with it ('' if none).
    definition : str
        The recorded message definition ('' if none).
    qos : list
        The offered QoS profiles recorded with it (rosbags ``Qos``).
    """

    name: str
    msgtype: str
    count: int
    digest: str
    definition: str
    qos: list


@dataclass(frozen=True)
class BagInfo:
    """What ``ros2 bag info`` shows.

    Attributes
    ----------
    path : Path
    storage : str
        ``mcap`` or ``sqlite3``.
    start_ns, end_ns : int
        First and last message time [ns since epoch] (0 when empty).
    message_count : int
    topics : dict of str to TopicInfo
    """

    path: Path
    storage: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: dict[str, TopicInfo]


def _bag_error(path: Path, problem: str) -> InputError:
    return InputError("bag", str(path), "rosbag2", problem)


class _OpenBag:
    """A rosbags Reader whose every failure becomes an InputError naming the bag."""

    def __init__(self, path: str | Path) -> None:
        from rosbags.rosbag2 import Reader

        self.path = Path(path)
        if not self.path.exists():
            raise _bag_error(self.path, "an existing bag directory or .mcap/.db3 file")
        if self.path.is_dir() and not (self.path / "metadata.yaml").is_file():
            raise _bag_error(self.path, "a rosbag2 bag directory (it has no metadata.yaml)")
        try:
            self.reader = Reader(self.path)
            self.reader.open()
        except Exception as err:
            raise _bag_error(
                self.path,
                f"a readable rosbag2 bag with intact metadata and "
                f"storage files ({type(err).__name__}: {err})",
            ) from None

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:  # closing a broken bag must not hide the first error
            pass

    def __enter__(self) -> _OpenBag:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _storage_of(path: Path) -> str:
    files = [path] if path.is_file() else list(path.iterdir())
    return "sqlite3" if any(f.suffix == ".db3" for f in files) else "mcap"


def bag_info(path: str | Path) -> BagInfo:
    """The topics, types, hashes, definitions and counts of a bag (see :class:`BagInfo`)."""
    with _OpenBag(path) as bag:
        reader = bag.reader
        topics = {}
        for conn in reader.connections:
            qos = list(getattr(conn.ext, "offered_qos_profiles", []) or [])
            topics[conn.topic] = TopicInfo(
                conn.topic,
                conn.msgtype,
                int(conn.msgcount),
                conn.digest or "",
                conn.msgdef.data or "",
                qos,
            )
        count = int(reader.message_count)
        return BagInfo(
            bag.path,
            _storage_of(bag.path),
            int(reader.start_time) if count else 0,
            int(reader.end_time) - 1 if count else 0,
            count,
            topics,
        )


@dataclass(frozen=True)
class RawRecord:
    """One message as stored, and as a core value.

    Attributes
    ----------
    topic : str
        As stored (fully qualified).
    time_ns : int
        Receive time [ns since epoch].
    msgtype : str
    data : bytes
        The CDR bytes as recorded.
    value : WindSample, Release, Measurement or Envelope
    """

    topic: str
    time_ns: int
    msgtype: str
    data: bytes
    value: Value


def _select(
    bag: _OpenBag,
    store: Any,
    topics: Sequence[str] | None,
    required: Sequence[str],
    expected: Mapping[str, str],
) -> list[Any]:
    path = bag.path
    wanted = None if topics is None else {canonical_topic(t) for t in topics}
    needed = {canonical_topic(t) for t in required}
    expect = {canonical_topic(k): v for k, v in expected.items()}
    present: dict[str, int] = {}
    selected = []
    for conn in bag.reader.connections:
        name = canonical_topic(conn.topic)
        present[name] = present.get(name, 0) + int(conn.msgcount)
        want = expect.get(name)
        asked = wanted is not None and name in wanted
        if not (wanted is None or asked or name in needed):
            continue
        if want is not None and conn.msgtype != want:
            raise _bag_error(path, f"topic {name} of type {want} (it is {conn.msgtype})")
        if conn.msgtype not in _READERS:
            if asked:
                raise _bag_error(
                    path,
                    f"topic {name} of a hump_predictor_msgs type "
                    f"{sorted(_READERS)} (it is {conn.msgtype})",
                )
            continue
        digest = store.hash_rihs01(conn.msgtype)
        if conn.digest and conn.digest != digest:
            raise _bag_error(
                path,
                f"topic {name} recorded with this build's definition of "
                f"{conn.msgtype} (bag hash {conn.digest}, this build {digest})",
            )
        if wanted is None or asked:
            selected.append(conn)
    missing = sorted(t for t in needed if present.get(t, 0) == 0)
    if missing:
        raise _bag_error(
            path,
            f"messages on the required topic(s) {missing} (the bag has "
            f"{dict(sorted(present.items()))})",
        )
    return selected


def iter_raw(
    path: str | Path,
    topics: Sequence[str] | None = None,
    required: Sequence[str] = (),
    expected: Mapping[str, str] | None = None,
    store: Any | None = None,
) -> Iterator[RawRecord]:
    """The messages of a bag in storage (receive-time) order, lazily.

    Parameters are those of :func:`read_bag`.  Problems found before the first message
    (not a bag, wrong types, missing topics) raise at the first ``next()``; a corrupt
    message or a storage file shorter than its metadata says raises when reached.
    """
    store = typestore() if store is None else store
    expected = dict(ROLES_EXPECTED if expected is None else expected)
    with _OpenBag(path) as bag:
        selected = _select(bag, store, topics, required, expected)
        if not selected:
            return
        counts = {conn.id: 0 for conn in selected}
        time_ns = None
        try:
            for conn, time_ns, data in bag.reader.messages(connections=selected):
                raw = bytes(data)
                msg = store.deserialize_cdr(raw, conn.msgtype)
                counts[conn.id] += 1
                yield RawRecord(conn.topic, int(time_ns), conn.msgtype, raw, from_message(msg))
        except InputError:
            raise
        except Exception as err:
            where = "" if time_ns is None else f" near time_ns {time_ns}"
            raise _bag_error(
                bag.path,
                f"an intact storage file (reading failed{where}: {type(err).__name__}: {err})",
            ) from None
        for conn in selected:
            if conn.msgcount and counts[conn.id] != conn.msgcount:
                raise _bag_error(
                    bag.path,
                    f"an intact storage file: the metadata promises "
                    f"{conn.msgcount} messages on {conn.topic}, the storage "
                    f"holds {counts[conn.id]} (truncated?)",
                )


def read_raw(
    path: str | Path,
    topics: Sequence[str] | None = None,
    required: Sequence[str] = (),
    expected: Mapping[str, str] | None = None,
    store: Any | None = None,
) -> list[RawRecord]:
    """All messages of a bag with their CDR bytes (:class:`RawRecord`); see :func:`read_bag`."""
    return list(iter_raw(path, topics, required, expected, store))


def read_bag(
    path: str | Path,
    topics: Sequence[str] | None = None,
    required: Sequence[str] = (),
    expected: Mapping[str, str] | None = None,
    store: Any | None = None,
) -> list[Record]:
    """The hump_predictor_msgs messages of a bag as core values, in receive-time order.

    Parameters
    ----------
    path : str or Path
        A rosbag2 directory (mcap or sqlite3), or a bare ``.mcap``/``.db3`` file.
    topics : sequence of str, optional
        Only these topics (``wind`` or ``/wind``); each must be of a hump_predictor_msgs
        type.  By default every topic of one of the four types; topics of other types
        (e.g. ``/diagnostics``) are skipped.
    required : sequence of str
        Topics that must hold at least one message, e.g. ``("release",)``.
    expected : mapping of str to str, optional
        Topic name -> the type it must have; :data:`ROLES_EXPECTED` by default (``wind``
        is a WindObservation, ``release`` a ReleaseEvent, ...).
    store : Typestore, optional

    Returns
    -------
    list of (topic, time_ns, value)
        ``topic`` as stored, ``time_ns`` the receive time [ns since epoch], ``value`` the
        core value read with the ``*_from_msg`` readers.

    Raises
    ------
    InputError
        Naming the path and the problem: not a bag, unreadable metadata, truncated or
        corrupt storage, a topic of the wrong type, a type hash that differs from this
        build's, or a required topic without messages.
    """
    return [
        (r.topic, r.time_ns, r.value) for r in iter_raw(path, topics, required, expected, store)
    ]


# -- synthetic recorded days ----------------------------------------------------------------------
WIND_REGIMES: dict[str, dict[str, float]] = {
    "calm": {"mean_speed_mps": 1.5, "speed_std_mps": 0.7, "turbulence_std_mps": 0.2},
    "breezy": {"mean_speed_mps": 6.0, "speed_std_mps": 2.0, "turbulence_std_mps": 0.3},
    "windy": {"mean_speed_mps": 12.0, "speed_std_mps": 3.0, "turbulence_std_mps": 0.8},
}
"""Illustrative wind regimes of a synthetic day (WindModel fields), drawn per day."""
WIND_REGIME_WEIGHTS = (0.3, 0.5, 0.2)


@dataclass(frozen=True)
class SynthResult:
    """What :func:`synth_bag` wrote.

    Attributes
    ----------
    bag, truth : Path
        The bag directory and its truth sidecar (JSON lines, one record per cut).
    days : int
    wind, releases, measurements : int
        Messages per input topic.
    start_ns, end_ns : int
        First and last receive time [ns since epoch].
    """

    bag: Path
    truth: Path
    days: int
    wind: int
    releases: int
    measurements: int
    start_ns: int
    end_ns: int


def truth_path_for(bag: str | Path) -> Path:
    """The truth sidecar of a synthetic bag: ``<bag>.truth.jsonl`` next to the directory."""
    bag = Path(bag)
    return bag.with_name(bag.name + ".truth.jsonl")


def _day_plan(seed: int, day: int) -> tuple[int, str, float]:
    rng = np.random.default_rng([seed, day])
    day_seed = int(rng.integers(0, 2**31 - 1))
    regime = str(rng.choice(list(WIND_REGIMES), p=WIND_REGIME_WEIGHTS))
    direction = float(rng.uniform(0.0, 360.0))
    return day_seed, regime, direction


def synth_bag(
    out: str | Path,
    *,
    days: int = 1,
    seasons: Sequence[str] = ("summer",),
    seed: int = 0,
    duration_s: float = 3600.0,
    start_s: float = DEFAULT_START_S,
    release_interval_s: float = 20.0,
    storage: str = "mcap",
    topics: Mapping[str, str] | None = None,
    profile: Profile | None = None,
    track_bearing_deg: float = 180.0,
    truth_path: str | Path | None = None,
    store: Any | None = None,
) -> SynthResult:
    """Write synthetic recorded yard days to a new bag, with their truth.

    Day ``d`` (0, 1, ...) is one
    :func:`~hump_predictor.synthetic.generator.generate_stream` starting at
    ``start_s + d * 86400`` s, with season ``seasons[d % len(seasons)]``, its own seed and a
    wind regime (:data:`WIND_REGIMES`, calm/breezy/windy, and a wind direction) drawn
    from ``(seed, d)``.  Loads, wagon counts, overrides, release-radar and detector noise are
    the generator's.  Cut ids are made unique over the days (``D01-C0001``) and sequence
    numbers run on across days, as one release source would count.  Every message is
    recorded at its stamp: ``time_ns`` = the header stamp in ns.

    Parameters
    ----------
    out : str or Path
        Bag directory to create (refused if it exists).
    days : int
        Number of days, in [1, 366].
    seasons : sequence of str
        Seasons of the days, cycled; each one of
        :data:`hump_predictor.synthetic.generator.SEASONS`.
    seed : int
        Seed of the whole recording, >= 0.
    duration_s : float
        Span of the releases per day [s], in (0, 86400].
    start_s : float
        Start of day 0 [s since epoch]; a fixed past instant by default, so a live replay
        never sends stamps in the node's future.
    release_interval_s : float
        Mean time between releases [s]; the jitter is a fifth of it, at most 4 s.
    storage : str
        ``mcap`` or ``sqlite3``.
    topics : mapping of str to str, optional
        Role (``wind``, ``release``, ``measured_speed``) -> topic name; :data:`DEFAULT_TOPICS`.
    profile : Profile, optional
        The yard; the default yard otherwise.
    track_bearing_deg : float
        Direction of motion [deg from north].
    truth_path : str or Path, optional
        The truth sidecar; :func:`truth_path_for` (``<out>.truth.jsonl``) by default.  One
        JSON object per cut
        (:meth:`~hump_predictor.synthetic.generator.SyntheticStream.truth_records`)
        plus ``day``, ``day_seed``, ``wind_regime``, ``sequence`` and ``release_time_ns``
        (the release's ``time_ns`` in the bag).
    store : Typestore, optional

    Returns
    -------
    SynthResult
    """
    if isinstance(days, bool) or not isinstance(days, int) or not 1 <= days <= 366:
        raise InputError("days", days, "-", "an integer in [1, 366]")
    seasons = list(seasons)
    if not seasons or any(s not in SEASONS for s in seasons):
        raise InputError("seasons", seasons, "-", f"a non-empty list of {list(SEASONS)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", seed, "-", "a non-negative integer")
    in_range("duration_s", duration_s, "s", 0.0, SECONDS_PER_DAY, low_open=True)
    in_range("start_s", start_s, "s", 0.0, 2**31 - 1 - days * SECONDS_PER_DAY)
    interval = in_range("release_interval_s", release_interval_s, "s", 0.0, 3600.0, low_open=True)
    names = dict(DEFAULT_TOPICS)
    for role, name in (topics or {}).items():
        if role not in INPUT_ROLES:
            raise InputError("topics", role, "-", f"a role of {list(INPUT_ROLES)}")
        names[role] = canonical_topic(name)
    out = check_new_path(out)
    truth = check_new_path(truth_path_for(out) if truth_path is None else truth_path, "truth_path")
    role_of = {WindSample: "wind", Release: "release", Measurement: "measured_speed"}
    records: list[Record] = []
    truth_records: list[dict[str, object]] = []
    sequence = 0
    for day in range(days):
        day_seed, regime, direction = _day_plan(seed, day)
        stream = generate_stream(
            start_s + day * SECONDS_PER_DAY,
            duration_s,
            seed=day_seed,
            season=seasons[day % len(seasons)],
            track_bearing_deg=track_bearing_deg,
            release_interval_s=interval,
            release_jitter_s=min(4.0, 0.2 * interval),
            profile=profile,
            wind=WindModel(direction_from_deg=direction, **WIND_REGIMES[regime]),
        )
        rename = {t.cut_id: f"D{day + 1:02d}-{t.cut_id}" for t in stream.truth}
        sequences = {r.cut_id: r.sequence + sequence for r in stream.releases}
        for event in stream.events:
            if isinstance(event, Release):
                event = dataclasses.replace(
                    event, cut_id=rename[event.cut_id], sequence=sequences[event.cut_id]
                )
            elif isinstance(event, Measurement):
                event = dataclasses.replace(event, cut_id=rename[event.cut_id])
            records.append((names[role_of[type(event)]], stamp_ns(event.stamp_s), event))
        for record, cut in zip(stream.truth_records(), stream.truth, strict=True):
            record.update(
                cut_id=rename[cut.cut_id],
                day=day,
                day_seed=day_seed,
                wind_regime=regime,
                sequence=sequences[cut.cut_id],
                release_time_ns=stamp_ns(cut.release_stamp_s),
            )
            truth_records.append(record)
        sequence += len(stream.truth)
    partial = truth.with_name(f".{truth.name}.partial")
    try:
        write_jsonl(partial, truth_records)
        counts = write_bag(out, records, storage, store)
        os.replace(partial, truth)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    times = [r[1] for r in records]
    return SynthResult(
        out,
        truth,
        days,
        counts.get(names["wind"], 0),
        counts.get(names["release"], 0),
        counts.get(names["measured_speed"], 0),
        min(times, default=0),
        max(times, default=0),
    )
