"""The online rollability update: a measured speed refines one cut's prediction.

The cut's prior ensemble is its posterior after its previous reading (the service keeps
it, so that every reading of the cut counts and the retarders it passed braked to the
advice they were given), or before the first reading its release-time ensemble; at a
detector that is no report point of the plan, the release-time ensemble is drawn again
(same inputs, same seed) with the detector's chainage as an extra report point, and that
reading alone counts.  Each sample is weighted by
the likelihood of the measured speed given its predicted speed there: normal,
with the detector's error ``detector_sigma_mps`` and the model's own error at the
detector ``model_sigma_mps`` (what no sample represents) added in quadrature.
This is a Bayesian update of every uncertain input, the resistance f_eq of the
cut's loading-class prior first among them.  A reading far in the tail of the
ensemble (a cut the model does not describe, or a retarder that braked otherwise
than planned) would put all the weight on one or two samples and claim a certainty
nobody has: the likelihood is then tempered (its error widened, the widening kept
in ``Posterior.likelihood_sigma_mps``) until the weights keep at least
``MIN_EFFECTIVE_SHARE`` of the samples' worth, and never fewer than
``MIN_EFFECTIVE_SAMPLES``.  The posterior keeps what the measurement leaves
uncertain downstream:

- the wind over the rest of the route: each posterior sample's wind process goes
  on from its state at the detector (the same Ornstein-Uhlenbeck process);
- the speed at the detector: each sample starts from its own predicted speed there
  corrected by the measurement, a normal combination of the two with their errors
  (so the detector's error stays in the state, and the model's too);
- the part of f_eq the measurement cannot pin down: resampling duplicates samples,
  so each resampled f_eq is jittered by a shrunk kernel that keeps the posterior's
  mean and variance (Liu and West 2001; share ``resistance_jitter``).

The posterior samples are rolled on from the detector at the measured time since
release (or, if that time is implausible for the cut, the posterior's own arrival
times).  Chainages up to the detector carry the posterior of the release-time run,
its times stretched per sample to the measured time at the detector; those beyond
it, the restarted run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.dynamics import EnsembleRun, integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.profile import Chainage, Profile
from hump_predictor.service.events import Measurement, Release
from hump_predictor.service.routing import CutPlan
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate
from hump_predictor.uncertainty.wind_process import WindProcess

DETECTOR = "__detector__"
MAX_ELAPSED_S = 3600.0
MIN_EFFECTIVE_SHARE = 0.02
"""Smallest Kish effective sample size of the update's weights, as a share of the samples [-]:
below it the likelihood is tempered (see the module docstring)."""
MIN_EFFECTIVE_SAMPLES = 20.0
"""... and never fewer effective samples than this [-] (capped at the ensemble's size)."""


@dataclass(frozen=True)
class Posterior:
    """What the measurement taught about the cut.

    Attributes
    ----------
    resistance_mean_permille, resistance_std_permille : float
        Posterior mean and standard deviation of the cut's f_eq [permille].
    prior_mean_permille, prior_std_permille : float
        The same before the measurement [permille].
    effective_samples : float
        Kish effective sample size of the weights [-].
    likelihood_sigma_mps : float
        Standard deviation of the likelihood the weights used [m/s]: the detector's and the
        model's error in quadrature, widened by the tempering when the reading lay in the
        ensemble's far tail (NaN when not recorded).
    """

    resistance_mean_permille: float
    resistance_std_permille: float
    prior_mean_permille: float
    prior_std_permille: float
    effective_samples: float
    likelihood_sigma_mps: float = math.nan


def with_detector(profile: Profile, chainage_m: float) -> tuple[Profile, int]:
    """``profile`` with a report point at ``chainage_m`` [m]; returns it and its index."""
    points = list(profile.chainages)
    for i, point in enumerate(points):
        if math.isclose(point.chainage_m, chainage_m, abs_tol=1e-9):
            return profile, i
    index = int(np.searchsorted(profile.chainage_m, chainage_m))
    points.insert(index, Chainage(DETECTOR, float(chainage_m)))
    return Profile(profile.sections, tuple(points)), index


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Indices drawn in proportion to ``weights`` (summing to 1), low-variance scheme."""
    n = weights.size
    positions = (rng.random() + np.arange(n)) / n
    return np.minimum(np.searchsorted(np.cumsum(weights), positions), n - 1)


def update(
    cfg: PredictorConfig,
    plan: CutPlan,
    release: Release,
    spec: EnsembleSpec,
    seed: tuple[int, int],
    measurement: Measurement,
    detector_sigma_mps: float,
    release_run: tuple[SampleSet, EnsembleRun] | None = None,
    wind_process: WindProcess | None = None,
    until_chainage_m: float | None = None,
) -> tuple[SampleSet | None, EnsembleRun | None, Posterior | None, str | None]:
    """The posterior ensemble of one cut after one measured speed.

    Parameters
    ----------
    cfg : PredictorConfig
        The configuration the cut was predicted with.
    plan : CutPlan
        The cut's route, coupling point and retarder caps.
    release : Release
    spec, seed : EnsembleSpec, tuple of int
        The release-time ensemble's inputs and seed.
    measurement : Measurement
        Speed [m/s] at a chainage [m] before the last report chainage.
    detector_sigma_mps : float
        Standard deviation of the detector's speed error [m/s], > 0.
    release_run : (SampleSet, EnsembleRun), optional
        The prior ensemble (the release-time one, or the posterior of the cut's previous
        reading); used when the detector stands at a report chainage (the release-time
        ensemble is drawn again otherwise).
    wind_process : WindProcess, optional
        The wind's fluctuation the release-time ensemble was run with; the onward run
        continues it.  None: a constant wind per sample.
    until_chainage_m : float, optional
        The onward run stops at the first report chainage at or beyond this [m] (the
        caller runs on from there itself: the re-advice from the next retarder); the later
        columns are NaN.  None: to the last report chainage.

    Returns
    -------
    SampleSet or None
        The posterior samples (resampled inputs).
    EnsembleRun or None
        Their states at ``plan.profile``'s chainages.
    Posterior or None
    str or None
        Why no update was made: ``nothing_ahead``, ``no_sample_reaches``.
    """
    profile = plan.profile
    c = measurement.chainage_m
    if c >= profile.chainage_m[-1]:
        return None, None, None, "nothing_ahead"
    aug, det = with_detector(profile, c)
    inserted = aug is not profile
    caps = {(i + 1 if inserted and i >= det else i): v for i, v in plan.speed_caps_mps.items()}
    n = cfg.ensemble.samples
    step = cfg.ensemble.step_m
    gravity = cfg.physics.gravity_mps2
    if release_run is not None and not inserted:
        inputs, run = release_run
        n = inputs.size
    else:
        inputs, run = simulate(
            aug,
            spec,
            n,
            seed,
            step_m=step,
            speed_caps_mps=caps,
            gravity_mps2=gravity,
            wind_process=wind_process,
        )
    v_det = run.speed_mps[:, det]
    reached = np.isfinite(v_det)
    if not reached.any():
        return None, None, None, "no_sample_reaches"
    sigma_l = math.hypot(detector_sigma_mps, cfg.update.model_sigma_mps)
    residual = np.where(reached, v_det - measurement.speed_mps, np.inf)
    floor = min(max(MIN_EFFECTIVE_SHARE * n, MIN_EFFECTIVE_SAMPLES), float(reached.sum()))
    weights, tempering = tempered_weights(residual / sigma_l, floor)
    sigma_l /= math.sqrt(tempering)
    # what the likelihood's error holds beyond the detector's own: the model's error
    model_sigma = math.sqrt(max(sigma_l**2 - detector_sigma_mps**2, 0.0))
    f = inputs.resistance_permille
    post_mean = float(weights @ f)
    posterior = Posterior(
        resistance_mean_permille=post_mean,
        resistance_std_permille=math.sqrt(max(float(weights @ (f - post_mean) ** 2), 0.0)),
        prior_mean_permille=float(f.mean()),
        prior_std_permille=float(f.std()),
        effective_samples=float(1.0 / np.sum(weights**2)),
        likelihood_sigma_mps=sigma_l,
    )
    rng = np.random.default_rng([*seed, 2, round(c * 1000)])
    picked = systematic_resample(weights, rng)
    post = jittered(inputs.take(picked), posterior, cfg.update.resistance_jitter, rng)
    start_speed = np.maximum(
        corrected(v_det[picked], measurement.speed_mps, detector_sigma_mps, model_sigma, rng),
        1e-3,
    )
    # the detector's clock, unless it is implausible for this cut (a clock offset, or a
    # replay at a changed rate): then the posterior's own arrival times
    elapsed = measurement.stamp_s - release.stamp_s
    predicted = run.time_s[picked, det]
    plausible = 0.5 * np.min(predicted) <= elapsed <= 2.0 * np.max(predicted)
    measured_clock = plausible and elapsed < MAX_ELAPSED_S
    start_time = elapsed if measured_clock else predicted
    path = None
    if wind_process is not None and not wind_process.constant and run.wind_mps is not None:
        start_wind = run.wind_mps[picked, det]  # the state each process goes on from
        path = wind_process.path(
            np.asarray(post.wind_mps, dtype=float), rng, np.nan_to_num(start_wind)
        )
    reach = profile  # as far as the onward run goes
    if until_chainage_m is not None and until_chainage_m < profile.chainage_m[-1]:
        last = int(np.searchsorted(profile.chainage_m, until_chainage_m))
        if profile.chainage_m[last] > c:  # something to integrate up to it
            reach = Profile(profile.sections, profile.chainages[: last + 1])
    onward = integrate_distance(
        reach,
        replace(post, release_speed_mps=start_speed),
        gravity_mps2=gravity,
        step_m=step,
        start_chainage_m=c,
        start_time_s=start_time,
        speed_caps_mps=plan.speed_caps_mps,
        wind_path=path,
    )
    if reach is not profile:  # the columns beyond, not integrated: NaN
        onward = _padded(onward, profile)
    keep = [j for j, name in enumerate(aug.chainage_names) if not (inserted and j == det)]
    behind = profile.chainage_m <= c
    old = run.speed_mps[picked][:, keep]
    old_t = run.time_s[picked][:, keep]
    if measured_clock:
        # each sample passed the chainages behind the detector in the measured time: its own
        # times there are stretched to it, so that they still increase into the onward run
        old_t = old_t * (elapsed / predicted)[:, None]
    speed = np.where(behind, old, onward.speed_mps)
    times = np.where(behind, old_t, onward.time_s)
    winds = None
    if run.wind_mps is not None and onward.wind_mps is not None:
        winds = np.where(behind, run.wind_mps[picked][:, keep], onward.wind_mps)
    merged = EnsembleRun(
        chainage_m=profile.chainage_m,
        speed_mps=speed,
        time_s=times,
        arrived=np.isfinite(speed),
        stop_chainage_m=onward.stop_chainage_m,
        mass_kg=np.asarray(post.mass_kg, dtype=float),
        wind_mps=winds,
    )
    return post, merged, posterior, None


def _padded(run: EnsembleRun, profile: Profile) -> EnsembleRun:
    """``run`` over the first report chainages of ``profile``, with NaN (not arrived) at the
    rest."""
    extra = profile.chainage_m.size - run.chainage_m.size

    def pad(values: FloatArray) -> FloatArray:
        return np.hstack((values, np.full((values.shape[0], extra), np.nan)))

    return replace(
        run,
        chainage_m=profile.chainage_m,
        speed_mps=pad(run.speed_mps),
        time_s=pad(run.time_s),
        arrived=np.hstack((run.arrived, np.zeros((run.arrived.shape[0], extra), dtype=bool))),
        wind_mps=None if run.wind_mps is None else pad(run.wind_mps),
    )


def tempered_weights(z: FloatArray, min_effective: float) -> tuple[FloatArray, float]:
    """Normalised weights ``exp(-beta z^2 / 2)`` and the tempering ``beta`` in (0, 1].

    ``beta`` is 1 when the weights' Kish effective sample size ``1 / sum(w^2)`` is at least
    ``min_effective`` [-]; otherwise the largest ``beta`` that keeps it there (bisection:
    the size falls as ``beta`` grows), which is the likelihood's error widened by
    ``1 / sqrt(beta)``.

    Parameters
    ----------
    z : ndarray, shape (n,)
        Standardised residuals of the samples [-]; +inf for a sample with no prediction
        (weight 0).  At least one finite.
    min_effective : float
        Smallest effective sample size [-], at most the number of finite ``z``.
    """
    finite = np.isfinite(z)
    sq = np.where(finite, np.square(np.where(finite, z, 0.0)), 0.0)
    sq -= sq[finite].min()  # the best sample has log-weight 0: no underflow

    def weights(beta: float) -> tuple[FloatArray, float]:
        w = np.where(finite, np.exp(-0.5 * beta * sq), 0.0)
        w /= w.sum()
        return w, float(1.0 / np.sum(w**2))

    w, ess = weights(1.0)
    if ess >= min_effective:
        return w, 1.0
    low, high = 0.0, 1.0  # ess(low) >= min_effective > ess(high)
    for _ in range(40):
        mid = 0.5 * (low + high)
        if weights(mid)[1] >= min_effective:
            low = mid
        else:
            high = mid
    beta = max(low, 1e-12)
    return weights(beta)[0], beta


def corrected(
    predicted_mps: np.ndarray,
    measured_mps: float,
    detector_sigma_mps: float,
    model_sigma_mps: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Each sample's speed at the detector after the measurement [m/s], shape (n,).

    The sample's predicted speed (error ``model_sigma_mps`` [m/s]) and the reading (error
    ``detector_sigma_mps`` [m/s]) combined as two normal measurements of one speed, plus a
    draw of the combination's error: with no model error the sample keeps its own speed
    (the posterior draws are already consistent with the reading).
    """
    if model_sigma_mps <= 0:
        return predicted_mps.copy()
    w_model, w_reading = 1.0 / model_sigma_mps**2, 1.0 / detector_sigma_mps**2
    mean = (w_model * predicted_mps + w_reading * measured_mps) / (w_model + w_reading)
    return mean + rng.standard_normal(predicted_mps.shape) / math.sqrt(w_model + w_reading)


def jittered(
    samples: SampleSet, posterior: Posterior, share: float, rng: np.random.Generator
) -> SampleSet:
    """Resampled ``samples`` with each f_eq moved by a shrunk kernel (Liu and West 2001).

    ``f' = a f + (1 - a) mean + share * std * z`` with ``a = sqrt(1 - share^2)``: the
    posterior's mean and variance stay as they are, and duplicated samples part.  ``share``
    [-] in [0, 1); f_eq stays >= 0.
    """
    if share <= 0:
        return samples
    a = math.sqrt(1.0 - share**2)
    f = np.asarray(samples.resistance_permille, dtype=float)
    moved = (
        a * f
        + (1.0 - a) * posterior.resistance_mean_permille
        + share * posterior.resistance_std_permille * rng.standard_normal(f.shape)
    )
    return replace(samples, resistance_permille=np.maximum(moved, 0.0))
