"""Validated inputs of the rolling model: one cut (scalars) or an ensemble (arrays).

All fields carry SI units except gradients and resistances, which are given in
per mille [‰] as yard engineers quote them and converted to ratios inside the
integrators.  Mass is in kilograms; tonnes are converted once, by the CLI.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

import numpy as np

from hump_predictor.checks import InputError, finite, in_range, permille

# A cut lighter than this is almost certainly a mass given in tonnes.
MIN_MASS_KG = 5_000.0
MAX_MASS_KG = 5_000_000.0
MAX_SPEED_MPS = 30.0
MAX_WIND_MPS = 60.0
RESISTANCE_LIMIT_PERMILLE = 30.0
GRADIENT_OFFSET_LIMIT_PERMILLE = 30.0


class Loading(enum.IntEnum):
    """Loading state; values equal ReleaseEvent.LOADING_* constants."""

    UNKNOWN = 0
    EMPTY = 1
    LOADED = 2

    @property
    def label(self) -> str:
        """``unknown``, ``empty`` or ``loaded``."""
        return self.name.lower()


class ModelLevel(enum.Enum):
    """The paper's three modelling levels."""

    IDEAL = "ideal"  # gravity only: no resistance, no rotating inertia, no drag
    CONSTANT = "constant"  # resistance and rotating inertia, no drag
    WIND = "wind"  # the full relative-wind force balance, Eq. 1-4


def wind_label(wind_mps: float) -> str:
    """Scenario label from the sign of the track-aligned wind [m/s]."""
    if wind_mps > 0:
        return "tailwind"
    if wind_mps < 0:
        return "headwind"
    return "calm"


@dataclass(frozen=True)
class Cut:
    """One wagon or rigid cut.

    Parameters
    ----------
    mass_kg : float
        Cut mass [kg], in [5 000, 5 000 000].
    kappa : float
        Rotating-mass coefficient [-], m_eff = m (1 + kappa), in [0, 0.5].
    frontal_area_m2 : float
        Frontal area [m^2], in [0, 30].
    drag_coefficient : float
        Aerodynamic drag coefficient C_D [-], in [0, 5].
    """

    mass_kg: float = 68_000.0
    kappa: float = 0.06
    frontal_area_m2: float = 9.5
    drag_coefficient: float = 1.2

    def __post_init__(self) -> None:
        mass = finite("mass_kg", self.mass_kg, "kg")
        if 0 < mass < MIN_MASS_KG:
            raise InputError(
                "mass_kg",
                self.mass_kg,
                "kg",
                f"kilograms: {mass:g} kg looks like tonnes ({mass * 1000:g} kg?); "
                f"use a value in [{MIN_MASS_KG:g}, {MAX_MASS_KG:g}] kg",
            )
        in_range("mass_kg", mass, "kg", MIN_MASS_KG, MAX_MASS_KG)
        in_range("kappa", self.kappa, "-", 0.0, 0.5)
        in_range("frontal_area_m2", self.frontal_area_m2, "m^2", 0.0, 30.0)
        in_range("drag_coefficient", self.drag_coefficient, "-", 0.0, 5.0)


@dataclass(frozen=True)
class Environment:
    """Air and gravity.

    Parameters
    ----------
    air_density_kgpm3 : float
        Air density rho [kg/m^3], in (0.5, 2].
    gravity_mps2 : float
        Gravitational acceleration g [m/s^2], in [9.7, 9.9].
    wind_mps : float
        Track-aligned wind u_w [m/s], positive = tailwind (blowing in the
        direction of motion), in [-60, 60].
    """

    air_density_kgpm3: float = 1.225
    gravity_mps2: float = 9.81
    wind_mps: float = 0.0

    def __post_init__(self) -> None:
        in_range("air_density_kgpm3", self.air_density_kgpm3, "kg/m^3", 0.5, 2.0)
        in_range("gravity_mps2", self.gravity_mps2, "m/s^2", 9.7, 9.9)
        in_range("wind_mps", self.wind_mps, "m/s", -MAX_WIND_MPS, MAX_WIND_MPS)

    @property
    def label(self) -> str:
        """``headwind``, ``calm`` or ``tailwind``, from the sign of ``wind_mps``."""
        return wind_label(self.wind_mps)


