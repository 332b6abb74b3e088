"""Reading rosbag2 bags of the yard's topics without ROS (the ``rosbags`` library).

The messages are CDR, exactly as ``ros2 bag record`` stores them; they are read back as
core values with the readers of :mod:`hump_predictor.interface`.  Reading refuses, with an
:class:`~hump_predictor.checks.InputError` naming the path and the problem: a path that is
not a bag, unreadable metadata, a truncated or corrupt storage file, a topic of the wrong
type, a type recorded with another message definition, and missing required topics.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hump_predictor.bags.records import Record, canonical_topic
from hump_predictor.bags.typestore import typestore
from hump_predictor.checks import InputError
from hump_predictor.interface import READERS, ROLE_TYPES, Value, from_message
from hump_predictor.security.checks import Policy, Verifier
from hump_predictor.security.keys import load_trusted_keys

ROLES_EXPECTED = dict(ROLE_TYPES)
"""Default ``expected`` of :func:`read_bag`: topic ``wind`` must be a WindObservation, etc."""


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
    value : WindSample, Release, Measurement, Occupancy or Envelope
    message : object
        The deserialised (rosbags) message, with its authentication fields, for
        :class:`hump_predictor.security.checks.Verifier`.
    """

    topic: str
    time_ns: int
    msgtype: str
    data: bytes
    value: Value
    message: Any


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
        if conn.msgtype not in READERS:
            if asked:
                raise _bag_error(
                    path,
                    f"topic {name} of a hump_predictor_msgs type "
                    f"{sorted(READERS)} (it is {conn.msgtype})",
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
                yield RawRecord(
                    conn.topic, int(time_ns), conn.msgtype, raw, from_message(msg), msg
                )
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
        type.  By default every topic of one of the five types; topics of other types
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


@dataclass(frozen=True)
class BagVerification:
    """The authentication of every message of a bag (:func:`verify_bag`).

    Attributes
    ----------
    by_topic : dict of str to dict of str to int
        Topic -> the verifier's counters for its messages (``auth_accepted``,
        ``auth_refused.<reason>``, ``auth_sequence_gaps``, ...), zeros left out.
    messages : int
        Messages verified [-].
    refused : int
        Messages that did not verify [-]: 0 for a day recorded from authenticated sources.
    """

    by_topic: dict[str, dict[str, int]]
    messages: int
    refused: int

    @property
    def verified(self) -> bool:
        """Every message verified."""
        return self.messages > 0 and self.refused == 0


def verify_bag(
    path: str | Path, trusted_keys_file: str | Path, topics: Sequence[str] | None = None
) -> BagVerification:
    """Check every recorded message's authentication fields against a trusted-keys file.

    A recorded day stays verifiable: the recorder keeps each message's CDR bytes, and so its
    source id, key id, sequence and code.  The checks are the node's (source, key,
    signature, repetition and order per source and type), without its time window: a
    recorded message may be of any age.

    Parameters
    ----------
    path : str or Path
        The bag directory.
    trusted_keys_file : str or Path
        The trusted-keys file (``hump-predictor keys``) of the sources and the node.
    topics : sequence of str, optional
        Topics to verify; default every hump_predictor_msgs topic.

    Raises
    ------
    InputError
        For a bag that cannot be read, or a bad trusted-keys file.
    """
    trusted = load_trusted_keys(trusted_keys_file)
    verifiers: dict[str, Verifier] = {}
    messages = 0
    for record in iter_raw(path, topics=topics):
        verifier = verifiers.setdefault(record.topic, Verifier(trusted, Policy()))
        verifier.check(record.message, record.msgtype, record.time_ns * 1e-9)
        messages += 1
    by_topic = {topic: dict(v.summary()) for topic, v in sorted(verifiers.items())}
    refused = sum(
        n for counts in by_topic.values() for k, n in counts.items() if k.startswith("auth_ref")
    )
    return BagVerification(by_topic, messages, refused)
