"""The seed paper's deterministic studies, recomputed with this package's core."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hump_predictor.paper import published as paper
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.exact import eq5_speed
from hump_predictor.physics.inputs import Cut, Environment, ModelLevel, SampleSet, Scenario
from hump_predictor.physics.profile import Profile, paper_profile
from hump_predictor.physics.simulation import Method, RunResult, simulate
from hump_predictor.uncertainty.distributions import (
    Distribution,
    Triangular,
    TruncatedNormal,
    Uniform,
)
from hump_predictor.uncertainty.ensemble import EnsembleSpec, EnsembleSummary, run_ensemble
from hump_predictor.uncertainty.factorial import FactorialResult, run_factorial

BASELINE = Scenario()  # Table 1
TABLE4_SEED = 2024
TABLE4_SAMPLING = "lhs"  # Latin hypercube, Iman-Conover paired: see the README


@dataclass(frozen=True)
class Verification:
    """Eq. 5 against the paper method with C_D = 0 (Section 2.5).

    Attributes
    ----------
    analytic_mps : float
        Eq. 5 [m/s].
    numeric_mps : float
        Paper method, end state interpolated at s = L [m/s].
    first_past_end_mps : float
        Paper method, first state beyond s = L, uninterpolated [m/s]; this is
        the paper's published 4.179444.
    """

    analytic_mps: float
    numeric_mps: float
    first_past_end_mps: float

    @property
    def relative_difference(self) -> float:
        """(numeric - analytic) / analytic [-]."""
        return (self.numeric_mps - self.analytic_mps) / self.analytic_mps


def verification(dt_s: float = 0.01) -> Verification:
    """Run the zero-drag verification case of Section 2.5 at time step ``dt_s`` [s]."""
    scenario = replace(BASELINE, cut=replace(BASELINE.cut, drag_coefficient=0.0))
    profile = paper_profile()
    run = simulate(scenario, profile, ModelLevel.WIND, Method.PAPER, dt_s=dt_s)
    analytic = eq5_speed(
        scenario.release_speed_mps,
        profile.gradient_ratio[0],
        scenario.resistance_permille / 1000.0,
        scenario.cut.kappa,
        profile.length_m,
        scenario.environment.gravity_mps2,
    )
    return Verification(
        analytic_mps=analytic,
        numeric_mps=run.end.speed_mps,
        first_past_end_mps=float(run.history.speed_mps[0, -1]),
    )


@dataclass(frozen=True)
class Table2Row:
    """One row of Table 2 (speeds [m/s], time [s], energy [J], deviations [%])."""

    loading: str
    mass_kg: float
    wind_mps: float
    ideal_mps: float
    constant_mps: float
    relative_wind_mps: float
    time_s: float
    energy_J: float  # noqa: N815 - the published JSON key

    @property
    def ideal_deviation_pct(self) -> float:
        """(ideal - relative wind) / relative wind [%]."""
        return 100.0 * (self.ideal_mps / self.relative_wind_mps - 1.0)

    @property
    def constant_deviation_pct(self) -> float:
        """(constant - relative wind) / relative wind [%]."""
        return 100.0 * (self.constant_mps / self.relative_wind_mps - 1.0)


def table2(method: Method = Method.ACCURATE) -> list[Table2Row]:
    """Table 2: two masses x three winds x three model levels on the 60 m section."""
    profile = paper_profile()
    rows = []
    for loading, mass, wind in paper.TABLE2:
        scenario = replace(
            BASELINE,
            cut=replace(BASELINE.cut, mass_kg=mass),
            environment=replace(BASELINE.environment, wind_mps=wind),
        )
        ends = {level: simulate(scenario, profile, level, method).end for level in ModelLevel}
        wind_end = ends[ModelLevel.WIND]
        rows.append(
            Table2Row(
                loading=loading,
                mass_kg=mass,
                wind_mps=wind,
                ideal_mps=ends[ModelLevel.IDEAL].speed_mps,
                constant_mps=ends[ModelLevel.CONSTANT].speed_mps,
                relative_wind_mps=wind_end.speed_mps,
                time_s=wind_end.time_s,
                energy_J=wind_end.energy_j,
            )
        )
    return rows


def samples_for(
    n: int,
    *,
    mass_kg: FloatArray | float = BASELINE.cut.mass_kg,
    resistance_permille: FloatArray | float = BASELINE.resistance_permille,
    gradient_offset_permille: FloatArray | float = 0.0,
    wind_mps: FloatArray | float = BASELINE.environment.wind_mps,
) -> SampleSet:
    """Baseline samples with the four factorial inputs varied, n samples.

    Parameters
    ----------
    n : int
        Number of samples.
    mass_kg : ndarray, shape (n,), or float
        Cut mass [kg].
    resistance_permille : ndarray, shape (n,), or float
        Equivalent resistance f_eq [‰].
    gradient_offset_permille : ndarray, shape (n,), or float
        Added to the section gradient [‰].
    wind_mps : ndarray, shape (n,), or float
        Track-aligned wind [m/s], positive = tailwind.

    Returns
    -------
    SampleSet
        n samples; every other input at its Table 1 baseline.
    """
    cut, env = BASELINE.cut, BASELINE.environment
    return SampleSet(
        release_speed_mps=np.full(n, BASELINE.release_speed_mps),
        mass_kg=np.broadcast_to(mass_kg, (n,)),
        kappa=cut.kappa,
        frontal_area_m2=cut.frontal_area_m2,
        drag_coefficient=cut.drag_coefficient,
        resistance_permille=np.broadcast_to(resistance_permille, (n,)),
        gradient_offset_permille=np.broadcast_to(gradient_offset_permille, (n,)),
        wind_mps=np.broadcast_to(wind_mps, (n,)),
        air_density_kgpm3=env.air_density_kgpm3,
    )


def factorial_study(
    levels: dict[str, tuple[float, ...]] | None = None, profile: Profile | None = None
) -> FactorialResult:
    """Table 3: the full factorial of gradient, resistance, wind and mass on end speed.

    Parameters
    ----------
    levels : dict, optional
        ``grade`` and ``resistance`` [‰], ``wind`` [m/s], ``mass`` [kg]; the
        paper's 2^4 design by default.  Any number of levels per factor.
    profile : Profile, optional
        A one-section profile whose gradient ``grade`` replaces; the paper's by default.

    Returns
    -------
    FactorialResult
        Effects on the end speed [m/s].
    """
    levels = dict(paper.FACTORIAL_LEVELS if levels is None else levels)
    profile = profile or paper_profile()
    base_grade = profile.sections[0].gradient_permille

    def end_speed(x: dict[str, FloatArray]) -> FloatArray:
        """End speed [m/s] of each run of the design, shape (n_runs,)."""
        n = x["grade"].size
        samples = samples_for(
            n,
            mass_kg=x["mass"],
            resistance_permille=x["resistance"],
            gradient_offset_permille=x["grade"] - base_grade,
            wind_mps=x["wind"],
        )
        return integrate_distance(profile, samples).speed_mps[:, -1]

    return run_factorial(levels, end_speed)


def response_surface(grades_permille: FloatArray, resistances_permille: FloatArray) -> FloatArray:
    """End speed over gradient x resistance at the baseline (Fig. 8).

    Parameters
    ----------
    grades_permille : ndarray, shape (a,)
        Section gradients [‰].
    resistances_permille : ndarray, shape (b,)
        Equivalent resistances f_eq [‰].

    Returns
    -------
    ndarray, shape (a, b)
        End speed at 60 m [m/s], one row per gradient.
    """
    profile = paper_profile()
    grade, resistance = np.meshgrid(grades_permille, resistances_permille, indexing="ij")
    samples = samples_for(
        grade.size,
        resistance_permille=resistance.ravel(),
        gradient_offset_permille=grade.ravel() - profile.sections[0].gradient_permille,
    )
    return integrate_distance(profile, samples).speed_mps[:, -1].reshape(grade.shape)


def wind_histories(
    mass_kg: float = 68_000.0, winds_mps: tuple[float, ...] = (-12.0, 0.0, 12.0)
) -> dict[float, RunResult]:
    """v(s) and v(t) of the wind cases on the 60 m section (Figs. 5-6).

    ``mass_kg`` is the cut mass [kg], ``winds_mps`` the track winds [m/s]; returns the
    paper-method run, with its history, of each wind.
    """
    return {
        wind: simulate(
            Scenario(cut=Cut(mass_kg=mass_kg), environment=Environment(wind_mps=wind)),
            paper_profile(),
            method=Method.PAPER,
        )
        for wind in winds_mps
    }


def table4(
    samples: int = paper.TABLE4_SAMPLES,
    seed: int = TABLE4_SEED,
    spec: EnsembleSpec | None = None,
    sampling: str = TABLE4_SAMPLING,
) -> EnsembleSummary:
    """Table 4: the Monte Carlo ensemble over Table 1's ranges on the 60 m section.

    ``samples`` draws from ``spec`` (:func:`table4_spec` by default) with ``seed``, by
    ``sampling`` (``lhs`` or ``random``).
    """
    return run_ensemble(paper_profile(), spec or table4_spec(), samples, seed, sampling=sampling)


def table4_spec() -> EnsembleSpec:
    """Input distributions that reproduce the paper's Table 4 over its Table 1 ranges.

    The paper does not state its distributions.  This choice, one rule for
    two kinds of input:

    - operating, track and weather inputs (release speed, gradient, resistance,
      wind) are triangular on their Table 1 range with the mode at the
      baseline: a most-likely value with bounded scatter around it;
    - vehicle inputs (mass, kappa, frontal area, C_D) are uniform on their
      range: they describe a fleet mix with no preferred wagon (the 68 t
      baseline sits at the end of the mass range, so it cannot be a mode).

    See :func:`table4_sensitivity` and the README for how sensitive the percentiles are
    to this choice.
    """
    return _spec_of(_kinds("triangular", "uniform"))


# Table 1: baseline and range of every input Table 4 varies
_TABLE1 = {
    "release_speed_mps": (0.5, 0.25, 0.8),
    "mass_kg": (68_000.0, 24_000.0, 68_000.0),
    "kappa": (0.06, 0.04, 0.08),
    "frontal_area_m2": (9.5, 8.5, 10.5),
    "drag_coefficient": (1.2, 0.9, 1.4),
    "resistance_permille": (2.5, 1.8, 4.2),
    "gradient_offset_permille": (0.0, -3.0, 3.0),
    "wind_mps": (0.0, -15.0, 15.0),
}
_OPERATING = ("release_speed_mps", "resistance_permille", "gradient_offset_permille", "wind_mps")
SENSITIVITY_SAMPLES = 200_000


def _kinds(operating: str, vehicle: str, mass: str | None = None) -> dict[str, str]:
    """The family of every Table 1 input: one for the operating inputs, one for the
    vehicle's, and optionally another for the mass."""
    kinds = {k: operating if k in _OPERATING else vehicle for k in _TABLE1}
    return {**kinds, "mass_kg": mass or vehicle}


