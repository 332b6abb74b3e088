"""The closed loop: does the exit-speed advice work?  Outcomes measured on the hidden truth.

The synthetic yard is run in-process against the prediction service
(:class:`~hump_predictor.service.predictor.Predictor`), with a truth that obeys the advice:

1. **Days.** The cuts are spread over synthetic days (:func:`day_plans`) that cycle through
   the four seasons and three wind regimes (a headwind, a tailwind and a light crosswind
   day), with tracks whose initial fill ranges from nearly empty to nearly full.  Each day is
   a :func:`~hump_predictor.synthetic.generator.generate_stream` stream: its wind samples,
   releases (re-routes included) and occupancy reports go to the service in time order; its
   cut truths give every cut's true make-up, wind and coupling point.  The stream's own
   detector readings (a roll at fixed exit speeds) are dropped: the readings come from the
   closed-loop truth below.  The node is told each track's fill at the day's start (a report
   stamped then, as the track circuits gave it before the day began), and runs with the
   day's season in force (``calibration.active_season``, as the operators switch it:
   :func:`season_config`).
2. **Truth.** At its release each cut starts rolling (:class:`TruthRoll`) on its true route.
   Each detector it passes sends its true speed plus the detector's noise to
   :meth:`Predictor.on_measurement`, which re-advises.  Each retarder brings the cut to the
   advice of the latest envelope published at least ``latency_s`` before the cut reached it,
   with an actuator error (normal, ``actuator_scale`` times the node's
   ``decision.retarder_control_sigma_mps`` of its braking position: by default as the node
   assumes; 1.5 tests a truth whose retarders miss by half as much again), never faster than
   it entered,
   within its energy capacity and never below its minimum exit speed
   (:func:`~hump_predictor.synthetic.truth_roll.retarder_exit_mps`; the retarders' minimum
   exit speeds and capacities are the node's ``decision.*`` parameters).
3. **Baseline.** The same cuts, with the same actuator errors, roll with every retarder at
   today's fixed exit speed of its braking position (``decision.retarder_exit_speeds_mps``).
4. **Outcomes** from the truth (:func:`summary`): couplings above
   ``decision.max_coupling_speed_mps``, stops short of the coupling point, the coupling-speed
   P5/P50/P95, and gap violations at the parting switch of successive cuts (the second cut's
   arrival less the first's clearing, less the throw time, below ``decision.min_headway_s``).
   Per track fill class, the share of cuts whose window at the last retarder was feasible at
   release and when the cut reached it, and the f_eq precision the posterior had reached
   before each braking position.

Tracks: each run has its own (:class:`YardTracks`): both start from the day's initial fill,
and then each cut couples on the wagons its own run left standing there, or stands where it
stopped short (until the trimmer closes the gap), as the generator's yard does; the node's
occupancy reports describe the advised run's tracks (at the stream's report stamps, so lost
reports and outages stay).  A cut's coupling point is set when it leaves its last retarder,
from the cuts to its track whose rolls are over by then (in yard time, the cuts released
before it have mostly come to stand).  Simplifications, stated: cuts never collide (a gap
violation is counted, the cuts roll on); the destinations are the stream's sorting plan
(made on the generator's own fill).  Everything is seeded: the same arguments give the
same figures.
"""

from __future__ import annotations

import bisect
import heapq
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hump_predictor.checks import InputError, in_range
from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.yard import COUPLING_POINT, BrakingPosition, PointKind, Yard
from hump_predictor.service.envelope import Envelope
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.routing import MIN_CLEARING_SPEED_MPS
from hump_predictor.service.update import Posterior
from hump_predictor.service.wind import along_track_mps
from hump_predictor.synthetic.generator import (
    SEASONS,
    CutTruth,
    Event,
    OccupancyReports,
    SensorNoise,
    SyntheticStream,
    TrackFillModel,
    TrackState,
    WindModel,
    _stand,
    _stop_after_s,
    _Track,
    _yard_moves,
    default_truth,
    generate_stream,
)
from hump_predictor.synthetic.truth_roll import AnemometerWind, Braking, TruthRoll

START_S = 1_767_600_000.0  # 2026-01-05 08:00 UTC: the first day's start [s since epoch]
RELEASE_INTERVAL_S = 20.0
CUTS_PER_DAY = 40  # at most; the days cycle through seasons and winds
WIND_REGIMES = {
    # name: (mean wind speed [m/s], where it blows from, relative to the direction of motion
    # [deg]: 0 = from ahead)
    "headwind": (7.0, 0.0),
    "tailwind": (7.0, 180.0),
    "crosswind": (3.0, 90.0),
}
FILL_CLASSES = ("nearly_empty", "half", "nearly_full")
INITIAL_FREE_SHARE = (0.03, 0.97)  # each track's free share at a day's start [-]
ACTUATOR_SCALE = 1.0
"""A truth retarder's exit-speed error over the node's control sigma [-] (default)."""
LATENCY_S = 0.5
"""An envelope steers a retarder only if published this long before the cut reaches it [s]
(default: the node's computation and the retarder's setting)."""
REPORT_LAG_S = 5.0
"""An occupancy report describes its track as it was this long before its stamp [s] (the
middle of the generator's ``OccupancyReports.lag_s``)."""
FILL = TrackFillModel(initial_free_share=INITIAL_FREE_SHARE)
FILL_KNOWN_M = 20.0
"""A cut's coupling point counts as known to the node when the envelope its last retarder used
had it within this of the truth [m]: the stops short of those cuts are the node's own."""


