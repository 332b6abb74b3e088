"""The online rollability update: a measured speed refines one cut's prediction.

The cut's release-time ensemble is drawn again (same inputs, same seed), with
the detector's chainage as an extra report point.  Each sample is weighted by
the likelihood of the measured speed given its predicted speed there, with a
normal detector error of ``detector_sigma_mps``: a Bayesian update of every
uncertain input, the resistance f_eq of the cut's loading-class prior first
among them.  The posterior samples (resampled by weight) are then rolled on
from the detector, starting at the measured speed (with its error) and the
measured time since release (or, if that time is implausible for the cut, the
posterior's own arrival times).  Chainages up to the detector carry the
posterior of the release-time run, its times stretched per sample to the measured time
at the detector; those beyond it, the restarted run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.dynamics import EnsembleRun, integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.profile import Chainage, Profile
from hump_predictor.service.events import Measurement, Release
from hump_predictor.service.routing import CutPlan
from hump_predictor.uncertainty.ensemble import EnsembleSpec, simulate

DETECTOR = "__detector__"
MAX_ELAPSED_S = 3600.0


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
    """

    resistance_mean_permille: float
    resistance_std_permille: float
    prior_mean_permille: float
    prior_std_permille: float
    effective_samples: float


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
        The release-time ensemble itself; reused when the detector stands at a
        report chainage (it is drawn again otherwise).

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
            aug, spec, n, seed, step_m=step, speed_caps_mps=caps, gravity_mps2=gravity
        )
    v_det = run.speed_mps[:, det]
    reached = np.isfinite(v_det)
    if not reached.any():
        return None, None, None, "no_sample_reaches"
    log_w = np.where(
        reached, -0.5 * ((v_det - measurement.speed_mps) / detector_sigma_mps) ** 2, -np.inf
    )
    weights = np.exp(log_w - log_w.max())
    weights /= weights.sum()
    f = inputs.resistance_permille
    post_mean = float(weights @ f)
    posterior = Posterior(
        resistance_mean_permille=post_mean,
        resistance_std_permille=float(np.sqrt(max(weights @ (f - post_mean) ** 2, 0.0))),
        prior_mean_permille=float(f.mean()),
        prior_std_permille=float(f.std()),
        effective_samples=float(1.0 / np.sum(weights**2)),
    )
    rng = np.random.default_rng([*seed, 2, round(c * 1000)])
    picked = systematic_resample(weights, rng)
    post = inputs.take(picked)
    start_speed = np.maximum(
        measurement.speed_mps + detector_sigma_mps * rng.standard_normal(n), 1e-3
    )
    # the detector's clock, unless it is implausible for this cut (a clock offset, or a
    # replay at a changed rate): then the posterior's own arrival times
    elapsed = measurement.stamp_s - release.stamp_s
    predicted = run.time_s[picked, det]
    plausible = 0.5 * np.min(predicted) <= elapsed <= 2.0 * np.max(predicted)
    measured_clock = plausible and elapsed < MAX_ELAPSED_S
    start_time = elapsed if measured_clock else predicted
    onward = integrate_distance(
        profile,
        replace(post, release_speed_mps=start_speed),
        gravity_mps2=gravity,
        step_m=step,
        start_chainage_m=c,
        start_time_s=start_time,
        speed_caps_mps=plan.speed_caps_mps,
    )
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
    merged = EnsembleRun(
        chainage_m=profile.chainage_m,
        speed_mps=speed,
        time_s=times,
        arrived=np.isfinite(speed),
        stop_chainage_m=onward.stop_chainage_m,
        mass_kg=np.asarray(post.mass_kg, dtype=float),
    )
    return post, merged, posterior, None
