"""The live prediction service, free of ROS: events in, envelopes and diagnostics out.

The node and the offline replay both drive this class, so a recorded day
replayed without DDS gives the envelopes the live node gave.  Every input is
validated here; a rejected input is counted by reason and never reaches the
ensemble; a failure inside a computation is counted and reported, and no
envelope comes out of it.
"""

from __future__ import annotations

import math
import zlib
from collections import Counter, OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.dynamics import EnsembleRun, SpeedCap, integrate_distance
from hump_predictor.physics.inputs import MIN_MASS_KG, Loading, SampleSet
from hump_predictor.physics.shift import last_passed, shift_last_point
from hump_predictor.physics.yard import COUPLING_POINT, BrakingPosition, Route
from hump_predictor.service.admission import (
    Refusal,
    check_measurement,
    check_occupancy,
    check_release,
)
from hump_predictor.service.advice import Advisor, refuse_without_windows
from hump_predictor.service.coupling import MIN_CLEARANCE_M, CouplingError
from hump_predictor.service.decisions import CatchUp, envelope_of
from hump_predictor.service.diagnostics import (
    DiagnosticReport,
    ReleaseActivity,
    diagnostic_reports,
)
from hump_predictor.service.envelope import Envelope, RetarderAdvice, Status, guard
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.metrics import RunningMetrics, reading_scores
from hump_predictor.service.routing import CutPlan, Passage, catch_up, plan_cut
from hump_predictor.service.track_fill import FillStatus, TrackFill
from hump_predictor.service.update import Posterior, update
from hump_predictor.service.wind import WindEstimate, WindEstimator
from hump_predictor.uncertainty.distributions import Distribution, Fixed, TruncatedNormal
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate

UPDATE_HISTORY = 16  # cuts whose ensembles are kept for the online update (~2 MB each)
EMPTIED_SHARE = 0.5
"""Share of the samples whose windows are integrated back from the emptied track when a
release contradicts its track's estimate (:meth:`Predictor._emptied_m`) [-]: the node cannot
tell a pull-out from an estimate that is off, so the advice must hold for both.  The
published band stays the estimate's, flagged TRACK_FILL_STALE: how often such a release
follows a pull-out is the yard's, and a share taken for it would miscalibrate the band."""


@dataclass(frozen=True)
class ReleaseOutcome:
    """What became of one release: an envelope, or why not.

    Attributes
    ----------
    envelope : Envelope or None
    rejected : str or None
        Reason the release was refused (``duplicate`` included), the diagnostics key.
    detail : str
        The refused field, its value and what was expected, with the unit, for the log.
    problems : tuple of str
        Guard findings or the computation error, when no envelope came out.
    wind : WindEstimate or None
        The wind used.
    """

    envelope: Envelope | None
    rejected: str | None = None
    detail: str = ""
    problems: tuple[str, ...] = ()
    wind: WindEstimate | None = None


@dataclass(frozen=True)
class MatchOutcome:
    """A measured speed matched to its cut's release-time envelope.

    Attributes
    ----------
    rejected : str or None
        Why it could not be scored, the diagnostics key.
    predicted_mps : tuple of float
        Interpolated P5, P50, P95 at the detector chainage [m/s].
    error_mps : float
        Measured minus predicted P50 [m/s].
    inside : bool
        The reading falls inside its P5-P95 band (:func:`reading_band_mps`: the predicted
        speed's band widened by the detector's error).
    loading, season : str
    updated : Envelope or None
        The envelope updated from this measurement (UPDATED_FROM_MEASUREMENT), if any.
    posterior : Posterior or None
        The cut's f_eq before and after the measurement.
    detail : str
        For a refused reading: the field, its value and what was expected, with the unit.
    """

    rejected: str | None
    predicted_mps: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    error_mps: float = math.nan
    inside: bool = False
    loading: str = ""
    season: str = ""
    updated: Envelope | None = None
    posterior: Posterior | None = None
    pit: float = math.nan
    crps_mps: float = math.nan
    detail: str = ""


@dataclass(frozen=True)
class CutEnsemble:
    """A released cut's ensemble, kept for the online update.

    Attributes
    ----------
    spec : EnsembleSpec
        The input distributions it was drawn from.
    seed : (int, int)
        Its seed: (ensemble.seed, the release's sequence).
    wind : WindEstimate
        The wind it was drawn with.
    inputs : SampleSet
        The samples.
    run : EnsembleRun
        Their integration over the report chainages.
    plan : CutPlan
        The route and coupling point it was run for.
    fill : FillStatus
        How far the track's fill could be trusted then.
    predecessor : Passage or None
        The cut released before this one, for the catch-up check of a re-route.  Kept here,
        with the ensembles of the last cuts only, because a passage holds two arrays of the
        ensemble's size; a re-route of an older cut is checked against no predecessor.
    chain_m : FloatArray
        Each sample's coupling offset [m] where it couples on the rear of a cut ahead that
        stopped short (:meth:`Predictor._coupling_offsets`), 0 elsewhere; shape (n,).
    posterior : (SampleSet, EnsembleRun) or None
        The posterior after the cut's latest reading (None before the first): the prior of
        the next update, so that every reading of the cut counts, and the retarders it has
        passed braked to the advice they were given (the release-time run assumes the
        advice at release).  ``inputs`` and ``run`` stay the release-time ensemble, which
        the validation scores.
    """

    spec: EnsembleSpec
    seed: tuple[int, int]
    wind: WindEstimate
    inputs: SampleSet
    run: EnsembleRun
    plan: CutPlan
    fill: FillStatus
    predecessor: Passage | None
    chain_m: FloatArray
    posterior: tuple[SampleSet, EnsembleRun] | None = None