class YardTracks:
    """The true fill of a day's classification tracks in one run, from that run's own cuts.

    Each track starts as the day's stream has it; a cut couples on the wagons standing on
    its track as it finds them when it leaves its last retarder (no margin: the truth), and
    comes to stand there, or where it stopped short (a gap the yard's trimmer closes later,
    and a track nearly full is pulled out later, as in the generator:
    :class:`~hump_predictor.synthetic.generator.TrackFillModel`); one that stops short
    before its track's clearance point would block the switching zone: the hump waits while
    the trimmer pushes it onto the standing wagons at once.  So a cut that stops short
    in one run moves the coupling points of the cuts that follow it to that track in that run
    only, and the occupancy reports the node gets describe the run's own tracks.

    Parameters
    ----------
    stream : SyntheticStream
        The day: its tracks' initial fill.
    yard : Yard
    fill : TrackFillModel
        Trimming and pull-outs.
    """

    def __init__(self, stream: SyntheticStream, yard: Yard, fill: TrackFillModel = FILL) -> None:
        self.fill = fill
        self.tracks = {
            track: _Track(
                yard.route(track),
                states[0].free_length_m,
                states[0].free_length_m,
                states[0].wagons_standing,
                [states[0]],
            )
            for track, states in stream.tracks.items()
        }

    def free_length_m(self, track: str, now_s: float) -> float:
        """The track's true free length at ``now_s`` [s since epoch] for a cut about to
        couple there [m], the yard's moves due by then done."""
        _yard_moves(self.tracks, now_s)
        return self.tracks[track].free_m

    def couple_at(self, roll: TruthRoll, now_s: float) -> float:
        """Set the coupling point of ``roll`` (leaving its last retarder at ``now_s`` [s since
        epoch]) from its track; returns the free length it finds [m]."""
        free = self.free_length_m(roll.truth.destination_track, now_s)
        roll.set_coupling_chainage(roll.route.coupling_chainage_m(free, 0.0))
        return free

    def stand(self, roll: TruthRoll) -> None:
        """A cut whose roll is over comes to stand on its track (see the generator's rule)."""
        truth = roll.truth
        coupled = roll.coupled
        state = self.tracks[truth.destination_track]
        if coupled:
            front, after = roll.coupling_chainage_m, float(roll.time_s[-1])
        else:
            front = roll.stop_chainage_m
            after = _stop_after_s(
                roll.speed_mps,
                roll.time_s,
                roll.profile.chainage_m,
                front,
                truth.release_speed_mps,
            )
            if front - truth.length_m < state.route.clearance_m:
                # it blocks the switching zone: the hump waits while the trimmer pushes it
                # onto the standing wagons (no later cut meets it before the clearance point)
                front, coupled = state.route.clearance_m + state.packed_m, True
        _stand(
            state,
            truth.release_stamp_s + after,
            front,
            coupled,
            truth.cut_id,
            truth.length_m,
            truth.wagon_count,
            self.fill,
        )

    def state_at(self, track: str, stamp_s: float) -> TrackState:
        """The track as it stood at ``stamp_s`` [s since epoch]."""
        history = self.tracks[track].history
        times = [h.stamp_s for h in history]
        return history[max(bisect.bisect_right(times, stamp_s) - 1, 0)]

    def report(
        self, stamp_s: float, track: str, step_m: float, lag_s: float = REPORT_LAG_S
    ) -> Occupancy:
        """The track circuits' report stamped ``stamp_s`` [s since epoch]: the track as it
        stood ``lag_s`` [s] before, the free length rounded down to ``step_m`` [m]."""
        seen = self.state_at(track, stamp_s - lag_s)
        free = seen.free_length_m
        if step_m > 0:
            free = math.floor(free / step_m) * step_m
        return Occupancy(stamp_s, track, free, seen.wagons_standing)


@dataclass(frozen=True)
class DayPlan:
    """One synthetic day of the closed loop.

    Attributes
    ----------
    index : int
    season : str
    wind : str
        A key of :data:`WIND_REGIMES`.
    cuts : int
        Cuts released that day.
    seed : int
        The day's stream seed.
    """

    index: int
    season: str
    wind: str
    cuts: int
    seed: int


def day_plans(cuts: int, seed: int) -> list[DayPlan]:
    """The days that carry ``cuts`` cuts: at most :data:`CUTS_PER_DAY` each, cycling through
    the seasons and the wind regimes together (12 combinations), the cuts spread evenly."""
    days = max(math.ceil(cuts / CUTS_PER_DAY), 1)
    winds = tuple(WIND_REGIMES)
    return [
        DayPlan(
            d,
            SEASONS[d % len(SEASONS)],
            winds[d % len(winds)],
            cuts // days + (1 if d < cuts % days else 0),
            seed * 1000 + d,
        )
        for d in range(days)
    ]


