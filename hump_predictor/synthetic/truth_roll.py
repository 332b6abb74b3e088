"""The closed loop's hidden truth: one cut rolled over its true route, retarder by retarder.

The synthetic generator (:mod:`hump_predictor.synthetic.generator`) rolls each cut in one go,
with every retarder at its fixed exit speed.  In a closed loop a retarder's target is only
known when the cut reaches it (the node's advice is recomputed after each detector reading),
so here the cut is rolled one stretch at a time: from the release point (or a retarder's
exit) to the next retarder, which then brings it to the target the caller gives, with an
actuator error (:func:`retarder_exit_mps`), and on.  The cut's true values are the
generator's (:class:`~hump_predictor.synthetic.generator.CutTruth`), and so is the integrator
(:func:`~hump_predictor.physics.dynamics.integrate_distance`, one sample, at the generator's
``TRUTH_STEP_M`` in float64), and so is the wind the cut meets during its roll: the
along-track component of the anemometer's series (:class:`AnemometerWind`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.yard import COUPLING_POINT, BrakingPosition, Route, RoutePoint
from hump_predictor.synthetic.generator import TRUTH_STEP_M, CutTruth

MIN_EXIT_MPS = 0.05
"""Lowest exit speed a truth retarder leaves a moving cut at [m/s] (the integrator needs a
positive start speed)."""


@dataclass(frozen=True)
class AnemometerWind:
    """The wind one cut meets during its roll, as the generator's truth has it: the
    along-track wind of the anemometer's series, linear between its samples (a
    :class:`~hump_predictor.physics.dynamics.WindPath` of one sample).

    Attributes
    ----------
    time_s : ndarray, shape (m,)
        Sample stamps [s since epoch], increasing.
    along_mps : ndarray, shape (m,)
        Along-track wind at them [m/s], positive = tailwind.
    release_s : float
        The cut's release [s since epoch].
    start_s : float
        Time after release the roll (re)starts [s]: at a retarder's exit, its passage.
    """

    time_s: np.ndarray
    along_mps: np.ndarray
    release_s: float
    start_s: float = 0.0

    def initial(self) -> np.ndarray:
        """The wind at the start [m/s], shape (1,)."""
        return self.at(np.full(1, self.start_s))

    def advance(self, wind_mps: np.ndarray, time_s: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        """The wind at ``time_s`` after release [m/s] (the other arguments are not needed)."""
        return self.at(time_s)

    def at(self, elapsed_s: np.ndarray) -> np.ndarray:
        """The wind [m/s] at ``elapsed_s`` [s] after the release, shape of ``elapsed_s``."""
        return np.interp(self.release_s + np.asarray(elapsed_s), self.time_s, self.along_mps)


def retarder_exit_mps(
    entry_mps: float,
    target_mps: float,
    error_mps: float,
    min_exit_mps: float,
    capacity_j: float,
    mass_kg: float,
    kappa: float,
) -> float:
    """The speed a truth retarder really leaves a cut at [m/s].

    The retarder aims at ``target_mps`` (never below its minimum exit speed) and misses it
    by ``error_mps``; it never accelerates the cut, and removes at most ``capacity_j`` of
    kinetic energy, rotating share included: exit^2 >= entry^2 - 2 E / (m (1 + kappa)).

    Parameters
    ----------
    entry_mps : float
        Speed at which the cut enters the retarder [m/s], >= 0.
    target_mps : float
        Exit speed it is set to [m/s].
    error_mps : float
        The actuator's error for this cut [m/s] (a draw of its normal error).
    min_exit_mps : float
        The retarder's minimum exit speed [m/s]: a lower target is raised to it.
    capacity_j : float
        Largest energy it can remove from one cut [J].
    mass_kg : float
        The cut's true mass [kg].
    kappa : float
        Its rotating-mass coefficient [-].

    Returns
    -------
    float
        min(entry, max(max(target, min_exit) + error, energy floor)), at least
        :data:`MIN_EXIT_MPS` (or the entry speed, if lower).
    """
    aimed = max(target_mps, min_exit_mps) + error_mps
    floor = math.sqrt(max(entry_mps**2 - 2.0 * capacity_j / (mass_kg * (1.0 + kappa)), 0.0))
    return min(entry_mps, max(aimed, floor, MIN_EXIT_MPS))


@dataclass(frozen=True)
class Braking:
    """What one truth retarder did to a cut.

    Attributes
    ----------
    name : str
    position : BrakingPosition
    entry_mps, target_mps, exit_mps : float
        Entry speed, the target it was set to, and the exit speed [m/s].
    reach_s : float
        Time after release the cut reached it [s].
    """

    name: str
    position: BrakingPosition
    entry_mps: float
    target_mps: float
    exit_mps: float
    reach_s: float


class TruthRoll:
    """One cut's true roll over its route, advanced one retarder at a time.

    Parameters
    ----------
    truth : CutTruth
        The cut's true values; it rolls to ``truth.destination_track`` and couples at
        ``truth.coupling_chainage_m`` (the wagons standing on its track).
    route : Route
        The route to ``truth.destination_track``.
    wind : AnemometerWind
        The wind it meets (its ``release_s`` the cut's release).
    gravity_mps2, air_density_kgpm3 : float
        g [m/s^2] and the true air density [kg/m^3].
    """

    def __init__(
        self,
        truth: CutTruth,
        route: Route,
        wind: AnemometerWind,
        gravity_mps2: float,
        air_density_kgpm3: float,
    ) -> None:
        self.truth = truth
        self.wind = wind
        self.route = route
        self.profile = route.profile(truth.coupling_chainage_m)
        self.names = self.profile.chainage_names
        k = len(self.names)
        self.speed_mps = np.full(k, np.nan)
        """True speed at each report point [m/s] (a retarder's: its entry); NaN not reached."""
        self.time_s = np.full(k, np.nan)
        """True time after release at each report point [s]; NaN where not reached."""
        self.brakings: list[Braking] = []
        self.stop_chainage_m = math.nan
        """Where the cut stopped short of its coupling point [m]; NaN if it did not."""
        self._gravity = gravity_mps2
        self._air = air_density_kgpm3
        self._retarders = list(route.retarders)
        self._start = (0.0, truth.release_speed_mps, 0.0)  # chainage [m], speed, time [s]
        self._done = False

    @property
    def coupling_chainage_m(self) -> float:
        """Where the cut couples: the front of the wagons standing on its track [m]."""
        return float(self.profile.chainage_m[-1])

    def set_coupling_chainage(self, chainage_m: float) -> None:
        """Move the coupling point to ``chainage_m`` [m] (the track as the cut will find it),
        before the roll reaches it: only the last report point moves (every fixed point of a
        route lies before any coupling point, :meth:`Route.coupling_chainage_m`)."""
        if np.isfinite(self.speed_mps[-1]) or self._done:
            raise ValueError("the cut has already reached its coupling point")
        profile = self.route.profile(chainage_m)
        assert profile.chainage_names == self.names  # the same points, the last one moved
        self.profile = profile

    @property
    def next_retarder(self) -> RoutePoint | None:
        """The retarder the cut rolls to next (or stands at, after :meth:`roll`); None after
        the last one, or once the cut is done."""
        if self._done or len(self.brakings) == len(self._retarders):
            return None
        return self._retarders[len(self.brakings)]

    @property
    def done(self) -> bool:
        """Whether the roll is over: the cut coupled or stopped short."""
        return self._done

    @property
    def coupled(self) -> bool:
        """Whether the cut reached its coupling point."""
        return bool(np.isfinite(self.speed_mps[-1]))

    @property
    def coupling_speed_mps(self) -> float:
        """Speed at the coupling point [m/s]; NaN if the cut stopped short."""
        return float(self.speed_mps[-1])

    def roll(self) -> list[int]:
        """Roll on to the next retarder (its entry), or to the coupling point after the last.

        Returns
        -------
        list of int
            The report indices newly reached, in order; the cut stopped where the list ends
            short of its goal (``stop_chainage_m`` says where).
        """
        if self._done:
            return []
        start_m, speed, time = self._start
        run = integrate_distance(
            self.profile,
            SampleSet(
                release_speed_mps=speed,
                mass_kg=self.truth.mass_kg,
                kappa=self.truth.kappa,
                frontal_area_m2=self.truth.frontal_area_m2,
                drag_coefficient=self.truth.drag_coefficient,
                resistance_permille=self.truth.resistance_permille,
                gradient_offset_permille=0.0,
                wind_mps=0.0,  # the wind path's
                air_density_kgpm3=self._air,
            ),
            gravity_mps2=self._gravity,
            step_m=TRUTH_STEP_M,
            start_chainage_m=start_m,
            start_time_s=time,
            state_dtype=np.float64,
            wind_path=replace(self.wind, start_s=time),
        )
        goal = self.next_retarder
        last = self.names.index(goal.name if goal is not None else COUPLING_POINT)
        first = int(np.searchsorted(self.profile.chainage_m, start_m, side="right"))
        reached = []
        for j in range(first, last + 1):
            if not np.isfinite(run.speed_mps[0, j]):
                self.stop_chainage_m = float(run.stop_chainage_m[0])
                self._done = True
                break
            self.speed_mps[j] = run.speed_mps[0, j]
            self.time_s[j] = run.time_s[0, j]
            reached.append(j)
        if goal is None:
            self._done = True
        return reached

    def brake(
        self, target_mps: float, error_mps: float, min_exit_mps: float, capacity_j: float
    ) -> Braking:
        """The retarder the cut has just reached brings it to ``target_mps`` (see
        :func:`retarder_exit_mps` for the arguments); the next :meth:`roll` starts from its
        exit."""
        point = self.next_retarder
        assert point is not None and point.position is not None  # called after roll()
        j = self.names.index(point.name)
        entry = float(self.speed_mps[j])
        exit_mps = retarder_exit_mps(
            entry,
            target_mps,
            error_mps,
            min_exit_mps,
            capacity_j,
            self.truth.mass_kg,
            self.truth.kappa,
        )
        braking = Braking(
            point.name, point.position, entry, target_mps, exit_mps, float(self.time_s[j])
        )
        self.brakings.append(braking)
        self._start = (point.chainage_m, exit_mps, float(self.time_s[j]))
        return braking
