"""Signing and the receiver's checks, by EN 50159 threat.

A :class:`Signer` fills a message's authentication fields (source id, key id, the next
per-source sequence number) and its Ed25519 signature over :func:`canonical_bytes`.  A
:class:`Verifier` decides whether a received message may be used, and counts every decision:

=================  ====================================================  ==================
refusal            when                                                  EN 50159 threat
=================  ====================================================  ==================
unauthenticated    no code, while authentication is required             insertion
unknown_source     the source id is not in the trusted-keys file         masquerade
unknown_key        the source is known, the key id is not                masquerade
bad_signature      the code does not verify (wrong length, any field     masquerade,
                   changed, an encoding no signer could make)            corruption
stale              stamped longer than ``max_age_s`` ago (event types)   delay
future             stamped more than ``future_tolerance_s`` ahead        delay
replayed           a sequence already taken from that source and type    repetition
out_of_order       older than the newest taken, and not seen before      resequencing
=================  ====================================================  ==================

A sequence gap (deletion) is not a refusal: the message is used and the gap is counted
(``auth_sequence_gaps``, ``auth_sequence_missing``), as the release gaps are.  Sequence state
is kept per (source id, message type) and changes only on an accepted message, so nothing a
stranger sends can take a sequence number away from the genuine source.  A source that
restarts its count is recognised by a newer stamp on a sequence it already used
(``auth_source_restarts``); a replay carries the old stamp, so it is still ``replayed``.
"""

from __future__ import annotations

import enum
import math
import struct
from collections import Counter, OrderedDict
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

from cryptography.exceptions import InvalidSignature

from hump_predictor.interface import (
    RELEASE_TYPE,
    Authentication,
    MessageFactory,
    Value,
    auth_from_msg,
    msgtype_of,
    stamp_to_s,
    to_message,
)
from hump_predictor.security.canonical import canonical_bytes
from hump_predictor.security.keys import NO_KEYS, SigningKey, TrustedKeys

SIGNATURE_BYTES = 64
SEEN_WINDOW = 1024
"""Sequences remembered per source and type for telling a replay from a late message."""
_ENCODING_ERRORS = (KeyError, AttributeError, TypeError, ValueError, OverflowError, struct.error)
"""What encoding a hostile message can raise (an integer beyond 64 bits: struct.error)."""


class Refusal(enum.StrEnum):
    """Why a message was not used; the diagnostics key is ``auth_refused.<value>``."""

    UNAUTHENTICATED = "unauthenticated"
    UNKNOWN_SOURCE = "unknown_source"
    UNKNOWN_KEY = "unknown_key"
    BAD_SIGNATURE = "bad_signature"
    STALE = "stale"
    FUTURE = "future"
    REPLAYED = "replayed"
    OUT_OF_ORDER = "out_of_order"


@dataclass(frozen=True)
class Policy:
    """What a receiver accepts.

    Attributes
    ----------
    require_authentication : bool
        Refuse messages without a code (false: the explicit mode that accepts them).
    max_age_s : float
        Refuse messages of ``aged_types`` stamped longer ago than this [s]; 0 = no limit.
    future_tolerance_s : float
        Refuse messages stamped further ahead than this [s].
    aged_types : collection of str
        Message types checked for age: events.  A state (TrackOccupancy) stays valid until
        the next report, however old, so it is not.
    """

    require_authentication: bool = True
    max_age_s: float = 0.0
    future_tolerance_s: float = math.inf
    aged_types: Collection[str] = ()


@dataclass(frozen=True)
class Verdict:
    """The decision on one message.

    Attributes
    ----------
    refusal : Refusal or None
        None: the message may be used.
    auth : Authentication
        Its authentication fields as received.
    authenticated : bool
        Its code verified (False for an accepted unauthenticated message).
    missing : int
        Messages of that source and type missing just before this one [-].
    """

    refusal: Refusal | None
    auth: Authentication
    authenticated: bool = False
    missing: int = 0

    @property
    def accepted(self) -> bool:
        """The message may be used."""
        return self.refusal is None


@dataclass
class _Stream:
    """What was taken from one source's messages of one type."""

    last: int
    last_stamp_s: float
    seen: OrderedDict[int, None] = field(default_factory=OrderedDict)

    def take(self, sequence: int, stamp_s: float) -> None:
        self.last, self.last_stamp_s = max(self.last, sequence), max(self.last_stamp_s, stamp_s)
        self.seen[sequence] = None
        while len(self.seen) > SEEN_WINDOW:
            self.seen.popitem(last=False)


class Signer:
    """Signs one source's messages with its key, numbering each message type on its own.

    Parameters
    ----------
    key : SigningKey
    """

    def __init__(self, key: SigningKey) -> None:
        self.key = key
        self._sequences: Counter[str] = Counter()

    @property
    def source_id(self) -> str:
        """The source id it signs as."""
        return self.key.source_id

    def sign(self, msg: Any, msgtype: str, factory: MessageFactory) -> Any:
        """Fill ``msg``'s authentication fields and code, in place; returns ``msg``.

        A ReleaseEvent keeps its sequence (the release's own); any other type gets the next
        number of this signer's count for that type.
        """
        msg.source_id, msg.key_id = self.key.source_id, self.key.key_id
        if msgtype != RELEASE_TYPE:
            self._sequences[msgtype] += 1
            msg.sequence = self._sequences[msgtype]
        code = self.key.private_key.sign(canonical_bytes(msg, msgtype))
        msg.auth_code = factory.byte_array(code)
        return msg

    def message(self, value: Value, factory: MessageFactory) -> Any:
        """The signed message of a core value."""
        msgtype = msgtype_of(value)
        return self.sign(to_message(value, factory), msgtype, factory)