def fill_class(free_share: float) -> str:
    """The track fill class of a free share of the track's usable length [-]: nearly full
    below 1/3, half up to 2/3, nearly empty above."""
    if free_share < 1.0 / 3.0:
        return "nearly_full"
    return "half" if free_share <= 2.0 / 3.0 else "nearly_empty"


@dataclass(frozen=True)
class CutOutcome:
    """What happened to one cut in one run, from the truth.

    Attributes
    ----------
    cut_id : str
        Unique over the days: ``<day>-<cut id>``.
    day : int
    season, wind : str
    track : str
    fill : str
        Its track's fill class (:func:`fill_class`) when it left its last retarder (at its
        release, for a cut that never got there).
    coupled : bool
    coupling_speed_mps : float
        True coupling speed [m/s]; NaN when it stopped short.
    brakings : tuple of Braking
        What each retarder on its route did, in route order.
    advised : int
        Retarders that used an advice (the others, without one, used the fixed speed).
    feasible_at_release, feasible_at_last : bool or None
        Whether the window of the route's last retarder was feasible in the release
        envelope, and in the envelope it used; None without advice (the baseline).
    feq_std_permille : dict of str to float
        Posterior std of f_eq the service had when the cut reached each braking position
        (its name); NaN where no reading came before it.
    feq_error_permille : dict of str to float
        That posterior's mean less the true f_eq [‰], per braking position.
    release_stamp_s : float
    switch_s, switch_mps : dict of str to float
        True time after release [s] and speed [m/s] at each switch of its route (NaN where
        it did not get there).
    length_m : float
    coupling_error_m : float
        Where the cut really coupled (or would have: its true coupling point) less the
        coupling chainage of the envelope its last retarder used [m]; NaN without one.
    """

    cut_id: str
    day: int
    season: str
    wind: str
    track: str
    fill: str
    coupled: bool
    coupling_speed_mps: float
    brakings: tuple[Braking, ...]
    advised: int
    feasible_at_release: bool | None
    feasible_at_last: bool | None
    feq_std_permille: dict[str, float]
    feq_error_permille: dict[str, float]
    release_stamp_s: float
    switch_s: dict[str, float]
    switch_mps: dict[str, float]
    length_m: float
    coupling_error_m: float = math.nan


@dataclass(frozen=True)
class ClosedLoopReport:
    """The two runs over the same cuts.

    Attributes
    ----------
    advice, fixed : list of CutOutcome
        The advised run and the fixed-exit-speed baseline, the same cuts in the same order.
    config : PredictorConfig
    seed : int
    actuator_scale : float
        The truth actuator's error over the node's control sigma [-].
    latency_s : float
        [s]
    days : list of DayPlan
    exact_fill : bool
        Whether the node was told each track's exact fill before each release.
    """

    advice: list[CutOutcome]
    fixed: list[CutOutcome]
    config: PredictorConfig
    seed: int
    actuator_scale: float
    latency_s: float
    days: list[DayPlan]
    exact_fill: bool = False


@dataclass
class _Cut:
    """One cut's state during an advised day."""

    index: int
    truth: CutTruth
    roll: TruthRoll
    errors: np.ndarray  # actuator error draws, one per retarder (standard normal) [-]
    noise: Mapping[str, float]  # detector noise [m/s] by detector
    published: list[tuple[float, Envelope]] = field(default_factory=list)
    posteriors: list[tuple[float, Posterior]] = field(default_factory=list)
    used: list[Envelope | None] = field(default_factory=list)  # per braking
    feq: dict[str, tuple[float, float]] = field(default_factory=dict)  # name: (std, mean)
    advised: int = 0  # brakings steered by an advice
    started: bool = False
    free_m: float = math.nan  # the free length of its track it met [m]


def run_closed_loop(
    config: PredictorConfig,
    cuts: int = 500,
    seed: int = 0,
    actuator_scale: float = ACTUATOR_SCALE,
    latency_s: float = LATENCY_S,
    exact_fill: bool = False,
) -> ClosedLoopReport:
    """Run the advised closed loop and the fixed-exit-speed baseline on the same cuts.

    Parameters
    ----------
    config : PredictorConfig
        The service's configuration (its yard is the yard the cuts roll on); its
        ``decision.advice_policy`` is the advised run's policy.
    cuts : int
        Cuts in all, >= 1.
    seed : int
        Seed of every draw, >= 0.
    actuator_scale : float
        A truth retarder's exit-speed error is normal, with this many times the node's
        ``decision.retarder_control_sigma_mps`` of its braking position [-], in [0, 10].
    latency_s : float
        An envelope steers a retarder only if it was published this long before the cut
        reached it [s], >= 0 (the node's computation and the retarder's setting).
    exact_fill : bool
        Tell the node its track's exact fill just before each release (an occupancy report
        without lag or rounding), on top of the track circuits' reports: the advice's own
        performance, without the node's track-fill errors.

    Returns
    -------
    ClosedLoopReport
    """
    if isinstance(cuts, bool) or not isinstance(cuts, int) or cuts < 1:
        raise InputError("cuts", cuts, "-", "a positive integer")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", seed, "-", "a non-negative integer")
    in_range("actuator_scale", actuator_scale, "-", 0.0, 10.0)
    in_range("latency_s", latency_s, "s", 0.0, 60.0)
    days = day_plans(cuts, seed)
    advice: list[CutOutcome] = []
    fixed: list[CutOutcome] = []
    for day in days:
        today = season_config(config, day.season)
        yard = AdvisedYard(
            today,
            day,
            day_stream(today, day),
            day.cuts,
            seed,
            actuator_scale,
            latency_s,
            exact_fill,
        )
        advice += _advised_day(yard)
        fixed += yard.fixed_outcomes()
    return ClosedLoopReport(
        advice, fixed, config, seed, actuator_scale, latency_s, days, exact_fill
    )


