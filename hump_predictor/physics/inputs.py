"""Validated inputs of the rolling model: one cut (scalars) or an ensemble (arrays).

All fields carry SI units except gradients and resistances, which are given in
per mille [‰] as yard engineers quote them and converted to ratios inside the
integrators.  Mass is in kilograms; tonnes are converted once, by the CLI.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from hump_predictor.checks import InputError, finite, in_range, permille
from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray

# Physical bounds of the inputs, defined here only: any other check of these inputs (the
# ensemble's distributions, node parameters, incoming events) imports them.  They are
# plausibility limits, wide enough for any yard and narrow enough to catch a value given
# in the wrong unit or a corrupt field.
#: Lightest cut [kg]: below any wagon's tare; a lighter "mass" is almost surely in tonnes.
MIN_MASS_KG = 5_000.0
#: Heaviest cut [kg]: a whole heavy freight train; no cut humped at once weighs more.
MAX_MASS_KG = 5_000_000.0
#: Fastest speed [m/s] (108 km/h): hump speeds are a few m/s, so a faster value is in
#: another unit or corrupt.  The release speed must also be > 0.
MAX_SPEED_MPS = 30.0
#: Strongest track-aligned wind [m/s], either sign: far above hurricane force (33 m/s),
#: so a faster reading is an instrument fault.
MAX_WIND_MPS = 60.0
#: Largest equivalent rolling resistance f_eq [‰]: wagons roll at a few per mille; 30 ‰
#: still covers a braked or seized wagon.  The lower bound is 0.
RESISTANCE_LIMIT_PERMILLE = 30.0
#: Largest survey error added to every section gradient [‰], either sign.
GRADIENT_OFFSET_LIMIT_PERMILLE = 30.0
#: Largest rotating-mass coefficient kappa [-]: wheelsets add 0.03-0.1 of a wagon's mass.
MAX_KAPPA = 0.5
#: Largest frontal area [m^2]: the loading gauge's cross-section is below 20 m^2.
MAX_FRONTAL_AREA_M2 = 30.0
#: Largest drag coefficient C_D [-]: a wagon's is about 1-2, more in a yawed crosswind.
MAX_DRAG_COEFFICIENT = 5.0
#: Air density range rho [kg/m^3]: 1.225 at sea level and 15 °C, ~1.5 at -40 °C,
#: ~0.8 at 4,000 m altitude.
MIN_AIR_DENSITY_KGPM3 = 0.5
MAX_AIR_DENSITY_KGPM3 = 2.0
#: Gravitational acceleration range g [m/s^2]: 9.76-9.83 on the Earth's surface.
MIN_GRAVITY_MPS2 = 9.7
MAX_GRAVITY_MPS2 = 9.9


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
        in_range("kappa", self.kappa, "-", 0.0, MAX_KAPPA)
        in_range("frontal_area_m2", self.frontal_area_m2, "m^2", 0.0, MAX_FRONTAL_AREA_M2)
        in_range("drag_coefficient", self.drag_coefficient, "-", 0.0, MAX_DRAG_COEFFICIENT)


@dataclass(frozen=True)
class Environment:
    """Air and gravity.

    Parameters
    ----------
    air_density_kgpm3 : float
        Air density rho [kg/m^3], in [0.5, 2].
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
        in_range(
            "air_density_kgpm3",
            self.air_density_kgpm3,
            "kg/m^3",
            MIN_AIR_DENSITY_KGPM3,
            MAX_AIR_DENSITY_KGPM3,
        )
        in_range("gravity_mps2", self.gravity_mps2, "m/s^2", MIN_GRAVITY_MPS2, MAX_GRAVITY_MPS2)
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
        The released cut.
    environment : Environment
        Air, gravity and wind.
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


