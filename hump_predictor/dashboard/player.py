"""A recorded day played into the dashboard: play, pause, rate and seek.

The timeline is the bag's messages in receive-time order.  A bag recorded beside a live
node holds its envelopes; a bag of the yard's inputs alone (``hump-predictor synth``) is first
replayed offline through the predictor, exactly as ``hump-predictor replay --offline`` does,
and its envelopes and the predictor's diagnostics (wind, tracks, calibration, validation,
once a second of bag time) join the timeline at the receive time of the message that produced
them.
Seeking rebuilds the state from the bag's start, so the page shows what it would have shown
at that time.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hump_predictor.bags.reader import read_raw
from hump_predictor.bags.records import Record
from hump_predictor.bags.replay import load_config, replay_verifier
from hump_predictor.checks import InputError
from hump_predictor.dashboard.state import YardState
from hump_predictor.interface import Value
from hump_predictor.params.config import PredictorConfig
from hump_predictor.security.endpoints import tool_verifier
from hump_predictor.service.diagnostics import DiagnosticReport
from hump_predictor.service.envelope import Envelope
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor

RATES = (0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 60.0)
"""Playback rates the page offers [-]; any rate within (0, :data:`MAX_RATE`] is taken."""
MAX_RATE = 600.0
"""Fastest playback [-]."""


@dataclass(frozen=True)
class Refused:
    """A message of the bag that failed verification: the page counts it, never shows it.

    Attributes
    ----------
    cut_id : str
        Its cut (empty for a wind or occupancy message).
    reason : str
        ``<what> <refusal>``, e.g. ``envelope unauthenticated`` or ``input bad_signature``.
    """

    cut_id: str
    reason: str


@dataclass(frozen=True)
class Diagnostics:
    """The predictor's diagnostics at one time of an offline replay (as the node publishes
    them on ``/diagnostics``).

    Attributes
    ----------
    reports : tuple of DiagnosticReport
    """

    reports: tuple[DiagnosticReport, ...]


Entry = Value | Refused | Diagnostics
"""One item of the timeline: a core value, a refused message, or diagnostics."""

DIAGNOSTICS_PERIOD_S = 1.0
"""Bag time between two diagnostics of an offline replay [s] (the node's period)."""


def replay_with_diagnostics(
    records: list[Record], config: PredictorConfig
) -> list[tuple[int, Entry]]:
    """Envelopes and diagnostics of an offline replay of ``records``, timed.

    The inputs go through one :class:`Predictor` in receive order, as in
    :func:`hump_predictor.bags.replay.replay_records` (the envelopes are the same: tested);
    after an input, the diagnostics are taken when :data:`DIAGNOSTICS_PERIOD_S` of bag time
    has passed since the last ones.

    Returns
    -------
    list of (int, Entry)
        ``(receive time [ns since epoch] of the input that produced it, item)``.
    """
    out: list[tuple[int, Entry]] = []
    predictor: Predictor | None = None
    last_diagnostics_s = -math.inf
    for _, time_ns, value in records:
        now_s = time_ns * 1e-9
        if isinstance(value, WindSample | Release | Measurement | Occupancy):
            if predictor is None:
                predictor = Predictor(config, now_s)
            if isinstance(value, WindSample):
                predictor.on_wind(value, now_s)
            elif isinstance(value, Occupancy):
                predictor.on_occupancy(value, now_s)
            elif isinstance(value, Release):
                envelope = predictor.on_release(value, now_s).envelope
                if envelope is not None:
                    out.append((time_ns, envelope))
            else:
                updated = getattr(predictor.on_measurement(value, now_s), "updated", None)
                if updated is not None:
                    out.append((time_ns, updated))
            if now_s - last_diagnostics_s >= DIAGNOSTICS_PERIOD_S:
                out.append((time_ns, Diagnostics(tuple(predictor.diagnostics(now_s)))))
                last_diagnostics_s = now_s
    return out


def apply_value(state: YardState, value: object, now_s: float) -> list[dict[str, Any]]:
    """Hand one timeline item to the state's matching ``on_*`` method; returns its patches."""
    if isinstance(value, Envelope):
        return state.on_envelope(value, now_s)
    if isinstance(value, Release):
        return state.on_release(value, now_s)
    if isinstance(value, Measurement):
        return state.on_measurement(value, now_s)
    if isinstance(value, WindSample):
        return state.on_wind(value, now_s)
    if isinstance(value, Occupancy):
        return state.on_occupancy(value, now_s)
    if isinstance(value, Refused):
        return state.on_refused(value.cut_id, value.reason, now_s)
    if isinstance(value, Diagnostics):
        statuses = [(d.name, d.level, d.message, d.values) for d in value.reports]
        return state.on_diagnostics(statuses, now_s)
    return []


@dataclass(frozen=True)
class Timeline:
    """A recorded day, ready to play.

    Attributes
    ----------
    entries : list of (int, Entry)
        ``(receive time [ns since epoch], item)`` in time order.
    verification : str
        What was verified, in words (the page shows it).
    """

    entries: list[tuple[int, Entry]]
    verification: str


def _cut_of(value: object) -> str:
    return str(getattr(value, "cut_id", ""))


def load_timeline(
    path: str | Path, params: str | Path | None = None, trusted_keys: str | None = None
) -> Timeline:
    """The messages of a bag as a :class:`Timeline`, verified.

    A bag with envelopes (recorded beside a live node) is shown as recorded: each envelope
    is verified with the trusted keys (``trusted_keys``, else
    ``$HUMP_PREDICTOR_TRUSTED_KEYS``), exactly as the live dashboard does, and one that
    fails becomes a :class:`Refused` entry.  A bag of inputs alone is replayed offline
    through the predictor as ``hump-predictor replay --offline`` does: its inputs verified
    with the parameters' ``security.trusted_keys_file`` and policy, a refused one dropped
    (and counted).

    Parameters
    ----------
    path : str or Path
        A rosbag2 bag (directory or file) of the yard's topics.
    params : str or Path, optional
        The node's parameter file for the offline replay (default: the declared defaults).
    trusted_keys : str, optional
        The trusted-keys file for recorded envelopes; empty: none (shown unverified).

    Raises
    ------
    InputError
        Not a bag, or a bag without yard messages.
    """
    raw = read_raw(path)
    if not raw:
        raise InputError("--bag", str(path), "rosbag2", "a bag holding yard messages")
    if any(isinstance(r.value, Envelope) for r in raw):
        verifier = tool_verifier(trusted_keys)
        entries: list[tuple[int, Entry]] = []
        for r in raw:
            item: Entry = r.value
            if isinstance(r.value, Envelope) and verifier is not None:
                verdict = verifier.check(r.message, r.msgtype, r.time_ns * 1e-9)
                if verdict.refusal is not None:
                    item = Refused(r.value.cut_id, f"envelope {verdict.refusal.value}")
            entries.append((r.time_ns, item))
        shown = (
            "recorded envelopes, not verified: no trusted keys"
            if verifier is None
            else "recorded envelopes verified (signature, source, key, sequence)"
        )
        return Timeline(entries, shown)
    config = load_config(params)
    input_verifier = replay_verifier(config)
    entries = []
    records: list[Record] = []
    for r in raw:
        if input_verifier is not None:
            verdict = input_verifier.check(r.message, r.msgtype, r.time_ns * 1e-9)
            if verdict.refusal is not None:
                reason = f"input {verdict.refusal.value}"
                entries.append((r.time_ns, Refused(_cut_of(r.value), reason)))
                continue
        records.append((r.topic, r.time_ns, r.value))
        entries.append((r.time_ns, r.value))
    # what the replay made after the message that made it: sort by time, inputs first
    entries = [*entries, *replay_with_diagnostics(records, config)]
    order = {id(v): i for i, (_, v) in enumerate(entries)}
    made = (Envelope, Diagnostics)
    entries.sort(key=lambda tv: (tv[0], isinstance(tv[1], made), order[id(tv[1])]))
    if input_verifier is None:
        shown = "replayed offline from unverified inputs (no security.trusted_keys_file)"
    elif not config.security.require_authentication:
        shown = (
            "replayed offline from verified inputs, unsigned ones accepted "
            "(security.require_authentication false)"
        )
    else:
        shown = "replayed offline from verified inputs (security.trusted_keys_file)"
    return Timeline(entries, shown)


@dataclass
class BagPlayer:
    """Playback of a timeline into :class:`YardState` objects.

    Parameters
    ----------
    timeline : list of (int, Entry)
        ``(receive time [ns since epoch], item)`` in time order (:attr:`Timeline.entries`).
    new_state : callable
        Makes an empty state (for the start and every seek).
    rate : float
        Playback rate [-]: bag seconds per wall second.
    """

    timeline: list[tuple[int, Entry]]
    new_state: Callable[[], YardState]
    rate: float = 1.0
    playing: bool = False
    position_s: float = 0.0  # [s from the bag's start]
    _next: int = 0  # index of the next message to apply
    _times_s: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.timeline:
            raise InputError("--bag", "empty", "rosbag2", "a bag holding yard messages")
        t0 = self.timeline[0][0]
        self._times_s = [(t - t0) * 1e-9 for t, _ in self.timeline]

    @property
    def start_s(self) -> float:
        """The bag's first receive time [s since epoch]."""
        return self.timeline[0][0] * 1e-9

    @property
    def duration_s(self) -> float:
        """From the first to the last message [s]."""
        return self._times_s[-1]

    def view(self) -> dict[str, Any]:
        """The player's controls as the page shows them."""
        return {
            "playing": self.playing,
            "rate": self.rate,
            "rates": list(RATES),
            "position_s": self.position_s,
            "duration_s": self.duration_s,
            "start_s": self.start_s,
            "messages": len(self.timeline),
            "applied": self._next,
        }

    def play(self) -> None:
        """Start (or go on) playing from the current position."""
        self.playing = True

    def pause(self) -> None:
        """Stop the clock where it is."""
        self.playing = False

    def set_rate(self, rate: float) -> None:
        """A new playback rate [-], within (0, MAX_RATE]; other values are ignored."""
        if math.isfinite(rate) and 0 < rate <= MAX_RATE:
            self.rate = rate

    def seek(self, position_s: float) -> YardState:
        """A fresh state holding everything up to ``position_s`` [s from the bag's start]
        (clamped to the bag); playing or paused stays as it was."""
        self.position_s = min(max(position_s, 0.0), self.duration_s)
        state = self.new_state()
        self._next = 0
        self._apply_until(state)
        state.on_clock(self.start_s + self.position_s)
        return state

    def _apply_until(self, state: YardState) -> list[dict[str, Any]]:
        end = bisect.bisect_right(self._times_s, self.position_s)
        patches: list[dict[str, Any]] = []
        for time_ns, value in self.timeline[self._next : end]:
            patches.extend(apply_value(state, value, time_ns * 1e-9))
        self._next = max(self._next, end)
        return patches

    def advance(self, state: YardState, wall_s: float) -> list[dict[str, Any]]:
        """Move the clock on by ``wall_s`` [s of wall time] times the rate, if playing, and
        apply the messages passed; returns their patches and the clock's (none if paused)."""
        if not self.playing:
            return []
        self.position_s = min(self.position_s + wall_s * self.rate, self.duration_s)
        patches = self._apply_until(state)
        if self.position_s >= self.duration_s:
            self.playing = False
        return [*patches, *state.on_clock(self.start_s + self.position_s)]