def season_config(config: PredictorConfig, season: str) -> PredictorConfig:
    """``config`` with ``season``'s calibration in force, as the yard's operators switch
    ``calibration.active_season`` with the seasons (unchanged without that season)."""
    calibration = config.calibration
    if season not in calibration.seasons or calibration.active_season == season:
        return config
    return replace(config, calibration=replace(calibration, active_season=season))


def day_stream(
    config: PredictorConfig,
    day: DayPlan,
    start_s: float | None = None,
    release_interval_s: float = RELEASE_INTERVAL_S,
) -> SyntheticStream:
    """The day's synthetic stream: its releases, wind, track fill and cut truths; it starts
    at ``start_s`` [s since epoch] (by default the day's own date), a release about every
    ``release_interval_s`` [s]."""
    speed, relative_deg = WIND_REGIMES[day.wind]
    return generate_stream(
        START_S + 86_400.0 * day.index if start_s is None else start_s,
        (day.cuts + 0.5) * release_interval_s,
        seed=day.seed,
        season=day.season,
        track_bearing_deg=config.track_bearing_deg,
        release_interval_s=release_interval_s,
        config=config,
        wind=WindModel(
            mean_speed_mps=speed,
            direction_from_deg=(config.track_bearing_deg + relative_deg) % 360.0,
        ),
        fill=TrackFillModel(initial_free_share=INITIAL_FREE_SHARE),
    )


def _anemometer(stream: SyntheticStream) -> tuple[np.ndarray, np.ndarray]:
    """The stream's anemometer series: stamps [s since epoch] and along-track wind [m/s]."""
    samples = stream.wind
    along = along_track_mps(
        np.array([w.speed_mps for w in samples]),
        np.array([w.direction_from_deg for w in samples]),
        stream.track_bearing_deg,
    )
    return np.array([w.stamp_s for w in samples]), np.asarray(along, dtype=float)


def _roll(
    config: PredictorConfig, series: tuple[np.ndarray, np.ndarray], truth: CutTruth
) -> TruthRoll:
    """The cut's truth roll, in the wind of the anemometer's ``series``."""
    return TruthRoll(
        truth,
        config.yard.route(truth.destination_track),
        AnemometerWind(*series, truth.release_stamp_s),
        config.physics.gravity_mps2,
        default_truth().air_density_kgpm3,
    )


def _brake(
    config: PredictorConfig, roll: TruthRoll, target_mps: float, z: float, scale: float
) -> Braking:
    """The retarder the cut has reached aims at ``target_mps`` [m/s] and misses by ``z``
    (a standard normal draw) times ``scale`` times the node's control sigma there."""
    point = roll.next_retarder
    assert point is not None and point.position is not None  # at a retarder
    decision = config.decision
    return roll.brake(
        target_mps,
        z * scale * decision.retarder_control_sigma_mps[point.position],
        decision.retarder_min_exit_speed_mps[point.position],
        decision.retarder_energy_capacity_j[point.position],
    )


def _fixed_cut(
    config: PredictorConfig,
    day: DayPlan,
    roll: TruthRoll,
    errors: np.ndarray,
    scale: float,
    tracks: YardTracks | None = None,
) -> CutOutcome:
    """One cut of the baseline: every retarder at its braking position's fixed exit speed.
    With ``tracks`` the cut couples on its track as the baseline's own cuts left it (and
    stands there after); without, at its truth's coupling point (the generator's)."""
    truth = roll.truth
    free = (
        truth.free_length_m
        if tracks is None
        else tracks.free_length_m(truth.destination_track, truth.release_stamp_s)
    )
    roll.roll()
    while not roll.done:
        point = roll.next_retarder
        if point is not None and point.position is not None:
            target = config.decision.retarder_exit_speeds_mps[point.position]
            braking = _brake(config, roll, target, float(errors[len(roll.brakings)]), scale)
            if tracks is not None and roll.next_retarder is None:
                free = tracks.couple_at(roll, roll.truth.release_stamp_s + braking.reach_s)
        roll.roll()
    if tracks is not None:
        tracks.stand(roll)
    return _outcome(config, day, roll.truth, roll, 0, None, None, {}, {}, free)


