"""The live prediction service, free of ROS: events in, envelopes and diagnostics out.

The node and the offline replay both drive this class, so a recorded day
replayed without DDS gives the envelopes the live node gave.  Every input is
validated here; a rejected input is counted by reason and never reaches the
ensemble; a failure inside a computation is counted and reported, and no
envelope comes out of it.
"""

from __future__ import annotations

import math
from collections import Counter, OrderedDict
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.dynamics import EnsembleRun
from hump_predictor.physics.inputs import MIN_MASS_KG, Loading, SampleSet
from hump_predictor.service.admission import Refusal, check_measurement, check_release
from hump_predictor.service.decisions import catch_up_gap_p05_s, envelope_of
from hump_predictor.service.diagnostics import (
    DiagnosticReport,
    ReleaseActivity,
    diagnostic_reports,
)
from hump_predictor.service.envelope import Envelope, Status, guard
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.service.metrics import RunningMetrics
from hump_predictor.service.update import Posterior, update
from hump_predictor.service.wind import WindEstimate, WindEstimator
from hump_predictor.uncertainty.distributions import Distribution, Fixed, TruncatedNormal
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate

UPDATE_HISTORY = 16  # cuts whose ensembles are kept for the online update (~2 MB each)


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
        P5 <= measured <= P95.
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
    """

    spec: EnsembleSpec
    seed: tuple[int, int]
    wind: WindEstimate
    inputs: SampleSet
    run: EnsembleRun


@dataclass
class _CutRecord:
    release: Release
    envelope: Envelope
    measured: set[str] = field(default_factory=set)


class Predictor:
    """Holds the wind, the recent cuts and the metrics, and predicts each release.

    Parameters
    ----------
    config : PredictorConfig
    start_s : float
        Time the service started [s since epoch], for the release STALE timer.
    """

    def __init__(self, config: PredictorConfig, start_s: float) -> None:
        self._config = config
        self.wind = WindEstimator(config.wind, config.track_bearing_deg)
        self.counters: Counter[str] = Counter()
        self.metrics: dict[tuple[str, str], RunningMetrics] = {}
        self._recent: OrderedDict[str, _CutRecord] = OrderedDict()
        # the cuts still expected at a detector, with their ensembles
        self._ensembles: OrderedDict[str, CutEnsemble] = OrderedDict()
        self._sequences: OrderedDict[int, None] = OrderedDict()
        self._last_sequence: int | None = None
        self._previous_switch_times: tuple[float, NDArray[np.float64]] | None = None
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
        refusal = check_release(
            release,
            now_s,
            self._config.release.future_tolerance_s,
            self._config.release.max_age_s,
        )
        if refusal is None and (
            release.cut_id in self._recent or release.sequence in self._sequences
        ):
            refusal = Refusal(
                "duplicate",
                f"cut_id {release.cut_id!r} or sequence {release.sequence} was already predicted",
            )
        if refusal:
            self.counters[f"release_rejected.{refusal.reason}"] += 1
            return ReleaseOutcome(None, rejected=refusal.reason, detail=refusal.detail)
        self._last_release_s = now_s
        self._track_sequence(release.sequence, now_s)
        wind = self.wind.estimate(release.stamp_s)
        try:
            envelope, switch_times = self._predict(release, wind)
        except Exception as err:  # any failure must be counted, never raised
            self.counters["computation_failures"] += 1
            self._last_failure = (now_s, f"{release.cut_id}: {type(err).__name__}: {err}")
            return ReleaseOutcome(None, problems=(f"{type(err).__name__}: {err}",), wind=wind)
        problems = guard(envelope)
        if problems:
            self.counters["guard_failures"] += 1
            self._last_failure = (now_s, f"{release.cut_id}: guard: {'; '.join(problems)}")
            return ReleaseOutcome(None, problems=tuple(problems), wind=wind)
        self._remember(release, envelope, switch_times)
        self.counters["envelopes"] += 1
        return ReleaseOutcome(envelope, wind=wind)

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

    def _predict(self, release: Release, wind: WindEstimate) -> tuple[Envelope, np.ndarray]:
        cfg = self._config
        dec = cfg.decision
        spec = self.spec_for(release, wind)
        seed = (cfg.ensemble.seed, int(release.sequence))
        inputs, run = simulate(
            cfg.profile,
            spec,
            cfg.ensemble.samples,
            seed,
            step_m=cfg.ensemble.step_m,
            speed_caps_mps=dec.speed_caps_mps,
            gravity_mps2=cfg.physics.gravity_mps2,
        )
        switch_times = run.time_s[:, list(dec.switch_indices)]
        gap = catch_up_gap_p05_s(release.stamp_s, switch_times, self._previous_switch_times, seed)
        envelope = envelope_of(release, wind, inputs, run, gap, cfg)
        self._ensembles[release.cut_id] = CutEnsemble(spec, seed, wind, inputs, run)
        return envelope, switch_times

    def _remember(self, release: Release, envelope: Envelope, switch_times: np.ndarray) -> None:
        limit = self._config.release.history
        self._recent[release.cut_id] = _CutRecord(release, envelope)
        self._sequences[release.sequence] = None
        while len(self._recent) > limit:
            self._recent.popitem(last=False)
        while len(self._sequences) > limit:
            self._sequences.popitem(last=False)
        while len(self._ensembles) > UPDATE_HISTORY:
            self._ensembles.popitem(last=False)
        self._previous_switch_times = (release.stamp_s, switch_times)

    # -- measurements ----------------------------------------------------------------------
    def on_measurement(self, m: Measurement, now_s: float) -> MatchOutcome:
        """Score a measured speed against its cut's release-time envelope."""
        self.counters["measurements_received"] += 1
        refusal = check_measurement(m, self._config.profile.length_m)
        record = self._recent.get(m.cut_id) if refusal is None else None
        if refusal is None and record is None:
            refusal = Refusal("unknown_cut", f"cut_id {m.cut_id!r}: no recent release of that cut")
        if refusal is None and record is not None and m.detector_id in record.measured:
            refusal = Refusal(
                "duplicate",
                f"detector {m.detector_id!r} already reported cut {m.cut_id!r}",
            )
        env = record.envelope if record else None
        if (
            refusal is None
            and env is not None
            and not env.chainage_m[0] <= m.chainage_m <= env.chainage_m[-1]
        ):
            refusal = Refusal(
                "outside_envelope",
                f"chainage = {m.chainage_m:g} m: expected "
                f"[{env.chainage_m[0]:g}, {env.chainage_m[-1]:g}] m, the report "
                "chainages",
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
        inside = p05 <= m.speed_mps <= p95
        loading = Loading(record.release.loading).label
        key = (loading, env.season)
        self.metrics.setdefault(key, RunningMetrics()).add(error, inside)
        self.counters["measurements_scored"] += 1
        updated, posterior = self._update(record, m)
        return MatchOutcome(
            None, (p05, p50, p95), error, inside, loading, env.season, updated, posterior
        )

    def _update(
        self, record: _CutRecord, m: Measurement
    ) -> tuple[Envelope | None, Posterior | None]:
        """The online update of one cut from one measured speed (counted, never raised)."""
        cfg = self._config
        kept = self._ensembles.get(record.release.cut_id)
        if not cfg.update.enabled or kept is None:
            return None, None
        try:
            post, run, posterior, reason = update(
                cfg,
                record.release,
                kept.spec,
                kept.seed,
                m,
                cfg.update.detector_sigma_mps,
                (kept.inputs, kept.run),
            )
            if reason:
                self.counters[f"update_skipped.{reason}"] += 1
                return None, None
            assert post is not None and run is not None  # no reason: an update was made
            envelope = envelope_of(
                record.release,
                kept.wind,
                post,
                run,
                record.envelope.catch_up_gap_p05_s,
                cfg,
                Status.UPDATED_FROM_MEASUREMENT,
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
        return envelope, posterior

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
        )


def _measured(value: float, sigma: float, lower: float) -> Distribution:
    """A measured value with a normal sensor error, truncated at 5 sigma and at ``lower``."""
    if sigma <= 0:
        return Fixed(value)
    return TruncatedNormal(value, sigma, max(value - 5 * sigma, lower), value + 5 * sigma)
