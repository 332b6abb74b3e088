"""One cut over a profile: an ensemble of one, with its history kept."""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.physics.dynamics import (
    DEFAULT_DT_S,
    DEFAULT_STEP_M,
    History,
    integrate_distance,
    integrate_time,
)
from hump_predictor.physics.inputs import ModelLevel, SampleSet, Scenario
from hump_predictor.physics.profile import Profile


class Method(enum.Enum):
    """Integration method; see :mod:`hump_predictor.physics.dynamics`."""

    ACCURATE = "accurate"
    PAPER = "paper"


@dataclass(frozen=True)
class ChainageState:
    """The cut's state at one report chainage.

    Attributes
    ----------
    name : str
        The report chainage's name.
    chainage_m : float
        Its position [m from the release point].
    arrived : bool
        Whether the cut reached it.
    speed_mps, time_s, energy_j : float
        Speed [m/s], time after release [s], translational kinetic energy [J];
        NaN when the cut did not arrive.
    """

    name: str
    chainage_m: float
    arrived: bool
    speed_mps: float
    time_s: float
    energy_j: float


@dataclass(frozen=True)
class RunResult:
    """Outcome of one cut.

    Attributes
    ----------
    chainages : tuple of ChainageState
        One per report chainage, in order; the last is the end of the run.
    arrived : bool
        True if the cut reached the last report chainage.
    stop_chainage_m : float or None
        Where the cut stopped [m]; None if it arrived.
    history : History
        States at every step, arrays of shape (1, n_steps).
    level, method : ModelLevel, Method
        The force balance and the integrator that produced it.
    """

    chainages: tuple[ChainageState, ...]
    arrived: bool
    stop_chainage_m: float | None
    history: History
    level: ModelLevel
    method: Method

    @property
    def end(self) -> ChainageState:
        """The state at the last report chainage."""
        return self.chainages[-1]


def simulate(
    scenario: Scenario,
    profile: Profile,
    level: ModelLevel = ModelLevel.WIND,
    method: Method = Method.ACCURATE,
    dt_s: float = DEFAULT_DT_S,
    step_m: float = DEFAULT_STEP_M,
    speed_caps_mps: Mapping[int, float] | None = None,
) -> RunResult:
    """Roll one cut over the profile.

    Parameters
    ----------
    scenario : Scenario
        Cut, environment, release speed and resistance.
    profile : Profile
        Sections and report chainages.
    level : ModelLevel
        Terms of the force balance to keep.
    method : Method
        ACCURATE (RK4 in distance) or PAPER (explicit time-stepping).
    dt_s : float
        Time step of the PAPER method [s].
    step_m : float
        Largest distance step of the ACCURATE method [m].
    speed_caps_mps : mapping of int to float, optional
        Retarder exit speeds by report chainage index [m/s] (ACCURATE only); see
        :func:`~hump_predictor.physics.dynamics.integrate_distance`.

    Returns
    -------
    RunResult
        States at every report chainage, with the full history.
    """
    samples = SampleSet.from_scenario(scenario)
    gravity = scenario.environment.gravity_mps2
    if method is Method.PAPER and speed_caps_mps:
        raise InputError(
            "method",
            method.value,
            "-",
            "accurate where retarders cap the speed: the paper's time-stepping has none",
        )
    if method is Method.PAPER:
        run = integrate_time(profile, samples, level, gravity, dt_s=dt_s, keep_history=True)
    else:
        run = integrate_distance(
            profile,
            samples,
            level,
            gravity,
            step_m=step_m,
            keep_history=True,
            speed_caps_mps=speed_caps_mps,
        )
    assert run.history is not None
    energy = run.energy_j[0]
    states = tuple(
        ChainageState(
            name=name,
            chainage_m=float(run.chainage_m[i]),
            arrived=bool(run.arrived[0, i]),
            speed_mps=float(run.speed_mps[0, i]),
            time_s=float(run.time_s[0, i]),
            energy_j=float(energy[i]),
        )
        for i, name in enumerate(profile.chainage_names)
    )
    stop = float(run.stop_chainage_m[0])
    return RunResult(
        chainages=states,
        arrived=states[-1].arrived,
        stop_chainage_m=None if np.isnan(stop) else stop,
        history=run.history,
        level=level,
        method=method,
    )
