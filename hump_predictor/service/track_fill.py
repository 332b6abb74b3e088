"""Track fill: how much free length each classification track has, between occupancy reports.

The yard's track circuits (or its operators) report each track's free length: from the
clearance point to the last standing wagon.  Between two reports the service keeps its own
estimate: when a cut is predicted to have coupled (its P50 arrival time at the coupling
point has passed), the free length shrinks by the cut's length.  The next report replaces
the estimate.  A speed measured at or beyond the cut's coupling chainage confirms that the
cut has arrived: it counts as standing from the measurement on, even before its P50 time.
A cut may also stop short on its track; until a report shows where, the service keeps where
its ensemble's samples stop short (:meth:`TrackFill.set_shortfall`), and the next cut to the
track couples on its rear there in that share of its own samples.

A report shows the cuts that stood when it was made.  A cut expected on the track counts as
in a report once it is predicted to stand by the report's stamp in nearly all its samples
(its P95 stand time; a cut that creeps to a stop short of its coupling point may take
minutes), or once the report is fuller than the estimate without it by at least half its
length: the report shows it, with its gap if it stopped short.  Until then it stays
expected, its length is taken off the report's free length, and the next cut couples on its
rear where its samples stop short.  Counted twice, a cut standing short would put the next
cut's coupling point its gap too near, and that cut would couple farther and slower than
its band said.

Cuts reach a track in the order they were released: none overtakes another on the way (a
faster one catches up and couples behind).  So the cut a cut couples onto, and the free
length it finds, follow that order, not the predicted coupling times: a slow cut predicted
to couple after a faster one released behind it is still ahead of it.

A cut that stopped short does not stand there for ever: the yard closes the gap
(``trim_after_s`` after it stood, the trimmer pushes it onto the standing wagons; counted
from its P95 stand time).  A cut due to couple after that finds no gap.

An estimate whose last report is older than the configured age is STALE; a track that never
had a report is UNKNOWN, and then the documented default free length is assumed.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from hump_predictor.physics.arrays import FloatArray
from hump_predictor.service.events import Occupancy


class FillStatus(enum.Enum):
    """How much a free length can be trusted."""

    OK = "ok"
    STALE = "stale"
    UNKNOWN = "unknown"


@dataclass(frozen=True)
class FillEstimate:
    """The free length the service assumes for a track now.

    Attributes
    ----------
    free_length_m : float
        [m], >= 0.
    status : FillStatus
    age_s : float
        Age of the last report [s]; inf when there was none.
    pending_cuts : int
        Cuts predicted to be on their way to this track, not yet counted as standing.
    pending_length_m : float
        Their length [m]: the free length a cut released now will find is
        ``free_length_m - pending_length_m``.
    """

    free_length_m: float
    status: FillStatus
    age_s: float
    pending_cuts: int
    pending_length_m: float


@dataclass
class _Arrival:
    length_m: float
    at_s: float  # predicted (P50) or measured coupling time [s since the epoch]
    # standing in nearly every sample by then (P95) [s since the epoch]: a report after it
    # shows the cut
    stand_by_s: float
    # where its samples stop short of its coupling point [m, < 0], 0 for those that couple
    shortfall_m: FloatArray | None = None
    # when the yard closes that gap (and the gap of a short cut it coupled onto) [s since
    # the epoch]: a cut coupling later finds it pushed onto the standing wagons
    short_until_s: float = math.inf
    # the coupling chainage the shortfall is measured from [m]; NaN: not known
    coupling_m: float = math.nan
    # the order cuts reach the track: release stamp [s since the epoch], then expectation
    order: tuple[float, int] = (-math.inf, 0)


@dataclass
class _Track:
    usable_length_m: float
    report: Occupancy | None = None
    arrivals: dict[str, _Arrival] = field(default_factory=dict)
    # length of the oldest standing cuts, folded so that a track without reports stays small
    folded_m: float = 0.0


# Expected arrivals kept per track; beyond this the oldest standing ones are folded into one sum.
MAX_ARRIVALS = 512


class TrackFill:
    """The free length of every classification track of a yard.

    Parameters
    ----------
    usable_length_m : mapping of str to float
        Each track's length from its clearance point to its end [m].
    unknown_free_share : float
        Share of a track's usable length assumed free while no report was ever received
        [-], in [0, 1].
    stale_after_s : float
        Age of a report after which the estimate is STALE [s].
    trim_after_s : float
        Time after a cut stops short until the yard closes its gap [s] (default: never).

    Attributes
    ----------
    unknown_free_share, stale_after_s, trim_after_s : float
        As given; the service sets them again when its configuration changes.
    """

    def __init__(
        self,
        usable_length_m: dict[str, float],
        unknown_free_share: float,
        stale_after_s: float,
        trim_after_s: float = math.inf,
    ) -> None:
        self._tracks = {name: _Track(length) for name, length in usable_length_m.items()}
        self._expected = 0  # expectations so far: the order of cuts released together
        self.unknown_free_share = unknown_free_share
        self.stale_after_s = stale_after_s
        self.trim_after_s = trim_after_s

    @property
    def tracks(self) -> tuple[str, ...]:
        """The tracks, in yard order."""
        return tuple(self._tracks)

    def usable_length_m(self, track: str) -> float:
        """From the clearance point to the track's end [m]."""
        return self._tracks[track].usable_length_m

    def on_occupancy(self, report: Occupancy) -> None:
        """Replace the track's estimate by a (validated) report.

        Cuts predicted to stand before the report's stamp (P95) are in it already, and so
        are the later ones the report shows (:meth:`_shown`); the others are kept and will
        shrink the new free length when their time comes.
        """
        state = self._tracks[report.track]
        if state.report is not None and report.stamp_s < state.report.stamp_s:
            return  # an older report than the one in force tells nothing new
        kept = {k: a for k, a in state.arrivals.items() if a.stand_by_s > report.stamp_s}
        shown = self._shown(state, kept, report) if state.report is not None else set()
        state.report = report
        state.arrivals = {k: a for k, a in kept.items() if k not in shown}
        state.folded_m = 0.0  # folded cuts stood before the report: it counts them

    @staticmethod
    def _shown(state: _Track, kept: dict[str, _Arrival], report: Occupancy) -> set[str]:
        """The cuts of ``kept`` (not yet sure to stand) that ``report`` shows all the same:
        taken in the order they reach the track, once predicted to stand (P50) by its stamp,
        while the report is fuller than the estimate without them by at least half a cut's
        length.  Each one shown takes its length off that excess, and its gap (where it
        stopped short) up to its samples' largest."""
        assert state.report is not None
        sure = sum(a.length_m for k, a in state.arrivals.items() if k not in kept)
        excess = state.report.free_length_m - state.folded_m - sure - report.free_length_m
        shown: set[str] = set()
        for cut_id, arrival in sorted(kept.items(), key=lambda item: item[1].order):
            if arrival.at_s > report.stamp_s or excess < 0.5 * arrival.length_m:
                break
            shown.add(cut_id)
            excess -= arrival.length_m
            gap = arrival.shortfall_m
            if gap is not None and gap.size:
                excess -= min(max(excess, 0.0), -float(gap.min()))
        return shown

    def expect(
        self,
        track: str,
        cut_id: str,
        length_m: float,
        coupling_s: float,
        shortfall_m: FloatArray | None = None,
        stand_by_s: float | None = None,
        coupling_m: float = math.nan,
        released_s: float | None = None,
    ) -> None:
        """A cut is predicted to couple on ``track`` at ``coupling_s`` [s since the epoch].

        ``length_m`` is its length [m]; ``shortfall_m`` where its samples stop short of its
        coupling point, ``coupling_m`` [m] (see :meth:`set_shortfall`); ``stand_by_s`` when
        it stands in nearly all its samples [s since the epoch] (default ``coupling_s``);
        ``released_s`` its release stamp [s since the epoch], which orders the cuts on the
        track (default: after every cut expected so far).  A cut already expected elsewhere
        (re-routed) is moved to this track.
        """
        self.forget(cut_id)
        state = self._tracks[track]
        stand_by = coupling_s if stand_by_s is None else max(stand_by_s, coupling_s)
        if released_s is None:
            released_s = max((a.order[0] for a in state.arrivals.values()), default=-math.inf)
        self._expected += 1
        state.arrivals[cut_id] = _Arrival(
            length_m,
            coupling_s,
            stand_by,
            shortfall_m,
            coupling_m=coupling_m,
            order=(released_s, self._expected),
        )
        self._close_gaps(track, cut_id)
        if len(state.arrivals) > MAX_ARRIVALS:
            oldest = min(state.arrivals, key=lambda k: state.arrivals[k].at_s)
            if state.arrivals[oldest].at_s < coupling_s:
                state.folded_m += state.arrivals.pop(oldest).length_m

    def confirm(self, cut_id: str, at_s: float) -> None:
        """A cut was measured at its coupling point at ``at_s``: it stands from then on,
        coupled (no shortfall)."""
        for state in self._tracks.values():
            arrival = state.arrivals.get(cut_id)
            if arrival is not None:
                arrival.at_s = min(arrival.at_s, at_s)
                arrival.stand_by_s = arrival.at_s
                arrival.shortfall_m = None

    def set_shortfall(
        self,
        cut_id: str,
        shortfall_m: FloatArray | None,
        stand_by_s: float | None = None,
        coupling_m: float | None = None,
    ) -> None:
        """Where an expected cut's samples stop short of its coupling point [m]: negative
        for those that stop short on its track (its rear is that much nearer, and the next
        cut couples there), 0 for those that couple; shape (k,), an updated ensemble's.
        ``stand_by_s``, when given, is when it stands in nearly all its samples [s since the
        epoch], from the same ensemble; ``coupling_m``, when given, the coupling chainage
        [m] the shortfall is measured from (a re-planned one)."""
        for state in self._tracks.values():
            arrival = state.arrivals.get(cut_id)
            if arrival is not None:
                arrival.shortfall_m = shortfall_m
                if coupling_m is not None:
                    arrival.coupling_m = coupling_m
                if stand_by_s is not None:
                    arrival.stand_by_s = max(stand_by_s, arrival.at_s)
        for track, state in self._tracks.items():
            if cut_id in state.arrivals:
                self._close_gaps(track, cut_id)

    def _close_gaps(self, track: str, cut_id: str) -> None:
        """When ``cut_id``'s gap closes: ``trim_after_s`` after it stands in nearly every
        sample (P95: a gap taken as closed too soon would couple the next cut too fast), or
        sooner when the short cut it may couple onto is pushed on before (the two move
        together)."""
        own = self._tracks[track].arrivals[cut_id]
        until = own.stand_by_s + self.trim_after_s
        ahead = self._ahead(track, cut_id)
        if ahead is not None and ahead[1].shortfall_m is not None:
            if own.at_s < ahead[1].short_until_s < until:
                until = ahead[1].short_until_s
        own.short_until_s = until

    def shortfall_ahead_m(
        self, track: str, cut_id: str, at_s: float = -math.inf
    ) -> FloatArray | None:
        """The shortfall samples [m] of the last cut ``cut_id`` couples onto on ``track``
        (:meth:`cut_ahead`); None when there is none, it is known to have coupled, or its
        gap is closed by ``at_s`` [s since the epoch], when ``cut_id`` is due to couple."""
        ahead = self._ahead(track, cut_id)
        if ahead is None or at_s >= ahead[1].short_until_s:
            return None
        return ahead[1].shortfall_m

    def chain_frame_m(self, track: str, cut_id: str) -> float:
        """Where ``cut_id`` couples on ``track`` when the last cut it couples onto
        (:meth:`cut_ahead`) couples at the point its shortfall is measured from [m]: that
        point less the cut's length.  A shortfall sample adds to this chainage, whatever
        report has come since.  NaN when not known (no cut ahead, or no point recorded)."""
        ahead = self._ahead(track, cut_id)
        return ahead[1].coupling_m - ahead[1].length_m if ahead is not None else math.nan

    def cut_ahead(self, track: str, cut_id: str) -> str | None:
        """The last cut ``cut_id`` couples onto on ``track``: the latest released before it
        of those expected since the last report (which shows the cuts that stood before it),
        or the latest of all when ``cut_id`` is not expected yet; None when there is none."""
        ahead = self._ahead(track, cut_id)
        return ahead[0] if ahead is not None else None

    def _ahead(self, track: str, cut_id: str) -> tuple[str, _Arrival] | None:
        arrivals = self._tracks[track].arrivals
        own = arrivals.get(cut_id)
        ahead = [
            (k, a)
            for k, a in arrivals.items()
            if k != cut_id and (own is None or a.order < own.order)
        ]
        return max(ahead, key=lambda item: item[1].order) if ahead else None

    def forget(self, cut_id: str) -> None:
        """Drop a cut's expected arrival (re-routed elsewhere)."""
        for state in self._tracks.values():
            state.arrivals.pop(cut_id, None)

    def free_ahead_m(self, track: str, cut_id: str) -> float | None:
        """The free length [m] ``cut_id``, on its way to ``track``, finds there: the last
        report's (or the assumed one's), less every cut released before it that the report
        does not show, standing or on its way, and never less the cut itself (which the
        estimate counts as standing past its P50 time, while a reading still updates it).
        None when the cut is not expected there."""
        state = self._tracks[track]
        own = state.arrivals.get(cut_id)
        if own is None:
            return None
        ahead = sum(a.length_m for a in state.arrivals.values() if a.order < own.order)
        return max(self._reported_m(state) - state.folded_m - ahead, 0.0)

    def ahead_m(self, track: str, cut_id: str, now_s: float) -> float | None:
        """The length [m] of the cuts still on their way to ``track`` as of ``now_s`` [s
        since the epoch] (before their P50 coupling time) that were released before
        ``cut_id``; None when that cut is not expected there."""
        state = self._tracks[track]
        own = state.arrivals.get(cut_id)
        return None if own is None else self._ahead_m(state, cut_id, own, now_s)

    @staticmethod
    def _ahead_m(state: _Track, cut_id: str, own: _Arrival, now_s: float) -> float:
        """:meth:`ahead_m` of the cut ``cut_id`` expected as ``own`` on ``state``'s track."""
        return sum(
            a.length_m for a in state.arrivals.values() if a.order < own.order and now_s < a.at_s
        )

    def estimate(self, track: str, now_s: float) -> FillEstimate:
        """The free length of ``track`` at ``now_s`` [s since the epoch]."""
        state = self._tracks[track]
        base = self._reported_m(state)
        if state.report is None:
            status, age = FillStatus.UNKNOWN, math.inf
        else:
            age = now_s - state.report.stamp_s
            status = FillStatus.STALE if age > self.stale_after_s else FillStatus.OK
        standing = [a for a in state.arrivals.values() if a.at_s <= now_s]
        pending = [a for a in state.arrivals.values() if a.at_s > now_s]
        free = max(base - state.folded_m - sum(a.length_m for a in standing), 0.0)
        return FillEstimate(free, status, age, len(pending), sum(a.length_m for a in pending))

    def _reported_m(self, state: _Track) -> float:
        """The free length of ``state``'s track as its last report gave it, or as assumed
        without one [m]."""
        if state.report is None:
            return self.unknown_free_share * state.usable_length_m
        return state.report.free_length_m
