"""The hump profile: consecutive sections and the named chainages reported on.

Chainage is distance along the track from the release point [m], positive
downhill.  Each section has a constant gradient; following the paper the slope
angle is small, so ``sin(alpha) ~= i`` and ``cos(alpha) ~= 1`` (at 50 permille
the errors are 0.04 % and 0.1 %).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hump_predictor.checks import InputError, finite, in_range, permille
from hump_predictor.physics.arrays import FloatArray, IndexArray

# Plausible bounds of the survey, the one definition the package checks against.
#: Steepest section gradient [‰], either sign: the steepest hump sections are about
#: 50-60 ‰, so a steeper one is a typing error.
GRADIENT_LIMIT_PERMILLE = 80.0
#: Largest switch and curve resistance of a section [‰]: these add a few per mille.
EXTRA_RESISTANCE_LIMIT_PERMILLE = 20.0
#: Longest section [m]: a whole classification track is well below 5 km.
MAX_SECTION_LENGTH_M = 5000.0


@dataclass(frozen=True)
class Section:
    """One section of constant gradient.

    Parameters
    ----------
    length_m : float
        Section length [m], > 0.
    gradient_permille : float
        Gradient [‰], positive downhill, negative for a counter-slope.
    extra_resistance_permille : float
        Additional resistance of switches and curves on this section [‰], >= 0.
    """

    length_m: float
    gradient_permille: float
    extra_resistance_permille: float = 0.0

    def __post_init__(self) -> None:
        in_range("section.length_m", self.length_m, "m", 0.0, MAX_SECTION_LENGTH_M, low_open=True)
        permille(
            "section.gradient_permille",
            self.gradient_permille,
            -GRADIENT_LIMIT_PERMILLE,
            GRADIENT_LIMIT_PERMILLE,
        )
        permille(
            "section.extra_resistance_permille",
            self.extra_resistance_permille,
            0.0,
            EXTRA_RESISTANCE_LIMIT_PERMILLE,
        )


@dataclass(frozen=True)
class Chainage:
    """A fixed point where predictions are reported.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``retarder_1_entry`` or ``coupling_point``.
    chainage_m : float
        Distance from the release point [m], > 0.
    """

    name: str
    chainage_m: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError("chainage.name", self.name, "-", "a non-empty name")
        in_range(f"chainage[{self.name}].chainage_m", self.chainage_m, "m", 0.0, low_open=True)


@dataclass(frozen=True)
class Profile:
    """A sequence of sections with named report chainages.

    Parameters
    ----------
    sections : tuple of Section
        In order from the release point.
    chainages : tuple of Chainage
        Report points, strictly increasing, none beyond the profile end.
    """

    sections: tuple[Section, ...]
    chainages: tuple[Chainage, ...]

    def __post_init__(self) -> None:
        if not self.sections:
            raise InputError("profile.sections", [], "-", "at least one section")
        if not self.chainages:
            raise InputError("profile.chainages", [], "-", "at least one report chainage")
        positions = [c.chainage_m for c in self.chainages]
        if any(b <= a for a, b in itertools.pairwise(positions)):
            raise InputError("profile.chainage_m", positions, "m", "strictly increasing chainages")
        names = [c.name for c in self.chainages]
        if len(set(names)) != len(names):
            raise InputError("profile.chainage_name", names, "-", "unique chainage names")
        if positions[-1] > self.length_m + 1e-9:
            raise InputError(
                f"chainage[{names[-1]}].chainage_m",
                positions[-1],
                "m",
                f"a chainage within the profile length {self.length_m:g} m",
            )

    @property
    def length_m(self) -> float:
        """Total profile length [m]."""
        return float(sum(s.length_m for s in self.sections))

    @property
    def boundaries_m(self) -> FloatArray:
        """Section start chainages plus the end, shape (n_sections + 1,) [m]."""
        return np.concatenate(([0.0], np.cumsum([s.length_m for s in self.sections])))

    @property
    def gradient_ratio(self) -> FloatArray:
        """Gradient of each section as a ratio [-], shape (n_sections,)."""
        return np.array([s.gradient_permille for s in self.sections], dtype=np.float64) / 1000.0

    @property
    def extra_resistance_ratio(self) -> FloatArray:
        """Additional resistance of each section as a ratio [-], shape (n_sections,)."""
        extra = [s.extra_resistance_permille for s in self.sections]
        return np.array(extra, dtype=np.float64) / 1000.0

    @property
    def chainage_m(self) -> FloatArray:
        """Report chainages [m], shape (n_chainages,)."""
        return np.array([c.chainage_m for c in self.chainages], dtype=np.float64)

    @property
    def chainage_names(self) -> tuple[str, ...]:
        """Report chainage names, in order."""
        return tuple(c.name for c in self.chainages)

    def section_index(self, chainage_m: FloatArray) -> IndexArray:
        """Index of the section containing each chainage.

        Parameters
        ----------
        chainage_m : ndarray
            Chainages [m], any shape.

        Returns
        -------
        ndarray of int
            Section index [-], same shape; points at or beyond the end map to the
            last section.
        """
        edges = self.boundaries_m[1:-1]
        return np.searchsorted(edges, chainage_m, side="right")

    @classmethod
    def from_arrays(
        cls,
        section_length_m: Sequence[float],
        section_gradient_permille: Sequence[float],
        chainage_name: Sequence[str],
        chainage_m: Sequence[float],
        section_extra_resistance_permille: Sequence[float] | None = None,
    ) -> Profile:
        """Build a profile from parallel arrays, the layout of the YAML and the node parameters.

        Parameters
        ----------
        section_length_m : sequence of float
            Section lengths [m].
        section_gradient_permille : sequence of float
            Section gradients [‰], same length.
        chainage_name : sequence of str
            Report point names.
        chainage_m : sequence of float
            Report point chainages [m], same length as ``chainage_name``.
        section_extra_resistance_permille : sequence of float, optional
            Switch and curve resistance per section [‰]; empty or None means 0.

        Returns
        -------
        Profile
            The validated profile.
        """
        lengths = list(section_length_m)
        gradients = list(section_gradient_permille)
        extra = list(section_extra_resistance_permille or [0.0] * len(lengths))
        if len(gradients) != len(lengths) or len(extra) != len(lengths):
            raise InputError(
                "section_gradient_permille / section_extra_resistance_permille",
                (len(gradients), len(extra)),
                "-",
                f"{len(lengths)} entries each, one per section_length_m entry",
            )
        names, points = list(chainage_name), list(chainage_m)
        if len(names) != len(points):
            raise InputError(
                "chainage_m", len(points), "-", f"{len(names)} entries, one per chainage_name"
            )
        return cls(
            sections=tuple(Section(*row) for row in zip(lengths, gradients, extra, strict=True)),
            chainages=tuple(Chainage(n, p) for n, p in zip(names, points, strict=True)),
        )

    @classmethod
    def from_mapping(cls, data: Mapping[str, object]) -> Profile:
        """Build a profile from a mapping with the :meth:`from_arrays` keys (a YAML file).

        Parameters
        ----------
        data : mapping of str to object
            ``section_length_m`` [m], ``section_gradient_permille`` [‰], optionally
            ``section_extra_resistance_permille`` [‰], ``chainage_name`` and
            ``chainage_m`` [m], each a list; no other key.

        Returns
        -------
        Profile
            The validated profile.
        """
        allowed = {
            "section_length_m",
            "section_gradient_permille",
            "section_extra_resistance_permille",
            "chainage_name",
            "chainage_m",
        }
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise InputError("profile", unknown, "-", f"only the keys {sorted(allowed)}")
        missing = sorted(allowed - {"section_extra_resistance_permille"} - set(data))
        if missing:
            raise InputError("profile", missing, "-", "these keys to be present")
        return cls.from_arrays(
            section_length_m=_numbers(data, "section_length_m", "m"),
            section_gradient_permille=_numbers(data, "section_gradient_permille", "permille"),
            chainage_name=[str(n) for n in _as_list(data, "chainage_name")],
            chainage_m=_numbers(data, "chainage_m", "m"),
            section_extra_resistance_permille=_numbers(
                data, "section_extra_resistance_permille", "permille"
            ),
        )

    def to_mapping(self) -> dict[str, list[float] | list[str]]:
        """The inverse of :meth:`from_mapping`: lists in [m], [‰] and names."""
        return {
            "section_length_m": [s.length_m for s in self.sections],
            "section_gradient_permille": [s.gradient_permille for s in self.sections],
            "section_extra_resistance_permille": [
                s.extra_resistance_permille for s in self.sections
            ],
            "chainage_name": list(self.chainage_names),
            "chainage_m": [c.chainage_m for c in self.chainages],
        }


def _as_list(data: Mapping[str, object], key: str) -> list[object]:
    """``data[key]`` as a list (empty when absent); an InputError if it is not a list."""
    value = data.get(key, [])
    if not isinstance(value, list | tuple):
        raise InputError(key, value, "-", "a list")
    return list(value)


def _numbers(data: Mapping[str, object], key: str, unit: str) -> list[float]:
    """``data[key]``, a list of numbers in ``unit`` (empty when absent), as floats."""
    return [finite(f"{key}[{i}]", value, unit) for i, value in enumerate(_as_list(data, key))]


def paper_profile() -> Profile:
    """The seed paper's first section: 60 m at 18 ‰, reported at its end."""
    return Profile((Section(60.0, 18.0),), (Chainage("end", 60.0),))


def default_yard() -> Profile:
    """The embedded default yard: the paper's 60 m section, the first retarder, a
    switch zone, the second retarder, and the classification track down to the
    coupling point.

    Geometry is illustrative, typical of a medium hump; replace it with a
    survey of your own yard.
    """
    return Profile.from_arrays(
        section_length_m=[60.0, 30.0, 60.0, 10.0, 40.0, 60.0, 140.0],
        section_gradient_permille=[18.0, 12.0, 8.0, 6.0, 2.0, 1.5, 1.2],
        section_extra_resistance_permille=[0.0, 0.0, 0.5, 0.0, 0.0, 0.3, 0.0],
        chainage_name=[
            "retarder_1_entry",
            "retarder_1_exit",
            "switch_1",
            "switch_2",
            "retarder_2_entry",
            "switch_3",
            "switch_4",
            "coupling_point",
        ],
        chainage_m=[60.0, 90.0, 100.0, 130.0, 160.0, 210.0, 240.0, 340.0],
    )