@dataclass
class _CutRecord:
    release: Release
    envelope: Envelope
    plan: CutPlan
    catch_up: CatchUp
    measured: set[str] = field(default_factory=set)
    # the advice last published for the cut: an update keeps the entries of retarders passed
    advice: RetarderAdvice = field(default_factory=RetarderAdvice)
    # the cut ahead on its track on whose rear some of its release-time samples couple, where
    # that cut stops short (the chain of :meth:`Predictor._coupling_offsets`); None if none
    behind: str | None = None


class Predictor:
    """Holds the wind, the recent cuts and the metrics, and predicts each release.

    Parameters
    ----------
    config : PredictorConfig
    start_s : float
        Time the service started [s since epoch], for the release STALE timer.
    windows : bool
        False: the advice without its exit-speed windows
        (:class:`~hump_predictor.service.advice.Advisor`), only with
        ``decision.advice_policy`` ``fixed``: blind scoring, which scores the speeds only.
    """

    def __init__(self, config: PredictorConfig, start_s: float, windows: bool = True) -> None:
        if not windows:  # at entry, not at the first release
            refuse_without_windows(config.decision)
        self._config = config
        self._windows = windows
        self.wind = WindEstimator(config.wind, config.track_bearing_deg)
        self.counters: Counter[str] = Counter()
        self.metrics: dict[tuple[str, str], RunningMetrics] = {}
        self._recent: OrderedDict[str, _CutRecord] = OrderedDict()
        # the cuts still expected at a detector, with their ensembles
        self._ensembles: OrderedDict[str, CutEnsemble] = OrderedDict()
        self._sequences: OrderedDict[int, None] = OrderedDict()
        self._last_sequence: int | None = None
        self._previous: Passage | None = None
        self._routes = {track: config.yard.route(track) for track in config.yard.tracks}
        self.fill = TrackFill(
            {t: r.length_m - r.clearance_m for t, r in self._routes.items()},
            config.track.unknown_free_share,
            config.track.stale_after_s,
            config.track.trim_after_s,
        )
        self.group_metrics: dict[str, RunningMetrics] = {}
        # where cuts really couple, against where they were predicted to
        self.coupling = CouplingError(config.track)
        # the cuts read at their coupling point, latest last
        self._coupled: OrderedDict[str, None] = OrderedDict()
        # the latest cut's P50 time from release to its coupling point, per track [s]
        self._roll_s: dict[str, float] = {}
        self._start_s = start_s
        self._last_release_s = -math.inf
        self._last_gap_s = -math.inf
        self._last_failure: tuple[float, str] | None = None

    @property
    def config(self) -> PredictorConfig:
        """The configuration in force."""
        return self._config

    def reconfigure(self, config: PredictorConfig) -> None:
        """Use ``config`` from the next event on (the caller never interleaves events)."""
        self._config = config
        self.wind.config = config.wind
        self.fill.unknown_free_share = config.track.unknown_free_share
        self.fill.stale_after_s = config.track.stale_after_s
        self.fill.trim_after_s = config.track.trim_after_s
        self.coupling.configure(config.track)

    # -- wind ------------------------------------------------------------------------------
    def on_wind(self, sample: WindSample, now_s: float) -> str | None:
        """Keep a wind sample; return the rejection reason, if any (also counted)."""
        reason = self.wind.add(sample, now_s)
        self.counters["wind_received"] += 1
        if reason:
            self.counters[f"wind_rejected.{reason}"] += 1
        return reason

    # -- releases --------------------------------------------------------------------------
    def on_release(self, release: Release, now_s: float) -> ReleaseOutcome:
        """Validate a release and predict its envelope.

        Parameters
        ----------
        release : Release
        now_s : float
            Receive time [s since epoch].
        """
        self.counters["releases_received"] += 1
        cfg = self._config
        refusal = check_release(
            release,
            now_s,
            cfg.release.future_tolerance_s,
            cfg.release.max_age_s,
            cfg.yard.tracks,
        )
        earlier = self._recent.get(release.cut_id)
        rerouted = (
            refusal is None
            and earlier is not None
            and release.sequence > earlier.release.sequence
            and release.sequence not in self._sequences
            and release.destination_track != earlier.release.destination_track
        )
        if refusal is None and not rerouted and (earlier or release.sequence in self._sequences):
            refusal = Refusal(
                "duplicate",
                f"cut_id {release.cut_id!r} or sequence {release.sequence} was already predicted",
            )
        if rerouted:
            assert earlier is not None
            refusal = self._too_late(earlier, release.destination_track, now_s)
        if refusal:
            self.counters[f"release_rejected.{refusal.reason}"] += 1
            return ReleaseOutcome(None, rejected=refusal.reason, detail=refusal.detail)
        self._last_release_s = now_s
        self._track_sequence(release.sequence, now_s)
        if rerouted:
            assert earlier is not None
            # the cut is already rolling: its release is the original one, on another track
            cut = replace(earlier.release, destination_track=release.destination_track)
            kept = self._ensembles.get(cut.cut_id)
            predecessor = kept.predecessor if kept is not None else None
            self.fill.forget(cut.cut_id)
        else:
            cut, predecessor = release, self._previous
        wind = self.wind.estimate(cut.stamp_s)
        try:
            # the track's fill as of the event's stamp, as the wind: a replay, live or
            # offline, judges it as the node did (the re-route's own stamp for a re-route)
            envelope, passage, check = self._predict(cut, wind, predecessor, release.stamp_s)
        except Exception as err:  # any failure must be counted, never raised
            self.counters["computation_failures"] += 1
            self._last_failure = (now_s, f"{release.cut_id}: {type(err).__name__}: {err}")
            return ReleaseOutcome(None, problems=(f"{type(err).__name__}: {err}",), wind=wind)
        problems = guard(envelope)
        if problems:
            self.counters["guard_failures"] += 1
            self._last_failure = (now_s, f"{release.cut_id}: guard: {'; '.join(problems)}")
            return ReleaseOutcome(None, problems=tuple(problems), wind=wind)
        self._remember(cut, release.sequence, envelope, passage, check, rerouted)
        self.counters["envelopes"] += 1
        if rerouted:
            self.counters["reroutes"] += 1
        return ReleaseOutcome(envelope, wind=wind)

    def _too_late(self, earlier: _CutRecord, track: str, now_s: float) -> Refusal | None:
        """A re-route that reaches the service after the cut passed the parting switch."""
        switch = self._config.yard.parting_switch(earlier.release.destination_track, track)
        if switch is None:
            return None
        env = earlier.envelope
        passed_s = env.stamp_s + float(env.time_s[1, env.chainage_name.index(switch.name)])
        if now_s > passed_s:  # NaN (never gets there) compares False: still in time
            return Refusal(
                "reroute_too_late",
                f"destination_track = {track!r}: cut {earlier.release.cut_id!r} passed the "
                f"parting switch {switch.name} (P50) {now_s - passed_s:.1f} s ago",
            )
        return None

    def _track_sequence(self, sequence: int, now_s: float) -> None:
        last = self._last_sequence
        if last is not None and sequence > last + 1:
            self.counters["sequence_gaps"] += 1
            self.counters["sequence_missing"] += sequence - last - 1
            self._last_gap_s = now_s
        elif last is not None and sequence < last:
            self.counters["sequence_out_of_order"] += 1
        self._last_sequence = sequence if last is None else max(last, sequence)

    def spec_for(self, release: Release, wind: WindEstimate) -> EnsembleSpec:
        """The input distributions of one release's ensemble."""
        ens, vehicle, calibration = (
            self._config.ensemble,
            self._config.vehicle,
            self._config.calibration,
        )
        area = release.frontal_area_m2
        cd = release.drag_coefficient
        return EnsembleSpec(
            release_speed_mps=_measured(release.speed_mps, ens.release_speed_sigma_mps, 1e-3),
            mass_kg=_measured(
                release.mass_kg, release.mass_kg * ens.mass_sigma_pct / 100, MIN_MASS_KG
            ),
            kappa=Fixed(vehicle.kappa),
            frontal_area_m2=Fixed(vehicle.frontal_area_m2 if math.isnan(area) else area),
            drag_coefficient=Fixed(vehicle.drag_coefficient if math.isnan(cd) else cd),
            resistance_permille=calibration.active.resistance(
                Loading(release.loading), calibration.unknown_loaded_share
            ),
            gradient_offset_permille=_measured(0.0, ens.gradient_sigma_permille, -30.0),
            wind_mps=wind.distribution,
            air_density_kgpm3=Fixed(self._config.physics.air_density_kgpm3),
        )

    def _plan(
        self, track: str, now_s: float, length_m: float
    ) -> tuple[CutPlan, FillStatus, float | None]:
        """The route and coupling point of a cut of ``length_m`` [m] to ``track`` released at
        ``now_s`` [s since the epoch], the fill's status, and the coupling chainage on the
        track emptied since its last report when the release contradicts the estimate
        (:meth:`_emptied_m`) [m], else None."""
        cfg = self._config
        fill = self.fill.estimate(track, now_s)
        free_m = fill.free_length_m - fill.pending_length_m
        plan = plan_cut(
            self._routes[track],
            free_m,
            cfg.track.safety_margin_m,
            cfg.decision.retarder_exit_speeds_mps,
        )
        emptied_m = self._emptied_m(track, free_m, fill.pending_length_m, length_m, fill.status)
        return plan, FillStatus.STALE if emptied_m is not None else fill.status, emptied_m

    def _emptied_m(
        self, track: str, free_m: float, ahead_m: float, length_m: float, status: FillStatus
    ) -> float | None:
        """Where a cut of ``length_m`` [m] couples on ``track`` if the track was pulled out
        since its last report [m], when its release contradicts the estimate; else None.

        The yard sends a cut only to a track with room for it, and closes a track while its
        free length is below ``track.closed_below_m``.  A cut released to a track whose
        estimate leaves ``free_m`` [m] ahead of it, less than either, says the estimate is
        out of date: the likeliest change a report has not shown yet is a pull-out, which
        leaves the track's usable length free but for the ``ahead_m`` [m] of cuts on their
        way ahead of this one.  A track never reported (UNKNOWN) has no estimate to
        contradict.
        """
        if status is FillStatus.UNKNOWN or free_m >= max(
            self._config.track.closed_below_m, length_m
        ):
            return None
        route = self._routes[track]
        usable_m = route.length_m - route.clearance_m
        return route.coupling_chainage_m(
            max(usable_m - ahead_m, 0.0), self._config.track.safety_margin_m
        )

    def _predict(
        self, release: Release, wind: WindEstimate, predecessor: Passage | None, now_s: float
    ) -> tuple[Envelope, Passage, CatchUp]:
        cfg = self._config
        spec = self.spec_for(release, wind)
        seed = (cfg.ensemble.seed, int(release.sequence))
        length_m = release.wagon_count * cfg.track.wagon_length_m
        plan, fill, emptied_m = self._plan(release.destination_track, now_s, length_m)
        advisors: list[Advisor] = []

        offsets: list[tuple[FloatArray, FloatArray]] = []

        def advised(samples: SampleSet) -> dict[int, SpeedCap]:
            # the windows need the drawn samples (and where each couples); the rules choose
            # as the run reaches them
            due_s = release.stamp_s + self._roll_s.get(release.destination_track, 0.0)
            key = (*seed, 7)
            offsets.append(
                self._coupling_offsets(plan, samples.size, key, release.cut_id, due_s=due_s)
            )
            # the windows must hold on the emptied track too; the band is the estimate's
            windowed = (
                offsets[0][0]
                if emptied_m is None
                else self._coupling_offsets(
                    plan, samples.size, key, release.cut_id, due_s=due_s, emptied_m=emptied_m
                )[0]
            )
            advisors.append(
                Advisor(
                    plan,
                    samples,
                    cfg.decision,
                    seed,
                    cfg.physics.gravity_mps2,
                    cfg.ensemble.step_m,
                    coupling_offsets_m=windowed,
                    windows=self._windows,
                )
            )
            return advisors[0].caps()

        inputs, run = simulate(
            plan.profile,
            spec,
            cfg.ensemble.samples,
            seed,
            step_m=cfg.ensemble.step_m,
            speed_caps_mps=advised,
            gravity_mps2=cfg.physics.gravity_mps2,
            wind_process=wind.process,
        )
        run = self._spread_coupling(plan, inputs, run, offsets[0][0])
        passage = Passage(release.stamp_s, plan, run.time_s, run.speed_mps, length_m)
        gap_s, where = catch_up(
            predecessor, passage, cfg.yard, cfg.decision.switch_throw_time_s, seed
        )
        check = CatchUp(gap_s, where)
        advisor = advisors[0]
        envelope = envelope_of(
            release, wind, run, plan, check, fill, cfg, advisor.advice(), advisor.status()
        )
        self._ensembles[release.cut_id] = CutEnsemble(
            spec, seed, wind, inputs, run, plan, fill, predecessor, offsets[0][1]
        )
        return envelope, passage, check

    def _coupling_offsets(
        self,
        plan: CutPlan,
        n: int,
        key: tuple[int, ...],
        cut_id: str,
        shift_m: float = 0.0,
        due_s: float = -math.inf,
        emptied_m: float | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Each of ``n`` samples' coupling offset from ``plan``'s coupling point [m], within
        the track: about that point moved by ``shift_m`` [m] (a re-planned coupling point),
        the coupling error's draw (:class:`~hump_predictor.service.coupling.CouplingError`),
        or, in the share of samples where the cut ahead on the track stops short, that
        cut's rear (:meth:`TrackFill.shortfall_ahead_m`, from the point it was measured
        from: :meth:`TrackFill.chain_frame_m`), unless the yard has closed its
        gap by ``due_s`` [s since the epoch], when the cut is due to couple.  With
        ``emptied_m`` [m], the coupling chainage on the track pulled out since its last
        report (:meth:`_emptied_m`), a share :data:`EMPTIED_SHARE` of the samples couple
        there instead, with their own draw of the error: the offsets the advice's windows
        must hold for, while the band keeps the estimate's (flagged TRACK_FILL_STALE).
        ``key`` seeds the draws.

        Returns
        -------
        offsets_m, chain_m : FloatArray
            The offsets [m], shape (n,); and the same where they are the rear of a cut ahead
            that stopped short, 0 elsewhere [m], shape (n,): a cut coupled there leaves its
            own rear that much nearer for the cut behind it (a chain of short cuts).
        """
        chainages = plan.profile.chainage_m
        coupling_m = float(chainages[-1])
        before_m = float(chainages[-2]) if chainages.size > 1 else 0.0
        low_m = min(min(0.0, before_m + MIN_CLEARANCE_M - coupling_m) - shift_m, 0.0)
        high_m = max(max(0.0, plan.route.length_m - coupling_m) - shift_m, 0.0)
        rng = np.random.default_rng(list(key))
        offsets = self.coupling.offsets(n, rng, low_m, high_m)
        ahead = self.fill.shortfall_ahead_m(plan.route.track, cut_id, due_s)
        chained = np.zeros(n, dtype=bool)
        if ahead is not None and ahead.size and np.any(ahead < 0.0):
            short = ahead[rng.integers(0, ahead.size, n)]
            chained = short < 0.0
            # the cut ahead's shortfall is measured from its own coupling point: a report
            # since its release moves this plan, not where that cut stops
            frame_m = self.fill.chain_frame_m(plan.route.track, cut_id)
            moved_m = frame_m - coupling_m - shift_m if math.isfinite(frame_m) else 0.0
            offsets = np.where(chained, np.clip(moved_m + short + offsets, low_m, high_m), offsets)
        if emptied_m is not None:  # drawn last: the other draws stay as they were
            emptied = rng.random(n) < EMPTIED_SHARE
            moved_m = emptied_m - coupling_m - shift_m  # the emptied point from the plan's
            error = self.coupling.offsets(n, rng, low_m - moved_m, high_m - moved_m)
            offsets = np.where(emptied, moved_m + error, offsets)
            chained &= ~emptied
        offsets = offsets + shift_m
        return offsets, np.where(chained, np.minimum(offsets, 0.0), 0.0)

    def _replan(self, plan: CutPlan, release: Release, m: Measurement) -> CutPlan:
        """The cut's plan with its coupling point from the track's fill as of reading ``m``
        (the cuts that stood or stopped short since its release, as the occupancy reports
        now show them); ``plan`` itself when that point has not moved, or would lie before
        the reading or the route's last fixed point."""
        cfg = self._config
        free_m = self.fill.free_ahead_m(release.destination_track, release.cut_id)
        if free_m is None:
            return plan
        new = plan_cut(
            plan.route, free_m, cfg.track.safety_margin_m, cfg.decision.retarder_exit_speeds_mps
        )
        chainages = plan.profile.chainage_m
        before_m = float(chainages[-2]) if chainages.size > 1 else 0.0
        floor_m = max(before_m, m.chainage_m) + MIN_CLEARANCE_M
        moved = abs(new.coupling_chainage_m - plan.coupling_chainage_m) > 1e-6
        return new if moved and new.coupling_chainage_m > floor_m else plan

    def _emptied_after(self, release: Release, now_s: float) -> float | None:
        """:meth:`_emptied_m` for ``release``, on its way, as its track's fill stands at
        ``now_s`` [s since the epoch] (None when it is no longer expected there)."""
        track = release.destination_track
        free_m = self.fill.free_ahead_m(track, release.cut_id)
        ahead_m = self.fill.ahead_m(track, release.cut_id, now_s)
        if free_m is None or ahead_m is None:
            return None
        status = self.fill.estimate(track, now_s).status
        length_m = release.wagon_count * self._config.track.wagon_length_m
        return self._emptied_m(track, free_m, ahead_m, length_m, status)

    def _spread_coupling(
        self, plan: CutPlan, samples: SampleSet, run: EnsembleRun, offsets: FloatArray
    ) -> EnsembleRun:
        """``run`` with each sample coupling at its own offset [m] from the predicted
        coupling point (:meth:`_coupling_offsets`, the same the advice was computed for):
        the coupling-point speeds carry the track fill's error."""
        if not offsets.any():
            return run
        return shift_last_point(
            run, plan.profile, samples, offsets, self._config.physics.gravity_mps2
        )

    def _remember(
        self,
        release: Release,
        sequence: int,
        envelope: Envelope,
        passage: Passage,
        check: CatchUp,
        rerouted: bool,
    ) -> None:
        limit = self._config.release.history
        kept = self._ensembles.get(release.cut_id)
        behind = None
        if kept is not None and kept.chain_m.any():  # before it is expected itself
            behind = self.fill.cut_ahead(release.destination_track, release.cut_id)
        self._recent[release.cut_id] = _CutRecord(
            release, envelope, passage.plan, check, advice=envelope.advice, behind=behind
        )
        self._sequences[sequence] = None
        while len(self._recent) > limit:
            self._recent.popitem(last=False)
        while len(self._sequences) > limit:
            self._sequences.popitem(last=False)
        while len(self._ensembles) > UPDATE_HISTORY:
            self._ensembles.popitem(last=False)
        if not rerouted:
            self._previous = passage
        # how long the next cut to this track will take to couple, about [s]
        self._roll_s[release.destination_track] = _coupling_time_s(envelope)
        self.fill.expect(
            release.destination_track,
            release.cut_id,
            passage.length_m,
            release.stamp_s + _coupling_time_s(envelope),
            _shortfall_m(kept.run, kept.plan, kept.chain_m) if kept is not None else None,
            release.stamp_s + _stand_time_s(kept.run) if kept is not None else None,
            float(kept.run.chainage_m[-1]) if kept is not None else math.nan,
            release.stamp_s,
        )

    # -- track occupancy -------------------------------------------------------------------
    def on_occupancy(self, report: Occupancy, now_s: float) -> str | None:
        """Take a track's occupancy report; return the rejection reason, if any (counted)."""
        self.counters["occupancy_received"] += 1
        refusal = check_occupancy(
            report,
            now_s,
            self._config.release.future_tolerance_s,
            {t: self.fill.usable_length_m(t) for t in self.fill.tracks},
        )
        if refusal:
            self.counters[f"occupancy_rejected.{refusal.reason}"] += 1
            return refusal.reason
        self.fill.on_occupancy(report)
        return None

    # -- measurements ----------------------------------------------------------------------
    def on_measurement(self, m: Measurement, now_s: float) -> MatchOutcome:
        """Score a measured speed against its cut's release-time envelope."""
        self.counters["measurements_received"] += 1
        longest_m = max(r.length_m for r in self._routes.values())
        refusal = check_measurement(m, longest_m)
        record = self._recent.get(m.cut_id) if refusal is None else None
        if refusal is None and record is None:
            refusal = Refusal("unknown_cut", f"cut_id {m.cut_id!r}: no recent release of that cut")
        if refusal is None and record is not None and m.detector_id in record.measured:
            refusal = Refusal(
                "duplicate",
                f"detector {m.detector_id!r} already reported cut {m.cut_id!r}",
            )
        env = record.envelope if record else None
        # beyond the coupling point, up to the track's end: the cut coupled where the standing
        # wagons really are, scored against the coupling point (np.interp holds the last value)
        end_m = record.plan.route.length_m if record else math.nan
        if refusal is None and env is not None and not env.chainage_m[0] <= m.chainage_m <= end_m:
            refusal = Refusal(
                "outside_envelope",
                f"chainage = {m.chainage_m:g} m: expected "
                f"[{env.chainage_m[0]:g}, {end_m:g}] m, from the first report chainage to "
                "the end of the cut's track",
            )
        if refusal:
            self.counters[f"measurement_rejected.{refusal.reason}"] += 1
            return MatchOutcome(rejected=refusal.reason, detail=refusal.detail)
        assert record is not None and env is not None  # not refused: a known cut
        record.measured.add(m.detector_id)
        p05, p50, p95 = (
            float(np.interp(m.chainage_m, env.chainage_m, env.speed_mps[i])) for i in range(3)
        )
        error = m.speed_mps - p50
        low_mps, high_mps = reading_band_mps(p05, p50, p95, self._config.update.detector_sigma_mps)
        inside = low_mps <= m.speed_mps <= high_mps
        loading = Loading(record.release.loading).label
        key = (loading, env.season)
        pit_value, crps_value = self._scores(m)
        scores = (error, inside, pit_value, crps_value, m.detector_id)
        self.metrics.setdefault(key, RunningMetrics()).add(*scores)
        group = route_group(record.plan.route)
        self.group_metrics.setdefault(group, RunningMetrics()).add(*scores)
        self.counters["measurements_scored"] += 1
        if m.detector_id == COUPLING_POINT:  # after its own scoring: it scores the prior
            # Where the cut ahead may have stopped short, the samples coupling on its rear
            # carry that error already: unless it is known to have coupled, the error is
            # the chain's, and kept it would count twice (too few samples beyond the point).
            if record.behind is None or record.behind in self._coupled:
                self.coupling.add(m.chainage_m - record.plan.coupling_chainage_m)
            self._coupled[m.cut_id] = None
            while len(self._coupled) > self._config.release.history:
                self._coupled.popitem(last=False)
        if m.chainage_m >= record.plan.coupling_chainage_m - self._config.track.safety_margin_m:
            self.fill.confirm(m.cut_id, m.stamp_s)  # it has reached its coupling point
        updated, posterior = self._update(record, m)
        return MatchOutcome(
            None,
            (p05, p50, p95),
            error,
            inside,
            loading,
            env.season,
            updated,
            posterior,
            pit=pit_value,
            crps_mps=crps_value,
        )

    def _scores(self, m: Measurement) -> tuple[float, float]:
        """PIT [-] and CRPS [m/s] of a reading against its cut's release-time ensemble (NaN
        once the ensemble is no longer kept)."""
        kept = self._ensembles.get(m.cut_id)
        if kept is None:
            return math.nan, math.nan
        seed = zlib.crc32(f"{self._config.ensemble.seed}/{m.cut_id}/{m.detector_id}".encode())
        return reading_scores(
            kept.run.speed_mps,
            kept.run.arrived,
            kept.run.chainage_m,
            m.chainage_m,
            m.speed_mps,
            self._config.update.detector_sigma_mps,
            seed=seed,
        )

    def _update(
        self, record: _CutRecord, m: Measurement
    ) -> tuple[Envelope | None, Posterior | None]:
        """The online update of one cut from one measured speed (counted, never raised)."""
        cfg = self._config
        kept = self._ensembles.get(record.release.cut_id)
        if not cfg.update.enabled or kept is None:
            return None, None
        # the re-advice runs on from the first retarder ahead: the update's run stops there
        ahead = [r.chainage_m for r in kept.plan.route.retarders if r.chainage_m > m.chainage_m]
        try:
            post, run, posterior, reason = update(
                cfg,
                kept.plan,
                record.release,
                kept.spec,
                kept.seed,
                m,
                cfg.update.detector_sigma_mps,
                kept.posterior or (kept.inputs, kept.run),
                kept.wind.process,
                until_chainage_m=ahead[0] if ahead else None,
            )
            if reason:
                self.counters[f"update_skipped.{reason}"] += 1
                return None, None
            assert post is not None and run is not None  # no reason: an update was made
            plan = self._replan(kept.plan, record.release, m)
            shift_m = plan.coupling_chainage_m - kept.plan.coupling_chainage_m
            emptied_m = self._emptied_after(record.release, m.stamp_s)
            key = (*kept.seed, 7, round(m.chainage_m * 1000))
            due_s = record.release.stamp_s + _coupling_time_s(record.envelope)
            offsets, chain_m = self._coupling_offsets(
                kept.plan, post.size, key, m.cut_id, shift_m, due_s
            )
            windowed = (
                offsets
                if emptied_m is None
                else self._coupling_offsets(
                    kept.plan, post.size, key, m.cut_id, shift_m, due_s, emptied_m
                )[0]
            )
            run, advisor = self._readvise(kept, record.advice, post, run, m.chainage_m, windowed)
            run = self._spread_coupling(kept.plan, post, run, offsets)
            envelope = envelope_of(
                record.release,
                kept.wind,
                run,
                plan,
                record.catch_up,
                FillStatus.STALE if emptied_m is not None else kept.fill,
                cfg,
                advisor.advice(),
                Status.UPDATED_FROM_MEASUREMENT | advisor.status(),
            )
        except Exception as err:  # an update must never take the node down
            self.counters["update_failures"] += 1
            self._last_failure = (m.stamp_s, f"update of {m.cut_id}: {type(err).__name__}: {err}")
            return None, None
        problems = guard(envelope)
        if problems:
            self.counters["guard_failures"] += 1
            self._last_failure = (m.stamp_s, f"update of {m.cut_id}: guard: {problems}")
            return None, None
        self.counters["updates"] += 1
        record.advice = envelope.advice
        # a guarded update: the prior of the cut's next reading
        self._ensembles[m.cut_id] = replace(kept, posterior=(post, run), chain_m=chain_m)
        self.fill.set_shortfall(
            m.cut_id,
            _shortfall_m(run, kept.plan, chain_m),
            record.release.stamp_s + _stand_time_s(run),
            float(run.chainage_m[-1]),
        )
        return envelope, posterior

    def _readvise(
        self,
        kept: CutEnsemble,
        previous: RetarderAdvice,
        post: SampleSet,
        run: EnsembleRun,
        chainage_m: float,
        coupling_offsets_m: FloatArray,
    ) -> tuple[EnsembleRun, Advisor]:
        """The posterior run from the first retarder ahead of ``chainage_m`` [m] on, each
        retarder ahead advised from the posterior samples ``post`` (coupling at their
        ``coupling_offsets_m`` [m]); the retarders behind keep ``previous``.  Up to that
        retarder ``run`` is kept (nothing brakes in between)."""
        cfg, plan = self._config, kept.plan
        advisor = Advisor(
            plan,
            post,
            cfg.decision,
            kept.seed,
            cfg.physics.gravity_mps2,
            cfg.ensemble.step_m,
            start_chainage_m=chainage_m,
            previous=previous,
            coupling_offsets_m=coupling_offsets_m,
            windows=self._windows,
        )
        ahead = [r for r in plan.route.retarders if r.chainage_m > chainage_m]
        if not ahead:
            return run, advisor
        first = plan.index(ahead[0].name)
        entry = run.speed_mps[:, first]
        moving = np.isfinite(entry)
        onward = integrate_distance(
            plan.profile,
            replace(post, release_speed_mps=np.where(moving, entry, 1e-3)),
            gravity_mps2=cfg.physics.gravity_mps2,
            step_m=cfg.ensemble.step_m,
            start_chainage_m=ahead[0].chainage_m,
            start_time_s=np.where(moving, run.time_s[:, first], 0.0),
            speed_caps_mps=advisor.caps(),
        )
        later = (np.arange(run.chainage_m.size) > first)[None, :]
        # a sample that never reached the retarder stays where it stopped
        keep_old = ~later | ~moving[:, None]
        speed = np.where(keep_old, run.speed_mps, onward.speed_mps)
        times = np.where(keep_old, run.time_s, onward.time_s)
        winds = None
        if run.wind_mps is not None and onward.wind_mps is not None:
            winds = np.where(keep_old, run.wind_mps, onward.wind_mps)
        merged = EnsembleRun(
            chainage_m=run.chainage_m,
            speed_mps=speed,
            time_s=times,
            arrived=np.isfinite(speed),
            stop_chainage_m=np.where(moving, onward.stop_chainage_m, run.stop_chainage_m),
            mass_kg=run.mass_kg,
            wind_mps=winds,
        )
        return merged, advisor

    # -- diagnostics -----------------------------------------------------------------------
    def diagnostics(self, now_s: float) -> list[DiagnosticReport]:
        """Wind, release, calibration and validation statuses at ``now_s`` [s since epoch]."""
        activity = ReleaseActivity(
            self._start_s, self._last_release_s, self._last_gap_s, self._last_failure
        )
        return diagnostic_reports(
            now_s,
            self.counters,
            self.wind.estimate(now_s),
            activity,
            self._config.release.stale_after_s,
            self.metrics,
            self._config.calibration.active,
            self.group_metrics,
            {t: self.fill.estimate(t, now_s) for t in self.fill.tracks},
        )