class Verifier:
    """The receiver's checks; counts every decision in :attr:`counters`.

    Parameters
    ----------
    trusted : TrustedKeys
        The public keys accepted, by source and key id.
    policy : Policy
    """

    def __init__(self, trusted: TrustedKeys = NO_KEYS, policy: Policy | None = None) -> None:
        self.trusted = trusted
        self.policy = policy or Policy()
        self.counters: Counter[str] = Counter()
        self._streams: dict[tuple[str, str], _Stream] = {}

    def check(self, msg: Any, msgtype: str, now_s: float) -> Verdict:
        """Whether ``msg`` (of type ``msgtype``), received at ``now_s`` [s since epoch], may be
        used; never raises on a hostile message."""
        verdict = self._decide(msg, msgtype, now_s)
        if verdict.refusal is not None:
            self.counters[f"auth_refused.{verdict.refusal.value}"] += 1
        elif not verdict.authenticated:
            self.counters["unauthenticated_accepted"] += 1
        else:
            self.counters["auth_accepted"] += 1
        if verdict.missing:
            self.counters["auth_sequence_gaps"] += 1
            self.counters["auth_sequence_missing"] += verdict.missing
        return verdict

    def _decide(self, msg: Any, msgtype: str, now_s: float) -> Verdict:
        try:
            auth = auth_from_msg(msg)
        except _ENCODING_ERRORS:  # not our type, or fields of a message built by hand
            return Verdict(Refusal.BAD_SIGNATURE, Authentication())
        if not auth.code and not auth.source_id:
            if self.policy.require_authentication:
                return Verdict(Refusal.UNAUTHENTICATED, auth)
            return Verdict(None, auth)
        keys = self.trusted.sources.get(auth.source_id)
        if keys is None:
            return Verdict(Refusal.UNKNOWN_SOURCE, auth)
        public = keys.get(auth.key_id)
        if public is None:
            return Verdict(Refusal.UNKNOWN_KEY, auth)
        if len(auth.code) != SIGNATURE_BYTES:
            return Verdict(Refusal.BAD_SIGNATURE, auth)
        try:
            public.verify(auth.code, canonical_bytes(msg, msgtype))
        except (InvalidSignature, *_ENCODING_ERRORS):
            return Verdict(Refusal.BAD_SIGNATURE, auth)
        stamp_s = stamp_to_s(msg.header.stamp)
        policy = self.policy
        if not math.isfinite(stamp_s) or (
            policy.max_age_s > 0
            and msgtype in policy.aged_types
            and now_s - stamp_s > policy.max_age_s
        ):
            return Verdict(Refusal.STALE, auth)
        if stamp_s - now_s > policy.future_tolerance_s:
            return Verdict(Refusal.FUTURE, auth)
        return self._sequence(msgtype, auth, stamp_s)

    def _sequence(self, msgtype: str, auth: Authentication, stamp_s: float) -> Verdict:
        key = (auth.source_id, msgtype)
        stream = self._streams.get(key)
        seq = auth.sequence
        if stream is None:
            self._streams[key] = stream = _Stream(seq, stamp_s)
            stream.take(seq, stamp_s)
            return Verdict(None, auth, authenticated=True)
        if seq > stream.last:
            missing = seq - stream.last - 1
            stream.take(seq, stamp_s)
            return Verdict(None, auth, authenticated=True, missing=missing)
        if stamp_s > stream.last_stamp_s:  # the source counts again from the start
            self.counters["auth_source_restarts"] += 1
            self._streams[key] = stream = _Stream(seq, stamp_s)
            stream.take(seq, stamp_s)
            return Verdict(None, auth, authenticated=True)
        if seq == stream.last or seq in stream.seen:
            return Verdict(Refusal.REPLAYED, auth)
        return Verdict(Refusal.OUT_OF_ORDER, auth)

    def summary(self) -> Mapping[str, int]:
        """The counters, without zeros."""
        return {k: v for k, v in sorted(self.counters.items()) if v}


DIAGNOSTIC_COUNTERS = (
    "auth_accepted",
    "unauthenticated_accepted",
    *(f"auth_refused.{r.value}" for r in Refusal),
    "auth_sequence_gaps",
    "auth_sequence_missing",
    "auth_source_restarts",
)
"""Every counter a verifier keeps, in the order the diagnostics list them."""


def diagnostic_counts(verifier: Verifier) -> dict[str, int]:
    """Every counter of ``verifier``, zeros included, so that a yard engineer sees each
    refusal reason (and that it is 0) in the diagnostics."""
    return {name: int(verifier.counters.get(name, 0)) for name in DIAGNOSTIC_COUNTERS}
