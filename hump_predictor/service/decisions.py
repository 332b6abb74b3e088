"""Decisions on one cut's ensemble: the published percentiles, the risks and their flags.

:func:`envelope_of` turns an ensemble run into the :class:`Envelope` the node publishes;
:func:`catch_up_gap_p05_s` compares a cut with the one released before it; :func:`status_of`
sets the status bits from the probabilities and the configured limits.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.dynamics import EnsembleRun
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Release
from hump_predictor.service.wind import WindEstimate, WindStatus
from hump_predictor.uncertainty.ensemble import percentiles, summarise

PERCENTILES = (5.0, 50.0, 95.0)


def envelope_of(
    release: Release,
    wind: WindEstimate,
    inputs: SampleSet,
    run: EnsembleRun,
    gap_s: float,
    cfg: PredictorConfig,
    extra: Status = Status.OK,
) -> Envelope:
    """Percentiles, decisions and flags of one cut's ensemble.

    Parameters
    ----------
    release : Release
    wind : WindEstimate
        The wind the ensemble was drawn with.
    inputs : SampleSet
        The ensemble's samples (n of them).
    run : EnsembleRun
        Their integration over the report chainages.
    gap_s : float
        P5 time gap to the preceding cut at the switches [s]; NaN when there is none.
    cfg : PredictorConfig
    extra : Status
        Bits to add (UPDATED_FROM_MEASUREMENT for an updated envelope).
    """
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
        season=cfg.calibration.active.season,
        calibration_id=cfg.calibration.active.calibration_id,
        samples=int(run.speed_mps.shape[0]),
        status=extra
        | status_of(release, wind, summary.arrival_probability, overspeed, gap_s, cfg),
    )


def catch_up_gap_p05_s(
    stamp_s: float,
    switch_times_s: NDArray[np.float64],
    previous: tuple[float, NDArray[np.float64]] | None,
    seed: tuple[int, int],
) -> float:
    """Smallest P5 time gap to the preceding cut over the switch chainages [s].

    Parameters
    ----------
    stamp_s : float
        Release time of this cut [s since the epoch].
    switch_times_s : ndarray, shape (n, k)
        Travel time of each sample from the release to each switch [s].
    previous : (float, ndarray of shape (m, k)) or None
        Release time [s since the epoch] and switch times [s] of the cut released before.
    seed : (int, int)
        This cut's ensemble seed; the pairing of samples is drawn from it.

    Returns
    -------
    float
        NaN when there is no preceding cut or no switch.
    """
    if previous is None or switch_times_s.shape[1] == 0:
        return math.nan
    prev_stamp_s, prev_times_s = previous
    # independent cuts: pair samples at random
    order = np.random.default_rng([*seed, 1]).permutation(prev_times_s.shape[0])
    count = min(prev_times_s.shape[0], switch_times_s.shape[0])
    gaps = (stamp_s - prev_stamp_s) + switch_times_s[:count] - prev_times_s[order[:count]]
    p05 = percentiles(gaps, (5.0,))[0]
    return float(np.nanmin(p05)) if np.isfinite(p05).any() else math.nan


def status_of(
    release: Release,
    wind: WindEstimate,
    arrival: NDArray[np.float64],
    overspeed: float,
    gap_s: float,
    cfg: PredictorConfig,
) -> Status:
    """The status bits of an envelope.

    Parameters
    ----------
    release : Release
    wind : WindEstimate
    arrival : ndarray, shape (k,)
        Probability of arriving at each report chainage [-].
    overspeed : float
        P(coupling speed above the limit) [-].
    gap_s : float
        P5 time gap to the preceding cut [s]; NaN when there is none.
    cfg : PredictorConfig
    """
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
    if math.isfinite(gap_s) and gap_s < dec.min_headway_s:
        status |= Status.CATCH_UP_RISK
    return status
