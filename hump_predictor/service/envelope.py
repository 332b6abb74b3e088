"""The prediction for one cut, its status flags, and the guard every envelope passes.

Status bits equal the SpeedEnvelope.msg constants (a test checks it).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from hump_predictor.physics.inputs import MAX_SPEED_MPS


class Status(enum.IntFlag):
    """Bit flags of an envelope; values equal SpeedEnvelope.msg."""

    OK = 0
    WIND_STALE = 1
    WIND_MISSING = 2
    UPDATED_FROM_MEASUREMENT = 4
    CATCH_UP_RISK = 8
    OVERSPEED_RISK = 16
    STALL_RISK = 32
    LOW_ARRIVAL_PROBABILITY = 64
    LOADING_UNKNOWN_PRIOR = 128
    OVERRIDE_APPLIED = 256
    TRACK_FILL_STALE = 512
    TRACK_FILL_UNKNOWN = 1024
    NO_FEASIBLE_EXIT_SPEED = 2048
    RETARDER_CANNOT_REACH = 4096


def _no_retarders() -> np.ndarray:
    return np.zeros(0)


@dataclass(frozen=True)
class RetarderAdvice:
    """The exit-speed advice of the retarders on a cut's route, one entry each, in route order.

    Attributes
    ----------
    name : tuple of str
        Retarder names.
    chainage_m : ndarray, shape (r,)
        Retarder exit chainages [m].
    advice_mps : ndarray, shape (r,)
        Advised exit speed [m/s].
    low_mps, high_mps : ndarray, shape (r,)
        The feasible exit-speed window [m/s]; NaN at both ends where it is empty.
    energy_p50_j, energy_p95_j : ndarray, shape (r,)
        Energy the retarder removes at its advice, P50 and P95 [J].
    """

    name: tuple[str, ...] = ()
    chainage_m: np.ndarray = field(default_factory=_no_retarders)
    advice_mps: np.ndarray = field(default_factory=_no_retarders)
    low_mps: np.ndarray = field(default_factory=_no_retarders)
    high_mps: np.ndarray = field(default_factory=_no_retarders)
    energy_p50_j: np.ndarray = field(default_factory=_no_retarders)
    energy_p95_j: np.ndarray = field(default_factory=_no_retarders)


@dataclass(frozen=True)
class Envelope:
    """Percentile envelope of one cut at the report chainages of its route.

    Attributes
    ----------
    cut_id : str
    stamp_s : float
        The cut's release time [s since epoch].
    chainage_name : tuple of str
    chainage_m : ndarray, shape (k,)
        [m from the release point].
    speed_mps, time_s, energy_j : ndarray, shape (3, k)
        P5, P50 and P95 of speed [m/s], time after release [s] and translational
        kinetic energy [J].  Every percentile is over the whole ensemble: a time percentile
        p is NaN where fewer than p % of the samples arrive.
    arrival_probability : ndarray, shape (k,)
        [-].
    wind_along_track_mps : float
        Mean track wind used [m/s], positive = tailwind.
    coupling_speed_limit_mps, coupling_overspeed_probability : float
        [m/s], [-].
    retarder_energy_p50_j, retarder_energy_p95_j : float
        Energy the retarder must remove to reach its target exit speed, rotating
        share included [J].
    catch_up_gap_p05_s : float
        P5 of the time gap to the preceding cut at ``catch_up_switch`` [s]: at a parting
        switch, this cut's arrival less the preceding cut's clearing of it and the switch
        throw time; on the same track, this cut's arrival at its coupling point less the
        preceding cut's.  NaN when there is no preceding cut (or this cut does not get
        there); -inf when the preceding cut may stop before it clears the way (more than
        5 % of the sample pairs).
    season, calibration_id : str
    samples : int
    status : Status
    destination_track : str
        The classification track of the route.
    coupling_chainage_m : float
        This cut's coupling point [m from the release point], from the track's fill.
    catch_up_switch : str
        The parting switch the gap was checked at, the track name when both cuts go to the
        same track, or empty without a preceding cut.
    advice : RetarderAdvice
        The exit-speed advice of the route's retarders (empty when none is computed).
    """

    cut_id: str
    stamp_s: float
    chainage_name: tuple[str, ...]
    chainage_m: np.ndarray
    speed_mps: np.ndarray
    time_s: np.ndarray
    energy_j: np.ndarray
    arrival_probability: np.ndarray
    wind_along_track_mps: float
    coupling_speed_limit_mps: float
    coupling_overspeed_probability: float
    retarder_energy_p50_j: float
    retarder_energy_p95_j: float
    catch_up_gap_p05_s: float
    season: str
    calibration_id: str
    samples: int
    status: Status
    destination_track: str = ""
    coupling_chainage_m: float = math.nan
    catch_up_switch: str = ""
    advice: RetarderAdvice = field(default_factory=RetarderAdvice)


def guard(envelope: Envelope, max_speed_mps: float = MAX_SPEED_MPS) -> list[str]:
    """Problems that forbid publishing ``envelope`` as valid; empty when it is sound.

    Checks: finite values, P5 <= P50 <= P95, speeds within [0, ``max_speed_mps``],
    probabilities within [0, 1], and times as :func:`_time_problems` states them.
    """
    problems = []
    arrive = envelope.arrival_probability
    if not (np.all(np.isfinite(arrive)) and np.all((arrive >= 0) & (arrive <= 1))):
        problems.append("arrival_probability outside [0, 1]")
    for name, values in (("speed", envelope.speed_mps), ("energy", envelope.energy_j)):
        if not np.all(np.isfinite(values)):
            problems.append(f"{name} not finite")
        elif np.any(np.diff(values, axis=0) < 0):
            problems.append(f"{name} percentiles not ordered")
    speed = envelope.speed_mps
    if np.all(np.isfinite(speed)) and (np.any(speed < 0) or np.any(speed > max_speed_mps)):
        problems.append(f"speed outside [0, {max_speed_mps:g}] m/s")
    problems.extend(_time_problems(envelope.time_s, arrive))
    for name in (
        "wind_along_track_mps",
        "coupling_speed_limit_mps",
        "retarder_energy_p50_j",
        "retarder_energy_p95_j",
    ):
        if not np.isfinite(getattr(envelope, name)):
            problems.append(f"{name} not finite")
    p = envelope.coupling_overspeed_probability
    if not (np.isfinite(p) and 0 <= p <= 1):
        problems.append("coupling_overspeed_probability outside [0, 1]")
    gap = envelope.catch_up_gap_p05_s
    if np.isposinf(gap):  # -inf is meaningful: the preceding cut may block the way
        problems.append("catch_up_gap_p05_s +infinite")
    return problems


def _time_problems(times: np.ndarray, arrive: np.ndarray) -> list[str]:
    """Problems of the time percentiles, shape (3, k), under the arrival rule.

    The time percentile p is the time by which p % of the ensemble has passed a chainage
    (:func:`~hump_predictor.uncertainty.ensemble.summarise`): NaN where fewer than p % get
    there.  So a time is finite where every sample arrives and NaN where none does; once
    NaN along the route or up the percentiles it stays NaN; the finite times are
    non-negative, ordered P5 <= P50 <= P95, and increase along the route.
    """
    if np.any(np.isinf(times)):
        return ["time infinite"]
    finite = np.isfinite(times)
    if not finite[:, arrive >= 1.0].all() or finite[:, arrive <= 0.0].any():
        return ["time not finite where every sample arrives (or finite where none does)"]
    if np.any(finite[:, 1:] & ~finite[:, :-1]) or np.any(finite[1:] & ~finite[:-1]):
        return ["time reached by a share of the ensemble after a smaller share missed it"]
    with np.errstate(invalid="ignore"):  # NaN compares False: only finite pairs count
        if np.any(times[1:] - times[:-1] < 0):
            return ["time percentiles not ordered"]
        if np.any(np.diff(times, axis=1) <= 0) or np.any(times < 0):
            return ["time not increasing along the chainages"]
    return []