@dataclass(frozen=True)
class _ExactFill:
    """A due exact occupancy report of ``track`` at ``stamp_s`` [s since epoch]."""

    stamp_s: float
    track: str


# Ties in time: wind, occupancy, releases, readings, then a cut reaching a retarder.
_RANK = {WindSample: 0, Occupancy: 1, Release: 2, Measurement: 3}
_RETARDER = 4


class AdvisedYard:
    """One synthetic day whose truth obeys the advice, event by event.

    The yard hands out its events in time order (:meth:`pop`): the stream's wind samples,
    occupancy reports and releases, and the detector readings of its truth rolls, for the
    caller to deliver to the service; it answers a cut reaching a retarder itself, with the
    advice it was given (:meth:`on_envelope`).  In-process (:func:`run_closed_loop`) the
    service answers at once; live (the demo), over DDS when its envelopes arrive.

    Parameters
    ----------
    config : PredictorConfig
    day : DayPlan
    stream : SyntheticStream
        The day's stream: its wind, occupancy reports, releases and cut truths.
    cuts : int
        The stream's first cuts that take part.
    seed : int
        Seed of the actuator errors and the detector noise.
    actuator_scale, latency_s : float
        See :func:`run_closed_loop`.
    """

    def __init__(
        self,
        config: PredictorConfig,
        day: DayPlan,
        stream: SyntheticStream,
        cuts: int,
        seed: int,
        actuator_scale: float = ACTUATOR_SCALE,
        latency_s: float = LATENCY_S,
        exact_fill: bool = False,
    ) -> None:
        self.config, self.day, self.stream = config, day, stream
        self.truths = stream.truth[:cuts]
        rng = np.random.default_rng([seed, day.index, 7])
        self.errors = rng.standard_normal((len(self.truths), 8))  # per cut and retarder
        noise = SensorNoise().detector_speed_std_mps * rng.standard_normal(
            (len(self.truths), len(stream.detectors))
        )
        self.series = _anemometer(stream)
        self._scale, self._latency_s = actuator_scale, latency_s
        self.tracks = YardTracks(stream, config.yard)
        self._step_m = OccupancyReports().step_m
        self._cuts = {
            t.cut_id: _Cut(
                i,
                t,
                _roll(config, self.series, t),
                self.errors[i],
                dict(zip(stream.detectors, noise[i], strict=True)),
            )
            for i, t in enumerate(self.truths)
        }
        self._order = itertools.count()
        self._queue: list[tuple[float, int, int, object]] = []
        # the day starts on tracks the node knows: their circuits reported before it began
        for track in stream.tracks:
            self._push(stream.start_s, _RANK[Occupancy], Occupancy(stream.start_s, track, 0, 0))
        for event in stream.events:
            if isinstance(event, Measurement):
                continue  # the stream's readings are of its own roll: the yard makes its own
            # an occupancy report's content comes from this run's tracks when it is due
            if isinstance(event, Release) and event.cut_id not in self._cuts:
                continue  # a cut beyond the count
            if exact_fill and isinstance(event, Release):
                # the track's exact fill just before the release (decided when it is due)
                exact = _ExactFill(event.stamp_s, event.destination_track)
                self._push(event.stamp_s, _RANK[Occupancy], exact)
            self._push(event.stamp_s, _RANK[type(event)], event)

    def _push(self, stamp_s: float, rank: int, item: object) -> None:
        heapq.heappush(self._queue, (stamp_s, rank, next(self._order), item))

    def next_stamp_s(self) -> float | None:
        """Stamp of the next event [s since epoch]; None when the day is over."""
        return self._queue[0][0] if self._queue else None

    def pop(self, until_s: float = math.inf) -> Event | None:
        """The next event for the service, if it comes by ``until_s`` [s since epoch] (a cut
        reaching a retarder on the way is steered here); None when there is none that soon,
        or the day is over.  A cut starts rolling at its first release."""
        while self._queue and self._queue[0][0] <= until_s:
            stamp, _, _, item = heapq.heappop(self._queue)
            if isinstance(item, _Cut):
                _steer(self.config, item, stamp - self._latency_s, self._scale)
                if item.roll.next_retarder is None and not item.roll.done:
                    item.free_m = self.tracks.couple_at(item.roll, stamp)
                self._advance(item)
                continue
            if isinstance(item, _ExactFill):
                item = self.tracks.report(item.stamp_s, item.track, 0.0, 0.0)
            elif isinstance(item, Occupancy):
                item = self.tracks.report(item.stamp_s, item.track, self._step_m)
            if isinstance(item, Release):
                cut = self._cuts[item.cut_id]
                if not cut.started:
                    cut.started = True
                    cut.free_m = self.tracks.free_length_m(cut.truth.destination_track, stamp)
                    self._advance(cut)
            assert isinstance(item, WindSample | Occupancy | Release | Measurement)
            return item
        return None

    def on_envelope(self, stamp_s: float, envelope: Envelope) -> None:
        """An envelope the service published at ``stamp_s`` [s since epoch]."""
        cut = self._cuts.get(envelope.cut_id)
        if cut is not None:
            cut.published.append((stamp_s, envelope))

    def on_posterior(self, stamp_s: float, cut_id: str, posterior: Posterior) -> None:
        """What a reading at ``stamp_s`` [s since epoch] taught the service about f_eq."""
        cut = self._cuts.get(cut_id)
        if cut is not None:
            cut.posteriors.append((stamp_s, posterior))

    def _advance(self, cut: _Cut) -> None:
        """Roll the cut on to its next retarder (or coupling point); once it is done, it
        stands on its track."""
        self._schedule(cut, cut.roll.roll())
        if cut.roll.done:
            self.tracks.stand(cut.roll)

    def _schedule(self, cut: _Cut, reached: list[int]) -> None:
        """The readings of the report points the cut has just passed, and its arrival at
        the next retarder."""
        roll, release_s = cut.roll, cut.truth.release_stamp_s
        kinds = {p.name: p.kind for p in roll.route.points}
        for j in reached:
            name, stamp = roll.names[j], release_s + float(roll.time_s[j])
            if name in cut.noise and (
                kinds.get(name) is PointKind.DETECTOR or name == COUPLING_POINT
            ):
                reading = Measurement(
                    stamp_s=stamp,
                    cut_id=cut.truth.cut_id,
                    detector_id=name,
                    chainage_m=float(roll.profile.chainage_m[j]),
                    speed_mps=max(float(roll.speed_mps[j]) + cut.noise[name], 0.0),
                )
                self._push(stamp, _RANK[Measurement], reading)
        retarder = roll.next_retarder
        if reached and retarder is not None and roll.names[reached[-1]] == retarder.name:
            self._push(release_s + float(roll.time_s[reached[-1]]), _RETARDER, cut)

    def outcomes(self) -> list[CutOutcome]:
        """What happened to every cut, in release order (cuts still rolling included)."""
        out = []
        for cut in sorted(self._cuts.values(), key=lambda c: c.index):
            last = cut.roll.route.retarders[-1].name if cut.roll.route.retarders else ""
            first = next((e for _, e in cut.published if last in e.advice.name), None)
            used = cut.used[-1] if len(cut.used) == len(cut.roll.route.retarders) else None
            errors = {n: m - cut.truth.resistance_permille for n, (_, m) in cut.feq.items()}
            out.append(
                _outcome(
                    self.config,
                    self.day,
                    cut.truth,
                    cut.roll,
                    cut.advised,
                    _feasible(first, last),
                    _feasible(used, last),
                    {n: s for n, (s, _) in cut.feq.items()},
                    errors,
                    cut.free_m,
                    _coupling_error_m(cut.roll, used),
                )
            )
        return out

    def fixed_outcomes(self) -> list[CutOutcome]:
        """The same cuts, with the same actuator errors, at the fixed exit speeds, in release
        order, on the day's tracks as the baseline's own cuts fill them."""
        tracks = YardTracks(self.stream, self.config.yard)
        return [
            _fixed_cut(
                self.config,
                self.day,
                _roll(self.config, self.series, t),
                self.errors[i],
                self._scale,
                tracks,
            )
            for i, t in enumerate(self.truths)
        ]


