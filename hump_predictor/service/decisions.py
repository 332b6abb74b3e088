"""Decisions on one cut's ensemble: the published percentiles, the risks and their flags.

:func:`envelope_of` turns an ensemble run over a cut's route into the :class:`Envelope` the
node publishes; :func:`status_of` sets the status bits from the probabilities, the track
fill and the configured limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.dynamics import EnsembleRun
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.envelope import Envelope, RetarderAdvice, Status
from hump_predictor.service.events import Release
from hump_predictor.service.routing import CutPlan
from hump_predictor.service.track_fill import FillStatus
from hump_predictor.service.wind import WindEstimate, WindStatus
from hump_predictor.uncertainty.ensemble import summarise

PERCENTILES = (5.0, 50.0, 95.0)


@dataclass(frozen=True)
class CatchUp:
    """The catch-up check of a cut against the one released before it.

    Attributes
    ----------
    gap_p05_s : float
        P5 time gap [s]; see :func:`hump_predictor.service.routing.catch_up`.
    where : str
        The parting switch, the track (same track), or "".
    """

    gap_p05_s: float = math.nan
    where: str = ""


def envelope_of(
    release: Release,
    wind: WindEstimate,
    run: EnsembleRun,
    plan: CutPlan,
    catch_up: CatchUp,
    fill: FillStatus,
    cfg: PredictorConfig,
    advice: RetarderAdvice,
    extra: Status = Status.OK,
) -> Envelope:
    """Percentiles, decisions and flags of one cut's ensemble.

    Parameters
    ----------
    release : Release
    wind : WindEstimate
        The wind the ensemble was drawn with.
    run : EnsembleRun
        The ensemble's integration over ``plan.profile``'s report points, each retarder
        leaving the cut at its advice (with its control error).
    plan : CutPlan
        The cut's route and coupling point.
    catch_up : CatchUp
    fill : FillStatus
        How far the track's fill could be trusted when the coupling point was set.
    cfg : PredictorConfig
    advice : RetarderAdvice
        The advice of the route's retarders (:class:`~hump_predictor.service.advice.Advisor`);
        the scalar retarder energies are its first retarder's.
    extra : Status
        Bits to add (UPDATED_FROM_MEASUREMENT for an updated envelope, the advice's bits).
    """
    dec = cfg.decision
    profile = plan.profile
    summary = summarise(profile, run, None, PERCENTILES, 0)
    speed = np.where(run.arrived, run.speed_mps, 0.0)
    coupling = plan.coupling_index
    overspeed = float(np.mean(speed[:, coupling] > dec.max_coupling_speed_mps))
    first = advice.energy_p50_j.size > 0
    demand_p50 = float(advice.energy_p50_j[0]) if first else 0.0
    demand_p95 = float(advice.energy_p95_j[0]) if first else 0.0
    status = extra | status_of(
        release, wind, summary.arrival_probability[coupling], overspeed, catch_up, fill, cfg
    )
    return Envelope(
        cut_id=release.cut_id,
        stamp_s=release.stamp_s,
        chainage_name=profile.chainage_names,
        chainage_m=profile.chainage_m,
        speed_mps=summary.speed_mps,
        time_s=summary.time_s,
        energy_j=summary.energy_j,
        arrival_probability=summary.arrival_probability,
        wind_along_track_mps=wind.mean_mps,
        coupling_speed_limit_mps=dec.max_coupling_speed_mps,
        coupling_overspeed_probability=overspeed,
        retarder_energy_p50_j=demand_p50,
        retarder_energy_p95_j=demand_p95,
        catch_up_gap_p05_s=catch_up.gap_p05_s,
        season=cfg.calibration.active.season,
        calibration_id=cfg.calibration.active.calibration_id,
        samples=int(run.speed_mps.shape[0]),
        status=status,
        destination_track=plan.route.track,
        coupling_chainage_m=plan.coupling_chainage_m,
        catch_up_switch=catch_up.where,
        advice=advice,
    )


def status_of(
    release: Release,
    wind: WindEstimate,
    coupling_arrival: float,
    overspeed: float,
    catch_up: CatchUp,
    fill: FillStatus,
    cfg: PredictorConfig,
) -> Status:
    """The status bits of an envelope.

    Parameters
    ----------
    release : Release
    wind : WindEstimate
    coupling_arrival : float
        Probability of reaching the coupling point [-].
    overspeed : float
        P(coupling speed above the limit) [-].
    catch_up : CatchUp
    fill : FillStatus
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
    if 1.0 - coupling_arrival > dec.max_stall_probability:
        status |= Status.STALL_RISK
    if coupling_arrival < dec.min_arrival_probability:
        status |= Status.LOW_ARRIVAL_PROBABILITY
    if catch_up.gap_p05_s < dec.min_headway_s:  # NaN compares False: no preceding cut
        status |= Status.CATCH_UP_RISK
    if fill is FillStatus.STALE:
        status |= Status.TRACK_FILL_STALE
    if fill is FillStatus.UNKNOWN:
        status |= Status.TRACK_FILL_UNKNOWN
    return status
