"""Releases stamped now, timed against their envelopes: for the load benchmark and the fault
tests (``benchmarks/node_load.py`` imports it by path)."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from hump_predictor_msgs.msg import SpeedEnvelope

from hump_predictor.interface import envelope_from_msg, to_message
from hump_predictor.params.config import DEFAULT_YARD_FILE
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import Yard
from hump_predictor.ros.client import YardClient
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import guard
from hump_predictor.service.events import Release

TRACKS = Yard.from_file(DEFAULT_YARD_FILE).tracks
"""The default yard's classification tracks: the probe's releases go to each in turn."""


class ReleaseProbe:
    """Publishes releases stamped now and records every envelope that comes back, for the
    load benchmark and the fault tests.

    Attributes
    ----------
    client : YardClient
    releases : dict
        Cut id -> the Release published.
    sent : dict
        Cut id -> ``time.perf_counter()`` at publishing [s].
    got : dict
        Cut id -> ``time.perf_counter()`` of every envelope received for it [s].
    messages : dict
        Cut id -> the last SpeedEnvelope received for it.
    guard_problems : list
        (cut id, problems) of every received envelope that fails the output guard.
    """

    def __init__(self, name: str = "release_probe") -> None:
        self.client = YardClient(name, on_envelope=self._on_envelope)
        self.sequence = 0
        self.releases: dict[str, Release] = {}
        self.sent: dict[str, float] = {}
        self.got: dict[str, list[float]] = {}
        self.messages: dict[str, SpeedEnvelope] = {}
        self.guard_problems: list[tuple[str, list[str]]] = []

    def _on_envelope(self, msg: SpeedEnvelope) -> None:
        self.got.setdefault(msg.cut_id, []).append(time.perf_counter())
        self.messages[msg.cut_id] = msg
        problems = guard(envelope_from_msg(msg))
        if problems:
            self.guard_problems.append((msg.cut_id, problems))

    def release(self, valid: bool = True) -> str:
        """Publish a release stamped now, to the next track of the default yard; an invalid
        one (a negative mass) must be refused and counted.  Returns its cut id."""
        self.sequence += 1
        cut = f"L{self.sequence:06d}"
        r = Release(
            time.time(),
            cut,
            self.sequence,
            0.9,
            60_000.0 if valid else -5.0,
            1,
            Loading.LOADED,
            destination_track=TRACKS[self.sequence % len(TRACKS)],
        )
        self.releases[cut] = r
        self.sent[cut] = time.perf_counter()
        self.client.release_pub.publish(to_message(r, MESSAGES))
        return cut

    @property
    def duplicates(self) -> int:
        """Envelopes received beyond the first for a cut."""
        return sum(len(times) - 1 for times in self.got.values())

    def latencies_ms(self, cuts: Sequence[str]) -> np.ndarray:
        """Publish-to-first-envelope latency of each answered cut of ``cuts`` [ms]."""
        return np.array([(self.got[c][0] - self.sent[c]) * 1e3 for c in cuts if c in self.got])

    def spin_to(self, deadline: float) -> None:
        """Take envelopes until ``deadline`` (``time.perf_counter()``) [s]: a reader that
        is not read drops the oldest silently."""
        while (left := deadline - time.perf_counter()) > 0:
            self.client.executor.spin_once(timeout_sec=min(left, 0.05))
