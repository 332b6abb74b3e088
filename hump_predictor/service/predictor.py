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

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.dynamics import EnsembleRun
from hump_predictor.physics.inputs import (
    MAX_MASS_KG,
    MAX_SPEED_MPS,
    MIN_MASS_KG,
    Loading,
    SampleSet,
)
from hump_predictor.service.envelope import Envelope, Status, guard
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.service.metrics import RunningMetrics
from hump_predictor.service.update import Posterior, update
from hump_predictor.service.wind import WindEstimate, WindEstimator, WindStatus
from hump_predictor.uncertainty.distributions import Distribution, Fixed, TruncatedNormal
from hump_predictor.uncertainty.ensemble import EnsembleSpec, percentiles, simulate, summarise

PERCENTILES = (5.0, 50.0, 95.0)
MAX_CUT_ID_LENGTH = 64
MAX_WAGONS = 200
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
class DiagnosticReport:
    """One diagnostic status: ``level`` is OK, WARN, ERROR or STALE."""

    name: str
    level: str
    message: str
    values: dict[str, str]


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
        self.wind = WindEstimator(config.wind, float(config["track_bearing_deg"]))
        self.counters: Counter[str] = Counter()
        self.metrics: dict[tuple[str, str], RunningMetrics] = {}
        self._recent: OrderedDict[str, _CutRecord] = OrderedDict()
        # the cuts still expected at a detector: spec, seed, wind and their ensemble
        self._specs: OrderedDict[
            str, tuple[EnsembleSpec, tuple[int, int], WindEstimate, tuple[SampleSet, EnsembleRun]]
        ] = OrderedDict()
        self._sequences: OrderedDict[int, None] = OrderedDict()
        self._last_sequence: int | None = None
        self._previous_switch_times: tuple[float, np.ndarray] | None = None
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
        refusal = self._check_release(release, now_s)
        if refusal is None and (
            release.cut_id in self._recent or release.sequence in self._sequences
        ):
            refusal = (
                "duplicate",
                f"cut_id {release.cut_id!r} or sequence {release.sequence} was already predicted",
            )
        if refusal:
            self.counters[f"release_rejected.{refusal[0]}"] += 1
            return ReleaseOutcome(None, rejected=refusal[0], detail=refusal[1])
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

    def _check_release(self, r: Release, now_s: float) -> tuple[str, str] | None:
        """(diagnostics key, what is wrong with which field, in its unit), or None."""
        if not _good_id(r.cut_id):
            return "bad_cut_id", f"cut_id = {_shown(r.cut_id)}: {ID_RULE}"
        for name, value, unit in (
            ("stamp", r.stamp_s, "s since the epoch"),
            ("speed", r.speed_mps, "m/s"),
            ("mass", r.mass_kg, "kg"),
        ):
            if not math.isfinite(value):
                return "non_finite", f"{name} = {value} {unit}: expected a finite number"
        if r.stamp_s <= 0:
            return "non_finite", f"stamp = {r.stamp_s} s: expected a time after the epoch"
        tolerance_s = float(self._config["release.future_tolerance_s"])
        if r.stamp_s > now_s + tolerance_s:
            return "future_stamp", (
                f"stamp {r.stamp_s - now_s:.3f} s ahead of the node's "
                f"clock: expected at most release.future_tolerance_s = "
                f"{tolerance_s:g} s"
            )
        max_age_s = float(self._config["release.max_age_s"])
        if max_age_s > 0 and r.stamp_s < now_s - max_age_s:
            return "old_stamp", (
                f"stamp {now_s - r.stamp_s:.3f} s old when received: expected "
                f"at most release.max_age_s = {max_age_s:g} s"
            )
        if not isinstance(r.loading, Loading):
            return "bad_loading_state", (
                f"loading_state = {r.loading}: expected 0 (unknown), 1 (empty) or 2 (loaded)"
            )
        if not 0 < r.speed_mps <= MAX_SPEED_MPS:
            return "bad_speed", (
                f"speed = {r.speed_mps:g} m/s: expected (0, {MAX_SPEED_MPS:g}] m/s"
            )
        if not MIN_MASS_KG <= r.mass_kg <= MAX_MASS_KG:
            hint = (
                " (tonnes given as kg?)" if MIN_MASS_KG <= r.mass_kg * 1000 <= MAX_MASS_KG else ""
            )
            return "bad_mass", (
                f"mass = {r.mass_kg:g} kg: expected [{MIN_MASS_KG:g}, {MAX_MASS_KG:g}] kg{hint}"
            )
        if not 1 <= r.wagon_count <= MAX_WAGONS:
            return "bad_wagon_count", f"wagon_count = {r.wagon_count}: expected 1-{MAX_WAGONS}"
        if not (math.isnan(r.frontal_area_m2) or 1.0 <= r.frontal_area_m2 <= 30.0):
            return "bad_frontal_area", (
                f"frontal_area = {r.frontal_area_m2:g} m^2: expected "
                "[1, 30] m^2, or NaN for the configured value"
            )
        if not (math.isnan(r.drag_coefficient) or 0.1 <= r.drag_coefficient <= 5.0):
            return "bad_drag_coefficient", (
                f"drag_coefficient = {r.drag_coefficient:g}: "
                "expected [0.1, 5], or NaN for the configured value"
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
        cfg = self._config
        cal = cfg.active
        area = release.frontal_area_m2
        cd = release.drag_coefficient
        return EnsembleSpec(
            release_speed_mps=_measured(
                release.speed_mps, float(cfg["ensemble.release_speed_sigma_mps"]), 1e-3
            ),
            mass_kg=_measured(
                release.mass_kg,
                release.mass_kg * float(cfg["ensemble.mass_sigma_pct"]) / 100,
                MIN_MASS_KG,
            ),
            kappa=Fixed(float(cfg["vehicle.kappa"])),
            frontal_area_m2=Fixed(
                float(cfg["vehicle.frontal_area_m2"]) if math.isnan(area) else area
            ),
            drag_coefficient=Fixed(
                float(cfg["vehicle.drag_coefficient"]) if math.isnan(cd) else cd
            ),
            resistance_permille=cal.resistance(
                release.loading, float(cfg["calibration.unknown_loaded_share"])
            ),
            gradient_offset_permille=_measured(
                0.0, float(cfg["ensemble.gradient_sigma_permille"]), -30.0
            ),
            wind_mps=wind.distribution,
            air_density_kgpm3=Fixed(float(cfg["physics.air_density_kgpm3"])),
        )

    def _predict(self, release: Release, wind: WindEstimate) -> tuple[Envelope, np.ndarray]:
        cfg = self._config
        dec = cfg.decision
        spec = self.spec_for(release, wind)
        seed = (int(cfg["ensemble.seed"]), int(release.sequence))
        inputs, run = simulate(
            cfg.profile,
            spec,
            int(cfg["ensemble.samples"]),
            seed,
            step_m=float(cfg["ensemble.step_m"]),
            speed_caps_mps=dec.speed_caps_mps,
        )
        switch_times = run.time_s[:, list(dec.switch_indices)]
        gap = self._catch_up_gap(release.stamp_s, switch_times, seed)
        envelope = envelope_of(release, wind, inputs, run, gap, cfg)
        self._specs[release.cut_id] = (spec, seed, wind, (inputs, run))
        return envelope, switch_times

    def _catch_up_gap(
        self, stamp_s: float, switch_times: np.ndarray, seed: tuple[int, int]
    ) -> float:
        """Smallest P5 time gap to the preceding cut over the switch chainages [s]."""
        previous = self._previous_switch_times
        if previous is None or switch_times.shape[1] == 0:
            return math.nan
        prev_stamp, prev_times = previous
        # independent cuts: pair samples at random
        order = np.random.default_rng([*seed, 1]).permutation(prev_times.shape[0])
        count = min(prev_times.shape[0], switch_times.shape[0])
        gaps = (stamp_s - prev_stamp) + switch_times[:count] - prev_times[order[:count]]
        p05 = percentiles(gaps, (5.0,))[0]
        return float(np.nanmin(p05)) if np.isfinite(p05).any() else math.nan

    def _remember(self, release: Release, envelope: Envelope, switch_times: np.ndarray) -> None:
        limit = int(self._config["release.history"])
        self._recent[release.cut_id] = _CutRecord(release, envelope)
        self._sequences[release.sequence] = None
        while len(self._recent) > limit:
            self._recent.popitem(last=False)
        while len(self._sequences) > limit:
            self._sequences.popitem(last=False)
        while len(self._specs) > UPDATE_HISTORY:
            self._specs.popitem(last=False)
        self._previous_switch_times = (release.stamp_s, switch_times)

    # -- measurements ----------------------------------------------------------------------
    def on_measurement(self, m: Measurement, now_s: float) -> MatchOutcome:
        """Score a measured speed against its cut's release-time envelope."""
        self.counters["measurements_received"] += 1
        refusal = self._check_measurement(m)
        record = self._recent.get(m.cut_id) if refusal is None else None
        if refusal is None and record is None:
            refusal = ("unknown_cut", f"cut_id {m.cut_id!r}: no recent release of that cut")
        if refusal is None and m.detector_id in record.measured:
            refusal = (
                "duplicate",
                f"detector {m.detector_id!r} already reported cut {m.cut_id!r}",
            )
        env = record.envelope if record else None
        if refusal is None and not env.chainage_m[0] <= m.chainage_m <= env.chainage_m[-1]:
            refusal = (
                "outside_envelope",
                f"chainage = {m.chainage_m:g} m: expected "
                f"[{env.chainage_m[0]:g}, {env.chainage_m[-1]:g}] m, the report "
                "chainages",
            )
        if refusal:
            self.counters[f"measurement_rejected.{refusal[0]}"] += 1
            return MatchOutcome(rejected=refusal[0], detail=refusal[1])
        record.measured.add(m.detector_id)
        p05, p50, p95 = (
            float(np.interp(m.chainage_m, env.chainage_m, env.speed_mps[i])) for i in range(3)
        )
        error = m.speed_mps - p50
        inside = p05 <= m.speed_mps <= p95
        loading = record.release.loading.label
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
        kept = self._specs.get(record.release.cut_id)
        if not cfg["update.enabled"] or kept is None:
            return None, None
        spec, seed, wind, ensemble = kept
        try:
            post, run, posterior, reason = update(
                cfg,
                record.release,
                spec,
                seed,
                m,
                float(cfg["update.detector_sigma_mps"]),
                ensemble,
            )
            if reason:
                self.counters[f"update_skipped.{reason}"] += 1
                return None, None
            envelope = envelope_of(
                record.release,
                wind,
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

    def _check_measurement(self, m: Measurement) -> tuple[str, str] | None:
        """(diagnostics key, what is wrong with which field, in its unit), or None."""
        if not _good_id(m.cut_id):
            return "bad_cut_id", f"cut_id = {_shown(m.cut_id)}: {ID_RULE}"
        if not _good_id(m.detector_id):
            return "bad_detector_id", f"detector_id = {_shown(m.detector_id)}: {ID_RULE}"
        for name, value, unit in (
            ("stamp", m.stamp_s, "s since the epoch"),
            ("chainage", m.chainage_m, "m"),
            ("speed", m.speed_mps, "m/s"),
        ):
            if not math.isfinite(value):
                return "non_finite", f"{name} = {value} {unit}: expected a finite number"
        if not 0 <= m.speed_mps <= MAX_SPEED_MPS:
            return "bad_speed", (
                f"speed = {m.speed_mps:g} m/s: expected [0, {MAX_SPEED_MPS:g}] m/s"
            )
        length = self._config.profile.length_m
        if not 0 < m.chainage_m <= length:
            return "bad_chainage", (
                f"chainage = {m.chainage_m:g} m: expected (0, {length:g}] m from the release point"
            )
        return None

    # -- diagnostics -----------------------------------------------------------------------
    def diagnostics(self, now_s: float) -> list[DiagnosticReport]:
        """Wind, release, calibration and validation statuses at ``now_s`` [s since epoch]."""
        cfg = self._config
        counts = {k: str(v) for k, v in sorted(self.counters.items())}
        wind = self.wind.estimate(now_s)
        wind_level = "OK" if wind.status is WindStatus.OK else "WARN"
        wind_values = {
            "status": wind.status.value,
            "along_track_mps": f"{wind.mean_mps:.2f}",
            "sigma_mps": f"{wind.sigma_mps:.2f}",
            "samples": str(wind.samples),
            "age_s": f"{wind.age_s:.1f}",
        }
        wind_values.update({k: v for k, v in counts.items() if k.startswith("wind_")})
        horizon = float(cfg["release.stale_after_s"])
        silent_since = max(self._last_release_s, self._start_s)
        level, message = "OK", "predicting"
        if now_s - silent_since > horizon:
            level, message = "STALE", f"no release for {now_s - silent_since:.0f} s"
        if now_s - self._last_gap_s <= horizon:
            level, message = "WARN", "gap in release sequence"
        if self._last_failure and now_s - self._last_failure[0] <= horizon:
            level, message = "ERROR", f"no envelope for {self._last_failure[1]}"
        release_values = {k: v for k, v in counts.items() if not k.startswith("wind_")}
        metrics = {}
        for (loading, season), m in sorted(self.metrics.items()):
            prefix = f"{season}.{loading}"
            metrics.update(
                {
                    f"{prefix}.n": str(m.count),
                    f"{prefix}.bias_mps": f"{m.bias_mps:.4f}",
                    f"{prefix}.mae_mps": f"{m.mae_mps:.4f}",
                    f"{prefix}.rmse_mps": f"{m.rmse_mps:.4f}",
                    f"{prefix}.coverage_p05_p95": f"{m.coverage:.3f}",
                }
            )
        active = cfg.active
        return [
            DiagnosticReport("wind", wind_level, f"wind {wind.status.value}", wind_values),
            DiagnosticReport("releases", level, message, release_values),
            DiagnosticReport(
                "calibration",
                "OK",
                f"season {active.season}",
                {"season": active.season, "calibration_id": active.calibration_id},
            ),
            DiagnosticReport("validation", "OK", f"{len(self.metrics)} classes scored", metrics),
        ]


def envelope_of(
    release: Release,
    wind: WindEstimate,
    inputs: SampleSet,
    run: EnsembleRun,
    gap_s: float,
    cfg: PredictorConfig,
    extra: Status = Status.OK,
) -> Envelope:
    """Percentiles, decisions and flags of one cut's ensemble ``run`` of ``inputs``."""
    dec = cfg.decision
    summary = summarise(cfg.profile, run, None, PERCENTILES, 0)
    speed = np.where(run.arrived, run.speed_mps, 0.0)
    overspeed = float(np.mean(speed[:, dec.coupling_index] > dec.max_coupling_speed_mps))
    entry = speed[:, dec.retarder_indices[0]]
    excess = np.maximum(entry**2 - dec.retarder_exit_speeds_mps[0] ** 2, 0.0)
    demand = percentiles(
        (0.5 * inputs.mass_kg * (1.0 + inputs.kappa) * excess)[:, None], (50.0, 95.0)
    )
    return Envelope(
        cut_id=release.cut_id,
        stamp_s=release.stamp_s,
        chainage_name=cfg.profile.chainage_names,
        chainage_m=cfg.profile.chainage_m,
        speed_mps=summary.speed_mps,
        time_s=summary.time_s,
        energy_j=summary.energy_j,
        arrival_probability=summary.arrival_probability,
        wind_along_track_mps=wind.mean_mps,
        coupling_speed_limit_mps=dec.max_coupling_speed_mps,
        coupling_overspeed_probability=overspeed,
        retarder_energy_p50_j=float(demand[0, 0]),
        retarder_energy_p95_j=float(demand[1, 0]),
        catch_up_gap_p05_s=gap_s,
        season=cfg.active.season,
        calibration_id=cfg.active.calibration_id,
        samples=int(run.speed_mps.shape[0]),
        status=extra | _status(release, wind, summary.arrival_probability, overspeed, gap_s, cfg),
    )


ID_RULE = f"expected 1-{MAX_CUT_ID_LENGTH} printable characters, not all blank"


def _shown(text: object) -> str:
    """A received id for a log line: quoted, and cut short when huge."""
    shown = repr(text)
    return shown if len(shown) <= 80 else f"{shown[:60]}... ({len(str(text))} characters)"


def _good_id(text: object) -> bool:
    """A cut or detector id: a printable, non-blank string of at most MAX_CUT_ID_LENGTH."""
    return (
        isinstance(text, str)
        and bool(text.strip())
        and len(text) <= MAX_CUT_ID_LENGTH
        and text.isprintable()
    )


def _measured(value: float, sigma: float, lower: float) -> Distribution:
    """A measured value with a normal sensor error, truncated at 5 sigma and at ``lower``."""
    if sigma <= 0:
        return Fixed(value)
    return TruncatedNormal(value, sigma, max(value - 5 * sigma, lower), value + 5 * sigma)


def _status(
    release: Release,
    wind: WindEstimate,
    arrival: np.ndarray,
    overspeed: float,
    gap: float,
    cfg: PredictorConfig,
) -> Status:
    dec = cfg.decision
    status = Status.OK
    if wind.status is WindStatus.STALE:
        status |= Status.WIND_STALE
    if wind.status is WindStatus.MISSING:
        status |= Status.WIND_MISSING
    if release.loading is Loading.UNKNOWN:
        status |= Status.LOADING_UNKNOWN_PRIOR
    if not (math.isnan(release.frontal_area_m2) and math.isnan(release.drag_coefficient)):
        status |= Status.OVERRIDE_APPLIED
    if overspeed > dec.max_overspeed_probability:
        status |= Status.OVERSPEED_RISK
    if 1.0 - arrival[dec.coupling_index] > dec.max_stall_probability:
        status |= Status.STALL_RISK
    if arrival[dec.coupling_index] < dec.min_arrival_probability:
        status |= Status.LOW_ARRIVAL_PROBABILITY
    if math.isfinite(gap) and gap < dec.min_headway_s:
        status |= Status.CATCH_UP_RISK
    return status