@dataclass(frozen=True)
class Scenario:
    """One released cut in one environment; defaults are the paper's Table 1 baseline.

    Parameters
    ----------
    cut : Cut
    environment : Environment
    release_speed_mps : float
        Speed at the release point [m/s], in (0, 30].
    resistance_permille : float
        Equivalent mechanical resistance f_eq [‰], in [0, 30].
    """

    cut: Cut = Cut()
    environment: Environment = Environment()
    release_speed_mps: float = 0.5
    resistance_permille: float = 2.5

    def __post_init__(self) -> None:
        in_range(
            "release_speed_mps", self.release_speed_mps, "m/s", 0.0, MAX_SPEED_MPS, low_open=True
        )
        permille("resistance_permille", self.resistance_permille, 0.0, RESISTANCE_LIMIT_PERMILLE)


@dataclass(frozen=True)
class SampleSet:
    """Per-sample inputs of an ensemble, each an array of shape (n,).

    The same bounds as :class:`Cut`, :class:`Environment` and :class:`Scenario`
    apply element-wise; ``gradient_offset_permille`` is a survey error added to
    every section's gradient [‰], in [-30, 30].
    """

    release_speed_mps: np.ndarray
    mass_kg: np.ndarray
    kappa: np.ndarray
    frontal_area_m2: np.ndarray
    drag_coefficient: np.ndarray
    resistance_permille: np.ndarray
    gradient_offset_permille: np.ndarray
    wind_mps: np.ndarray
    air_density_kgpm3: np.ndarray

    def __post_init__(self) -> None:
        arrays = {
            f.name: np.atleast_1d(np.asarray(getattr(self, f.name), dtype=float))
            for f in fields(self)
        }
        n = max(a.size for a in arrays.values())
        for name, array in arrays.items():
            if array.ndim != 1 or array.size not in (1, n):
                raise InputError(name, array.shape, "-", f"shape ({n},) or a scalar")
            object.__setattr__(self, name, np.broadcast_to(array, (n,)))
        for name, unit, low, high, low_open in _SAMPLE_BOUNDS:
            _check_array(name, getattr(self, name), unit, low, high, low_open)

    @property
    def size(self) -> int:
        """Number of samples n."""
        return int(self.mass_kg.size)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> SampleSet:
        """An ensemble of one: the scenario's values as arrays of shape (1,)."""
        cut, env = scenario.cut, scenario.environment
        return cls(
            release_speed_mps=scenario.release_speed_mps,
            mass_kg=cut.mass_kg,
            kappa=cut.kappa,
            frontal_area_m2=cut.frontal_area_m2,
            drag_coefficient=cut.drag_coefficient,
            resistance_permille=scenario.resistance_permille,
            gradient_offset_permille=0.0,
            wind_mps=env.wind_mps,
            air_density_kgpm3=env.air_density_kgpm3,
        )

    def take(self, index: slice | np.ndarray) -> SampleSet:
        """The samples selected by ``index`` (a slice or an index array)."""
        return SampleSet(**{f.name: getattr(self, f.name)[index] for f in fields(self)})


_SAMPLE_BOUNDS = (
    ("release_speed_mps", "m/s", 0.0, MAX_SPEED_MPS, True),
    ("mass_kg", "kg", MIN_MASS_KG, MAX_MASS_KG, False),
    ("kappa", "-", 0.0, 0.5, False),
    ("frontal_area_m2", "m^2", 0.0, 30.0, False),
    ("drag_coefficient", "-", 0.0, 5.0, False),
    ("resistance_permille", "permille", 0.0, RESISTANCE_LIMIT_PERMILLE, False),
    (
        "gradient_offset_permille",
        "permille",
        -GRADIENT_OFFSET_LIMIT_PERMILLE,
        GRADIENT_OFFSET_LIMIT_PERMILLE,
        False,
    ),
    ("wind_mps", "m/s", -MAX_WIND_MPS, MAX_WIND_MPS, False),
    ("air_density_kgpm3", "kg/m^3", 0.5, 2.0, False),
)


def _check_array(
    name: str, values: np.ndarray, unit: str, low: float, high: float, low_open: bool
) -> None:
    """Refuse the first non-finite or out-of-range element, naming its index."""
    bad = (
        ~np.isfinite(values) | (values > high) | ((values <= low) if low_open else (values < low))
    )
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        in_range(f"{name}[{i}]", float(values[i]), unit, low, high, low_open=low_open)