def _spec_of(kind: dict[str, str]) -> EnsembleSpec:
    """Each Table 1 input as ``uniform``, ``triangular`` (mode at the baseline) or
    ``normal`` (truncated to the range, sigma a quarter of it, centred on the baseline)."""

    def one(name: str) -> Distribution:
        base, low, high = _TABLE1[name]
        if kind[name] == "uniform":
            return Uniform(low, high)
        if kind[name] == "triangular":
            return Triangular(low, base, high)
        return TruncatedNormal(base, (high - low) / 4.0, low, high)

    return EnsembleSpec(**{name: one(name) for name in _TABLE1})


def table4_sensitivity(
    samples: int = SENSITIVITY_SAMPLES, seed: int = TABLE4_SEED
) -> dict[str, EnsembleSummary]:
    """Table 4 under defensible distribution choices, ``samples`` random draws each.

    Returns the summaries by the name the README's sensitivity table gives them; the
    chosen set is :func:`table4_spec`.
    """
    sets = {
        "all uniform": _kinds("uniform", "uniform"),
        "all triangular, mode at baseline (mass mode 68 t)": _kinds("triangular", "triangular"),
        "triangular, mass uniform": _kinds("triangular", "triangular", "uniform"),
        "chosen: operating triangular, vehicle uniform": _kinds("triangular", "uniform"),
        "truncated normal sigma = range/4, mass uniform": _kinds("normal", "normal", "uniform"),
        "operating truncated normal sigma = range/4, vehicle uniform": _kinds("normal", "uniform"),
    }
    return {
        name: run_ensemble(paper_profile(), _spec_of(kinds), samples, seed)
        for name, kinds in sets.items()
    }
