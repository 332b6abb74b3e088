"""One cut down one straight section: the smallest run of the force balance."""

from __future__ import annotations

from hump_predictor.physics.inputs import Cut, Environment, Scenario
from hump_predictor.physics.profile import Profile
from hump_predictor.physics.simulation import simulate


def end_speed(**kw: float) -> float:
    """Speed [m/s] at the end of 60 m at ``gradient_permille`` (default 18 ‰).

    ``mass_kg`` (default 68 t) and ``wind_mps`` (default calm) set the cut and the air; every
    other keyword goes to :class:`Scenario` as it is.
    """
    cut = Cut(mass_kg=kw.pop("mass_kg", 68_000.0))
    env = Environment(wind_mps=kw.pop("wind_mps", 0.0))
    gradient = kw.pop("gradient_permille", 18.0)
    profile = Profile.from_arrays([60.0], [gradient], ["end"], [60.0])
    scenario = Scenario(cut=cut, environment=env, **kw)
    return simulate(scenario, profile).end.speed_mps