def _advised_day(yard: AdvisedYard) -> list[CutOutcome]:
    """One day in closed loop with the service in this process; the outcomes."""
    predictor = Predictor(yard.config, yard.stream.start_s)
    while (event := yard.pop()) is not None:
        stamp = event.stamp_s
        if isinstance(event, WindSample):
            predictor.on_wind(event, stamp)
        elif isinstance(event, Occupancy):
            predictor.on_occupancy(event, stamp)
        elif isinstance(event, Release):
            envelope = predictor.on_release(event, stamp).envelope
            if envelope is not None:
                yard.on_envelope(stamp, envelope)
        else:
            outcome = predictor.on_measurement(event, stamp)
            if outcome.updated is not None:
                yard.on_envelope(stamp, outcome.updated)
            if outcome.posterior is not None:
                yard.on_posterior(stamp, event.cut_id, outcome.posterior)
    return yard.outcomes()


def _steer(config: PredictorConfig, cut: _Cut, published_by_s: float, scale: float) -> None:
    """The retarder the cut has reached takes the advice of the latest envelope published
    by ``published_by_s`` [s since epoch] (the fixed exit speed without one)."""
    point = cut.roll.next_retarder
    assert point is not None and point.position is not None  # scheduled at a retarder
    envelope = next((e for s, e in reversed(cut.published) if s <= published_by_s), None)
    advised = _advice_for(envelope, point.name) if envelope is not None else None
    target = (
        advised
        if advised is not None
        else config.decision.retarder_exit_speeds_mps[point.position]
    )
    posterior = next((p for s, p in reversed(cut.posteriors) if s <= published_by_s), None)
    cut.feq[point.name] = (
        (posterior.resistance_std_permille, posterior.resistance_mean_permille)
        if posterior is not None
        else (math.nan, math.nan)
    )
    cut.used.append(envelope)
    cut.advised += advised is not None
    _brake(config, cut.roll, target, float(cut.errors[len(cut.roll.brakings)]), scale)


