"""Named prior sets for the equivalent resistance f_eq [‰].

``DESIGN_RULES_1520``: basic specific rolling resistance of wagons by gross
weight per wagon, from the hump design rules of the 1520 mm gauge railways
(the Russian/CIS "Rules and norms for the design of classification devices on
1520 mm gauge railways", which tabulate its mean and standard deviation per
weight category for calculating hump profiles).  Resistance is positive and
right-skewed, so the rules' mean and sigma are carried by gamma distributions.
These are design priors, not a calibration: replace them with your yard's
coasting data (``hump-predictor calibrate``).
"""

from __future__ import annotations

from dataclasses import dataclass

from hump_predictor.checks import in_range
from hump_predictor.uncertainty.distributions import Gamma


@dataclass(frozen=True)
class WeightCategory:
    """Resistance prior for wagons whose gross mass per wagon is below ``upper_t``.

    Attributes
    ----------
    label : str
        The rules' name of the category, e.g. ``28-44 t``.
    upper_t : float
        Upper bound of the category [t per wagon] (exclusive).
    mean_permille, std_permille : float
        Mean and standard deviation of f_eq [‰].
    """

    label: str
    upper_t: float
    mean_permille: float
    std_permille: float

    @property
    def distribution(self) -> Gamma:
        """The gamma prior with this category's mean and sigma [‰]."""
        return Gamma(self.mean_permille, self.std_permille)


DESIGN_RULES_1520 = (
    WeightCategory("< 28 t", 28.0, 1.75, 0.67),
    WeightCategory("28-44 t", 44.0, 1.54, 0.59),
    WeightCategory("44-60 t", 60.0, 1.40, 0.50),
    WeightCategory("60-72 t", 72.0, 1.25, 0.38),
)


def design_rule_category(mass_per_wagon_kg: float) -> WeightCategory:
    """The weight category of a wagon of the given gross mass.

    Parameters
    ----------
    mass_per_wagon_kg : float
        Gross mass per wagon [kg], > 0.

    Returns
    -------
    WeightCategory
        The first category whose upper bound exceeds the mass; above 72 t the
        heaviest (the rules stop there).
    """
    tonnes = (
        in_range("mass_per_wagon_kg", mass_per_wagon_kg, "kg", 0.0, None, low_open=True) / 1000.0
    )
    for category in DESIGN_RULES_1520:
        if tonnes < category.upper_t:
            return category
    return DESIGN_RULES_1520[-1]