# The normal quantile of P95: a band from P5 to P95 is P50 -/+ this many standard deviations.
Z95 = 1.6448536269514722


def reading_band_mps(
    p05_mps: float, p50_mps: float, p95_mps: float, detector_sigma_mps: float
) -> tuple[float, float]:
    """The P5-P95 band of a detector's reading: the predicted speed's band and its error.

    A reading is the true speed plus the detector's error (normal, ``detector_sigma_mps``
    [m/s]); each half of the band widens as the square root of the sum of squares, exact for a
    normal speed and close otherwise.  Without it a band narrower than the detector's error
    (just behind a retarder that brought every cut to its exit speed) misses readings for
    want of sensor noise, not of calibration.

    Returns
    -------
    (float, float)
        The reading's P5 and P95 [m/s].
    """
    noise = Z95 * detector_sigma_mps
    return (
        p50_mps - math.hypot(p50_mps - p05_mps, noise),
        p50_mps + math.hypot(p95_mps - p50_mps, noise),
    )


def route_group(route: Route) -> str:
    """The route group of a route: its group retarder (the tracks behind it), or ``all``."""
    groups = [r.name for r in route.retarders if r.position is BrakingPosition.GROUP]
    return groups[0] if groups else "all"


SHORTFALL_SAMPLES = 256
"""Samples of a cut's shortfall kept for the cut behind it on its track [-]."""


