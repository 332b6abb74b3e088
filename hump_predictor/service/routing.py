"""Routing: where one cut goes, what its ensemble is integrated over, and the catch-up check.

A cut's :class:`CutPlan` is its route to its destination track, with the coupling point
that the track's fill gives it.  The ensemble runs over the plan's profile only, with each
retarder capping the speed at its braking position's exit speed.

Two successive cuts can only meet where their routes part: the switch between them must be
thrown after the first cut has cleared it and before the second arrives.  Cuts that go to
the same track are checked for the order of coupling instead (:func:`catch_up`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hump_predictor.physics.profile import Profile
from hump_predictor.physics.yard import BrakingPosition, Route, Yard
from hump_predictor.uncertainty.ensemble import percentiles

# Below this speed at a switch [m/s] a cut is taken to have stopped on it: it never clears.
MIN_CLEARING_SPEED_MPS = 0.05


@dataclass(frozen=True)
class CutPlan:
    """The route of one cut and what its ensemble is integrated over.

    Attributes
    ----------
    route : Route
    coupling_chainage_m : float
        Where the cut is expected to couple [m from the release point].
    profile : Profile
        The route's pieces with its report points, ``coupling_point`` last.
    speed_caps_mps : dict of int to float
        Exit speed of the retarder at each report index [m/s].
    """

    route: Route
    coupling_chainage_m: float
    profile: Profile
    speed_caps_mps: dict[int, float]

    @property
    def coupling_index(self) -> int:
        """Report index of the coupling point (the last one)."""
        return len(self.profile.chainages) - 1

    def index(self, name: str) -> int:
        """Report index of the point ``name`` (ValueError if it is not on the route)."""
        return self.profile.chainage_names.index(name)


def plan_cut(
    route: Route,
    free_length_m: float,
    margin_m: float,
    exit_speeds_mps: dict[BrakingPosition, float],
) -> CutPlan:
    """The plan of a cut to ``route``'s track.

    Parameters
    ----------
    route : Route
    free_length_m : float
        Free length the cut will find on its track [m]: the track's estimate less the cuts
        still on their way there.
    margin_m : float
        Safety margin short of the last standing wagon [m].
    exit_speeds_mps : dict of BrakingPosition to float
        Exit speed of the retarders at each braking position [m/s].
    """
    coupling = route.coupling_chainage_m(free_length_m, margin_m)
    profile = route.profile(coupling)
    caps = {}
    for retarder in route.retarders:
        assert retarder.position is not None  # a retarder always has one (yard validation)
        caps[profile.chainage_names.index(retarder.name)] = exit_speeds_mps[retarder.position]
    return CutPlan(route, coupling, profile, caps)


@dataclass(frozen=True)
class Passage:
    """How one released cut passes its route's report points, sample by sample.

    Attributes
    ----------
    stamp_s : float
        Release time [s since the epoch].
    plan : CutPlan
    time_s : ndarray, shape (n, k)
        Time after release at each report point [s]; NaN where the sample does not arrive.
    speed_mps : ndarray, shape (n, k)
        Speed there [m/s]; NaN where it does not arrive.
    length_m : float
        The cut's length [m].
    """

    stamp_s: float
    plan: CutPlan
    time_s: NDArray[np.float64]
    speed_mps: NDArray[np.float64]
    length_m: float


def catch_up(
    previous: Passage | None,
    current: Passage,
    yard: Yard,
    throw_time_s: float,
    seed: tuple[int, int],
) -> tuple[float, str]:
    """P5 of the time gap between two successive cuts where they can meet, and where.

    At the switch where their routes part, the gap is the second cut's arrival less the
    first cut's clearing of the switch (its arrival plus its length over its speed there)
    less the switch throw time.  On the same track it is the second cut's arrival at its
    coupling point less the time the first cut comes to stand: its coupling, or for a first
    cut that stops short, its last passage of a report point.  A first cut that stops before
    it has cleared the parting switch leaves a gap of minus infinity: it blocks the way.

    Parameters
    ----------
    previous : Passage or None
        The cut released before, if any.
    current : Passage
    yard : Yard
    throw_time_s : float
        Time to throw the parting switch [s].
    seed : (int, int)
        The current cut's seed; the random pairing of samples is drawn from it.

    Returns
    -------
    float
        The P5 gap [s]: NaN without a preceding cut, -inf when more than 5 % of the pairs
        have the first cut blocking the way.
    str
        The parting switch's name, the track's name (same track), or "" (no preceding cut).
    """
    if previous is None:
        return math.nan, ""
    switch = yard.parting_switch(previous.plan.route.track, current.plan.route.track)
    if switch is None:
        j_prev, j_cur = previous.plan.coupling_index, current.plan.coupling_index
        # a first cut that stops short stands from about its last passage: take that time
        clear = _last_time_s(previous.time_s)
        where = current.plan.route.track
        throw = 0.0
    else:
        j_prev, j_cur = previous.plan.index(switch.name), current.plan.index(switch.name)
        speed = previous.speed_mps[:, j_prev]
        with np.errstate(divide="ignore", invalid="ignore"):
            clear = previous.time_s[:, j_prev] + previous.length_m / speed
        clear = np.where(speed > MIN_CLEARING_SPEED_MPS, clear, np.nan)
        where = switch.name
        throw = throw_time_s
    # independent cuts: pair the samples at random
    order = np.random.default_rng([*seed, 1]).permutation(clear.size)
    count = min(clear.size, current.time_s.shape[0])
    first = np.where(np.isfinite(clear), clear, np.inf)[order[:count]]
    arrive = current.time_s[:count, j_cur]
    second = np.where(np.isfinite(arrive), arrive, np.inf)
    with np.errstate(invalid="ignore"):  # inf - inf: neither cut gets there, no conflict
        gap = (current.stamp_s + second) - (previous.stamp_s + first) - throw
    gap = np.where(np.isnan(gap), np.inf, gap)
    # P5 of the gap as minus the P95 of its negative: percentiles() orders +inf last
    p05 = -percentiles(-gap[:, None], (95.0,))[0, 0]
    return float(p05), where


def _last_time_s(time_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each sample's time at the last report point it passes [s], shape (n,); NaN if none."""
    passed = np.isfinite(time_s)
    last = passed.shape[1] - 1 - np.argmax(passed[:, ::-1], axis=1)
    out = time_s[np.arange(time_s.shape[0]), last]
    return np.where(passed.any(axis=1), out, np.nan)
