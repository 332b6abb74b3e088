"""A converged reference for the integrators: scipy's DOP853 at tight tolerance.

Integrated in time, section by section, stopping exactly at every boundary and
report chainage so that the piecewise-constant gradient never lies inside a step.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from hump_predictor.physics.dynamics import coefficients
from hump_predictor.physics.inputs import ModelLevel, SampleSet
from hump_predictor.physics.profile import Profile


def reference_run(
    profile: Profile, samples: SampleSet, index: int, level: ModelLevel = ModelLevel.WIND
) -> tuple[np.ndarray, np.ndarray]:
    """Speed [m/s] and time [s] of sample ``index`` at each report chainage; NaN if not reached."""
    coef = coefficients(profile, samples.take(slice(index, index + 1)), level, 9.81)
    drag, wind = coef.drag[0], coef.wind_mps[0]
    speeds = np.full(len(profile.chainages), np.nan)
    times = np.full(len(profile.chainages), np.nan)
    targets = np.union1d(profile.boundaries_m[1:], profile.chainage_m)
    state = [0.0, float(samples.release_speed_mps[index])]
    now = 0.0
    for target in targets:
        section = int(profile.section_index(np.array([0.5 * (state[0] + target)]))[0])
        a_static = coef.a_static[0, section]

        def rhs(_t: float, y: list[float], a_static: float = a_static) -> list[float]:
            q = y[1] - wind
            return [y[1], a_static - drag * q * abs(q)]

        def arrive(_t: float, y: list[float], target: float = target) -> float:
            return y[0] - target

        def halt(_t: float, y: list[float]) -> float:
            return y[1] - 1e-9

        arrive.terminal = halt.terminal = True
        sol = solve_ivp(
            rhs,
            (now, now + 5000.0),
            state,
            events=[arrive, halt],
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        if sol.t_events[0].size == 0:
            break
        now, state = float(sol.t_events[0][0]), list(sol.y_events[0][0])
        hit = np.flatnonzero(np.isclose(profile.chainage_m, target, rtol=0, atol=1e-9))
        if hit.size:
            speeds[hit[0]], times[hit[0]] = state[1], now
    return speeds, times
