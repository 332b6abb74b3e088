"""Full factorial designs: k factors, any number of levels each.

Effects follow the paper's "high-level minus low-level" convention.  For a
factor with more than two levels, "low" and "high" are its extreme levels.
A pairwise interaction is half the change of one factor's effect between the
other factor's extreme levels; for two-level factors that is the usual
``mean(y | x_a x_b = +1) - mean(y | x_a x_b = -1)``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hump_predictor.checks import InputError
from hump_predictor.physics.arrays import FloatArray


@dataclass(frozen=True)
class FactorialResult:
    """A run design with its responses and effects.

    Attributes
    ----------
    factors : tuple of str
        Factor names, in design order.
    design : ndarray, shape (n_runs, k)
        Level value of each factor in each run (natural units).
    response : ndarray, shape (n_runs,)
        The response of each run, in its own unit.
    main : dict of str to float
        Main effect of each factor, in response units.
    interaction : dict of str to float
        Pairwise interaction keyed ``"a:b"``, in response units.
    """

    factors: tuple[str, ...]
    design: FloatArray
    response: FloatArray
    main: dict[str, float]
    interaction: dict[str, float]


def full_factorial(levels: Mapping[str, Sequence[float]]) -> tuple[tuple[str, ...], FloatArray]:
    """All combinations of the given levels.

    Parameters
    ----------
    levels : mapping of str to sequence of float
        Each factor's levels in its natural unit, in increasing order, at least two.

    Returns
    -------
    factors : tuple of str
        Factor names, in the order of ``levels``.
    design : ndarray, shape (prod(n_levels), k)
        One run per row, one factor's level per column, in the factors' units; the
        last factor varies fastest.
    """
    for name, values in levels.items():
        if len(values) < 2 or any(b <= a for a, b in itertools.pairwise(values)):
            raise InputError(
                f"levels[{name}]", list(values), "-", "at least two strictly increasing levels"
            )
    factors = tuple(levels)
    design = np.array(list(itertools.product(*(levels[f] for f in factors))), dtype=float)
    return factors, design


def effects(
    factors: Sequence[str], design: FloatArray, response: FloatArray
) -> tuple[dict[str, float], dict[str, float]]:
    """Main effects and pairwise interactions of a full factorial.

    Parameters
    ----------
    factors : sequence of str
        Factor names, one per column of ``design``.
    design : ndarray, shape (n_runs, k)
        Level of each factor in each run, in the factors' units.
    response : ndarray, shape (n_runs,)
        Response of each run, in its own unit.

    Returns
    -------
    main : dict of str to float
        Main effect of each factor, in response units.
    interaction : dict of str to float
        Pairwise interaction keyed ``"a:b"``, in response units.
    """
    low = design.min(axis=0)
    high = design.max(axis=0)

    def mean_at(conditions: dict[int, float]) -> float:
        """Mean response over the runs where each column is at its given level."""
        mask = np.ones(len(response), dtype=bool)
        for column, value in conditions.items():
            mask &= design[:, column] == value
        return float(response[mask].mean())

    main = {f: mean_at({j: high[j]}) - mean_at({j: low[j]}) for j, f in enumerate(factors)}
    interaction: dict[str, float] = {}
    for a, b in itertools.combinations(range(len(factors)), 2):
        at_high = mean_at({a: high[a], b: high[b]}) - mean_at({a: low[a], b: high[b]})
        at_low = mean_at({a: high[a], b: low[b]}) - mean_at({a: low[a], b: low[b]})
        interaction[f"{factors[a]}:{factors[b]}"] = 0.5 * (at_high - at_low)
    return main, interaction


def run_factorial(
    levels: Mapping[str, Sequence[float]],
    model: Callable[[dict[str, FloatArray]], npt.ArrayLike],
) -> FactorialResult:
    """Evaluate ``model`` on every run of the full factorial of ``levels``.

    Parameters
    ----------
    levels : mapping of str to sequence of float
        Factor levels in natural units.
    model : callable
        Takes a dict of factor arrays, shape (n_runs,) each, in natural units, and
        returns the responses, shape (n_runs,).  Called once, vectorised over the runs.

    Returns
    -------
    FactorialResult
        The design, the responses and their effects.
    """
    factors, design = full_factorial(levels)
    response = np.asarray(
        model({f: design[:, j] for j, f in enumerate(factors)}), dtype=np.float64
    )
    main, interaction = effects(factors, design, response)
    return FactorialResult(factors, design, response, main, interaction)