def _advice_for(envelope: Envelope, name: str) -> float | None:
    """The envelope's advised exit speed for retarder ``name`` [m/s]; None if it has none."""
    if name not in envelope.advice.name:
        return None
    value = float(envelope.advice.advice_mps[envelope.advice.name.index(name)])
    return value if math.isfinite(value) else None


def _feasible(envelope: Envelope | None, name: str) -> bool | None:
    """Whether the envelope's window for retarder ``name`` is open; None without one."""
    if envelope is None or name not in envelope.advice.name:
        return None
    i = envelope.advice.name.index(name)
    return bool(
        np.isfinite(envelope.advice.low_mps[i]) and np.isfinite(envelope.advice.high_mps[i])
    )


def _outcome(
    config: PredictorConfig,
    day: DayPlan,
    truth: CutTruth,
    roll: TruthRoll,
    advised: int,
    feasible_at_release: bool | None,
    feasible_at_last: bool | None,
    feq_std: dict[str, float],
    feq_error: dict[str, float],
    free_length_m: float,
    coupling_error_m: float = math.nan,
) -> CutOutcome:
    route = roll.route
    usable = route.length_m - route.clearance_m
    if not math.isfinite(free_length_m):  # it never left its last retarder
        free_length_m = truth.free_length_m
    switches = [p.name for p in route.switches]
    return CutOutcome(
        cut_id=f"{day.index}-{truth.cut_id}",
        day=day.index,
        season=day.season,
        wind=day.wind,
        track=truth.destination_track,
        fill=fill_class(free_length_m / usable),
        coupled=roll.coupled,
        coupling_speed_mps=roll.coupling_speed_mps,
        brakings=tuple(roll.brakings),
        advised=advised,
        feasible_at_release=feasible_at_release,
        feasible_at_last=feasible_at_last,
        feq_std_permille=feq_std,
        feq_error_permille=feq_error,
        release_stamp_s=truth.release_stamp_s,
        switch_s={n: float(roll.time_s[roll.names.index(n)]) for n in switches},
        switch_mps={n: float(roll.speed_mps[roll.names.index(n)]) for n in switches},
        length_m=truth.length_m,
        coupling_error_m=coupling_error_m,
    )


def _coupling_error_m(roll: TruthRoll, envelope: Envelope | None) -> float:
    """The true coupling chainage of ``roll`` less ``envelope``'s [m]; NaN without one."""
    if envelope is None:
        return math.nan
    return float(roll.coupling_chainage_m - envelope.chainage_m[-1])


# -- outcomes ----------------------------------------------------------------------------------


def switch_gaps_s(outcomes: Sequence[CutOutcome], yard: Yard, throw_time_s: float) -> list[float]:
    """The true gap at the parting switch of each pair of successive cuts of a day that go to
    different tracks [s]: the second cut's arrival less the first cut's clearing of the
    switch (its arrival plus its length over its speed there) less the throw time.  A first
    cut that stops on or before the switch gives -inf (it blocks the way) when the second
    gets there; a pair where the second cut never gets there has no conflict (+inf)."""
    gaps = []
    for first, second in itertools.pairwise(outcomes):
        if first.day != second.day:
            continue
        switch = yard.parting_switch(first.track, second.track)
        if switch is None:
            continue
        arrive = second.switch_s[switch.name]
        t, v = first.switch_s[switch.name], first.switch_mps[switch.name]
        if not math.isfinite(arrive):
            gaps.append(math.inf)
        elif not (math.isfinite(v) and v > MIN_CLEARING_SPEED_MPS):
            gaps.append(-math.inf)
        else:
            clear = first.release_stamp_s + t + first.length_m / v
            gaps.append(second.release_stamp_s + arrive - clear - throw_time_s)
    return gaps


def _share(flags: Sequence[bool]) -> float | None:
    return round(float(np.mean(flags)), 4) if len(flags) else None


def _outcomes_of(outcomes: Sequence[CutOutcome], limit_mps: float) -> dict[str, Any]:
    speeds = np.array([o.coupling_speed_mps for o in outcomes if o.coupled])
    p05, p50, p95 = (
        (round(float(q), 3) for q in np.percentile(speeds, (5, 50, 95)))
        if speeds.size
        else (None, None, None)
    )
    return {
        "cuts": len(outcomes),
        "overspeed_share": _share(
            [o.coupled and o.coupling_speed_mps > limit_mps for o in outcomes]
        ),
        "stop_short_share": _share([not o.coupled for o in outcomes]),
        "coupling_speed_p05_mps": p05,
        "coupling_speed_p50_mps": p50,
        "coupling_speed_p95_mps": p95,
    }


