"""Writing rosbag2 bags without ROS (the ``rosbags`` library), atomically.

:class:`BagWriter` builds a bag in a hidden sibling directory and renames it into place
when complete, so after any error nothing is left at the output path.  The metadata is
rosbag2 version 9 (Jazzy's); every connection carries the message definition and type hash
(:mod:`hump_predictor.bags.typestore`) and, for a yard topic, the QoS the node offers
(:func:`role_qos`, from :data:`hump_predictor.interface.QOS`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hump_predictor.bags.records import STORAGES, Record, canonical_topic
from hump_predictor.bags.typestore import message_factory, typestore
from hump_predictor.checks import InputError
from hump_predictor.interface import (
    QOS,
    ROLES,
    TYPE_ROLES,
    TopicQos,
    Value,
    msgtype_of,
    to_message,
)

BAG_VERSION: Literal[9] = 9  # rosbag2 metadata version written by ROS 2 Jazzy


# -- QoS --------------------------------------------------------------------------------------
def offered_qos(qos: TopicQos) -> Any:
    """``qos`` as the rosbags ``Qos`` stored with a topic (unset times: the middleware's
    defaults, as rclpy's profiles leave them)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    zero = QosTime(0, 0)  # RMW_DURATION_UNSPECIFIED: the middleware default
    deadline = zero
    if qos.deadline_s is not None:
        total_ns = round(qos.deadline_s * 1e9)
        deadline = QosTime(total_ns // 1_000_000_000, total_ns % 1_000_000_000)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=qos.depth,
        reliability=QosReliability[qos.reliability.name],
        durability=QosDurability[qos.durability.name],
        deadline=deadline,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


def role_qos(role: str) -> Any:
    """The offered QoS stored with a topic of ``role``: :data:`hump_predictor.interface.QOS`.

    ``wind``: BEST_EFFORT, KEEP_LAST 200, VOLATILE; ``release`` and ``measured_speed``:
    RELIABLE, KEEP_LAST 1000, VOLATILE; ``track_occupancy``: RELIABLE, KEEP_LAST 100,
    TRANSIENT_LOCAL; ``envelope``: RELIABLE, KEEP_LAST 50, TRANSIENT_LOCAL.
    """
    if role not in ROLES:
        raise InputError("role", role, "-", f"one of {list(ROLES)}")
    return offered_qos(QOS[role])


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
        self._messages = message_factory(self.store)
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
            name, time_ns, self.store.serialize_cdr(to_message(value, self._messages), msgtype)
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
        [ns since epoch], ``value`` a WindSample, Release, Measurement, Occupancy or
        Envelope; one type per topic.  Written in the given order.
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