def _shortfall_m(run: EnsembleRun, plan: CutPlan, chain_m: FloatArray) -> FloatArray:
    """Where each of (up to :data:`SHORTFALL_SAMPLES` of) ``run``'s samples comes to stand
    short of ``plan``'s coupling point [m]: negative for one that stops on its track, and for
    one that couples on the rear of a cut ahead that stopped short (``chain_m`` [m], shape
    (n,): see :meth:`Predictor._coupling_offsets`); 0 for one that couples there, and for one
    that stops before the track's clearance point (the trimmer pushes it on at once)."""
    n = run.speed_mps.shape[0]
    picked = np.linspace(0, n - 1, min(n, SHORTFALL_SAMPLES)).astype(int)
    stop = np.asarray(run.stop_chainage_m, dtype=float)[picked]
    coupled = np.asarray(run.arrived, dtype=bool)[picked, -1]
    on_track = np.isfinite(stop) & (stop > plan.route.clearance_m)
    stopped = np.where(on_track, stop - float(run.chainage_m[-1]), 0.0)
    shortfall = np.where(coupled, np.asarray(chain_m, dtype=float)[picked], stopped)
    return np.minimum(shortfall, 0.0)


STAND_QUANTILE = 95.0
"""The share of a cut's samples standing by its stand time [%] (:func:`_stand_time_s`)."""
SLOWEST_CREEP_MPS = 0.05
"""Speed below which a sample stopping short is taken to creep no slower [m/s]."""