def _run_summary(
    outcomes: Sequence[CutOutcome],
    feasible_last: Sequence[bool | None],
    config: PredictorConfig,
) -> dict[str, Any]:
    decision = config.decision
    limit = decision.max_coupling_speed_mps
    gaps = switch_gaps_s(outcomes, config.yard, decision.switch_throw_time_s)
    by_fill: dict[str, Any] = {}
    for name in FILL_CLASSES:
        picked = [i for i, o in enumerate(outcomes) if o.fill == name]
        row = _outcomes_of([outcomes[i] for i in picked], limit)
        for label, want in (("feasible", True), ("infeasible", False)):
            row[f"stop_short_share_{label}_at_last"] = _share(
                [not outcomes[i].coupled for i in picked if feasible_last[i] is want]
            )
        by_fill[name] = row
    overall = _outcomes_of(outcomes, limit)
    feasible = [o for o, f in zip(outcomes, feasible_last, strict=True) if f is True]
    overall["stop_short_share_feasible_at_last"] = _share([not o.coupled for o in feasible])
    # the node's own part: the cuts whose coupling point it had within FILL_KNOWN_M
    known = [o for o in feasible if abs(o.coupling_error_m) <= FILL_KNOWN_M]
    overall["feasible_at_last_fill_known_cuts"] = len(known)
    overall["stop_short_share_feasible_at_last_fill_known"] = _share(
        [not o.coupled for o in known]
    )
    return {
        **overall,
        "switch_pairs": len(gaps),
        "gap_violations": int(sum(g < decision.min_headway_s for g in gaps)),
        "switch_conflicts": int(sum(g < 0.0 for g in gaps)),
        "by_fill": by_fill,
    }


def _feasibility(outcomes: Sequence[CutOutcome]) -> dict[str, object]:
    rows: dict[str, object] = {}
    for name in (*FILL_CLASSES, "all"):
        picked = [o for o in outcomes if name in ("all", o.fill)]
        rows[name] = {
            "cuts": len(picked),
            "at_release": _share([o.feasible_at_release is True for o in picked]),
            "at_last_retarder": _share([o.feasible_at_last is True for o in picked]),
        }
    return rows


def _precision(outcomes: Sequence[CutOutcome], yard: Yard) -> dict[str, object]:
    """Per braking position: median posterior std of f_eq when the cut reached it, and the
    RMS error of the posterior mean against the true f_eq [‰]."""
    positions = {p.name: p.position for t in yard.tracks for p in yard.route(t).retarders}
    rows: dict[str, object] = {}
    for position in BrakingPosition:
        std = [
            s
            for o in outcomes
            for n, s in o.feq_std_permille.items()
            if positions.get(n) is position and math.isfinite(s)
        ]
        err = [
            e
            for o in outcomes
            for n, e in o.feq_error_permille.items()
            if positions.get(n) is position and math.isfinite(e)
        ]
        if not std:
            continue
        rows[position.name.lower()] = {
            "cuts": len(std),
            "posterior_std_p50_permille": round(float(np.median(std)), 3),
            "posterior_std_p90_permille": round(float(np.percentile(std, 90)), 3),
            "error_rms_permille": round(float(np.sqrt(np.mean(np.square(err)))), 3),
        }
    return rows


def summary(report: ClosedLoopReport) -> dict[str, Any]:
    """The closed-loop figures: both runs side by side, feasibility by track fill, the f_eq
    precision before each braking position, and the issue's targets checked (JSON-ready)."""
    config = report.config
    decision = config.decision
    feasible_last = [o.feasible_at_last for o in report.advice]
    advised = _run_summary(report.advice, feasible_last, config)
    fixed = _run_summary(report.fixed, feasible_last, config)
    over_limit = decision.max_overspeed_probability + 0.02
    stall_limit = decision.max_stall_probability + 0.02
    over, stall = advised["overspeed_share"], advised["stop_short_share_feasible_at_last"]
    known = advised["stop_short_share_feasible_at_last_fill_known"]
    fixed_over = fixed["overspeed_share"]
    brakings = [b for o in report.advice for b in o.brakings]
    return {
        "cuts": len(report.advice),
        "seed": report.seed,
        "days": len(report.days),
        "policy": decision.advice_policy,
        "empty_window_policy": decision.empty_window_policy,
        "actuator_scale": report.actuator_scale,
        "latency_s": report.latency_s,
        "exact_fill": report.exact_fill,
        "max_coupling_speed_mps": decision.max_coupling_speed_mps,
        "advised_brakings_share": (
            round(sum(o.advised for o in report.advice) / len(brakings), 4) if brakings else None
        ),
        "advice": advised,
        "fixed": fixed,
        "feasible_window": _feasibility(report.advice),
        "feq_precision": _precision(report.advice, config.yard),
        "targets": {
            "overspeed_share_max": round(over_limit, 4),
            "overspeed_met": over is not None and over <= over_limit,
            "overspeed_below_baseline": over is not None and over < fixed_over,
            "stop_short_feasible_max": round(stall_limit, 4),
            "stop_short_feasible_met": None if stall is None else stall <= stall_limit,
            "stop_short_feasible_fill_known_met": None if known is None else known <= stall_limit,
        },
    }