@dataclass(frozen=True, init=False)
class SampleSet:
    """Per-sample inputs of an ensemble: n samples, each field a float64 array of shape (n,).

    The constructor takes array-likes: each argument an array of shape (n,), or a scalar
    (or shape (1,)) that every sample shares; the attributes are read-only float64
    arrays of shape (n,).  The bounds of :class:`Cut`, :class:`Environment` and
    :class:`Scenario` apply element-wise.

    Parameters
    ----------
    release_speed_mps : array_like
        Speed at the release point (or at the restart chainage) [m/s], in (0, 30].
    mass_kg : array_like
        Cut mass [kg], in [5 000, 5 000 000].
    kappa : array_like
        Rotating-mass coefficient [-], in [0, 0.5].
    frontal_area_m2 : array_like
        Frontal area [m^2], in [0, 30].
    drag_coefficient : array_like
        Aerodynamic drag coefficient C_D [-], in [0, 5].
    resistance_permille : array_like
        Equivalent mechanical resistance f_eq [‰], in [0, 30].
    gradient_offset_permille : array_like
        Survey error added to every section's gradient [‰], in [-30, 30].
    wind_mps : array_like
        Track-aligned wind u_w [m/s], positive = tailwind, in [-60, 60].
    air_density_kgpm3 : array_like
        Air density rho [kg/m^3], in [0.5, 2].
    """

    release_speed_mps: FloatArray
    mass_kg: FloatArray
    kappa: FloatArray
    frontal_area_m2: FloatArray
    drag_coefficient: FloatArray
    resistance_permille: FloatArray
    gradient_offset_permille: FloatArray
    wind_mps: FloatArray
    air_density_kgpm3: FloatArray

    # Written out, not generated: the arguments are array-likes, the attributes arrays.
    def __init__(
        self,
        release_speed_mps: npt.ArrayLike,
        mass_kg: npt.ArrayLike,
        kappa: npt.ArrayLike,
        frontal_area_m2: npt.ArrayLike,
        drag_coefficient: npt.ArrayLike,
        resistance_permille: npt.ArrayLike,
        gradient_offset_permille: npt.ArrayLike,
        wind_mps: npt.ArrayLike,
        air_density_kgpm3: npt.ArrayLike,
    ) -> None:
        given = {
            "release_speed_mps": release_speed_mps,
            "mass_kg": mass_kg,
            "kappa": kappa,
            "frontal_area_m2": frontal_area_m2,
            "drag_coefficient": drag_coefficient,
            "resistance_permille": resistance_permille,
            "gradient_offset_permille": gradient_offset_permille,
            "wind_mps": wind_mps,
            "air_density_kgpm3": air_density_kgpm3,
        }
        arrays = {
            name: np.atleast_1d(np.asarray(value, dtype=np.float64))
            for name, value in given.items()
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

    def take(self, index: slice | IndexArray | BoolArray) -> SampleSet:
        """The samples selected by ``index``: a slice, an index array or a mask of shape (n,)."""
        return SampleSet(**{f.name: getattr(self, f.name)[index] for f in fields(self)})


_SAMPLE_BOUNDS = (
    ("release_speed_mps", "m/s", 0.0, MAX_SPEED_MPS, True),
    ("mass_kg", "kg", MIN_MASS_KG, MAX_MASS_KG, False),
    ("kappa", "-", 0.0, MAX_KAPPA, False),
    ("frontal_area_m2", "m^2", 0.0, MAX_FRONTAL_AREA_M2, False),
    ("drag_coefficient", "-", 0.0, MAX_DRAG_COEFFICIENT, False),
    ("resistance_permille", "permille", 0.0, RESISTANCE_LIMIT_PERMILLE, False),
    (
        "gradient_offset_permille",
        "permille",
        -GRADIENT_OFFSET_LIMIT_PERMILLE,
        GRADIENT_OFFSET_LIMIT_PERMILLE,
        False,
    ),
    ("wind_mps", "m/s", -MAX_WIND_MPS, MAX_WIND_MPS, False),
    ("air_density_kgpm3", "kg/m^3", MIN_AIR_DENSITY_KGPM3, MAX_AIR_DENSITY_KGPM3, False),
)


def _check_array(
    name: str, values: FloatArray, unit: str, low: float, high: float, low_open: bool
) -> None:
    """Refuse the first element of ``values`` that is not finite or not in [low, high].

    ``values`` has shape (n,), in ``unit`` as are ``low`` and ``high``; ``low_open`` makes
    the lower bound exclusive.  The error names the element's index.
    """
    bad = (
        ~np.isfinite(values) | (values > high) | ((values <= low) if low_open else (values < low))
    )
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        in_range(f"{name}[{i}]", float(values[i]), unit, low, high, low_open=low_open)