def _stand_time_s(run: EnsembleRun) -> float:
    """When ``run``'s cut stands in :data:`STAND_QUANTILE` % of its samples [s after
    release]: a coupled sample at its coupling time; one that stops short from the last report
    point it passed, decelerating uniformly to its stop (no slower than
    :data:`SLOWEST_CREEP_MPS`)."""
    speed, times = np.asarray(run.speed_mps, dtype=float), np.asarray(run.time_s, dtype=float)
    passed = np.isfinite(speed)
    _, last = last_passed(passed)
    rows = np.arange(speed.shape[0])
    v, t = speed[rows, last], times[rows, last]
    chainage = np.asarray(run.chainage_m, dtype=float)[last]
    stop = np.asarray(run.stop_chainage_m, dtype=float)
    creep = (
        2.0
        * np.maximum(np.nan_to_num(stop - chainage), 0.0)
        / np.maximum(np.nan_to_num(v), SLOWEST_CREEP_MPS)
    )
    stand = np.where(passed[:, -1], times[:, -1], np.nan_to_num(t) + creep)
    return float(np.percentile(stand, STAND_QUANTILE))


def _coupling_time_s(envelope: Envelope) -> float:
    """P50 time after release at the coupling point [s]; for a cut predicted to stop short,
    the last P50 time it is predicted to pass (it stands on its track from then on)."""
    times = envelope.time_s[1][np.isfinite(envelope.time_s[1])]
    return float(times[-1]) if times.size else 0.0


def _measured(value: float, sigma: float, lower: float) -> Distribution:
    """A measured value with a normal sensor error, truncated at 5 sigma and at ``lower``."""
    if sigma <= 0:
        return Fixed(value)
    return TruncatedNormal(value, sigma, max(value - 5 * sigma, lower), value + 5 * sigma)
