"""Input checks shared by every entry point of the core.

Each check raises :class:`InputError`, whose message names the field, the value
given, its unit and what was expected, so that an operator can fix a YAML file
or a message without reading code.  The checks run once, where values enter the
core (dataclass construction, CLI flags, node parameters); the integrators
trust their inputs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import SupportsFloat, SupportsIndex

import yaml

# |x| below this [‰], in a field that expects per mille, almost certainly is a
# ratio (0.018 typed for 18 permille): the paper's "18 vs 0.018" warning.
RATIO_SUSPECT_PERMILLE = 0.1
# What float() converts; float and int first because the protocol checks are slow (~4 us).
_NUMBER = float | int | SupportsFloat | SupportsIndex
EXIT_INPUT_ERROR = 2
"""Exit status of a command that refused an input (an :class:`InputError` or an OSError)."""


class InputError(ValueError):
    """An input that is out of its domain, named with its unit.

    Attributes
    ----------
    field : str
        Name of the offending field, as the user wrote it.
    value : object
        The rejected value.
    unit : str
        The unit the field is expressed in ("-" when dimensionless).
    expected : str
        What would have been accepted.
    """

    def __init__(self, field: str, value: object, unit: str, expected: str) -> None:
        self.field = field
        self.value = value
        self.unit = unit
        self.expected = expected
        super().__init__(f"{field} = {value!r} [{unit}] rejected: expected {expected}")


def finite(field: str, value: object, unit: str) -> float:
    """Return ``value`` as float if it is a finite real number.

    Parameters
    ----------
    field : str
        Field name for the error message.
    value : object
        Value to check, in ``unit``; anything (a YAML or message field), since
        refusing what is not a number is this function's job.
    unit : str
        Unit of ``value``.

    Returns
    -------
    float
        The value, converted to float, in ``unit``.
    """
    if isinstance(value, bool | str | bytes):
        raise InputError(field, value, unit, f"a finite number, not a {type(value).__name__}")
    if not isinstance(value, _NUMBER):
        raise InputError(field, value, unit, "a finite number")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, unit, "a finite number") from None
    if not math.isfinite(number):
        raise InputError(field, value, unit, "a finite number")
    return number


def in_range(
    field: str,
    value: object,
    unit: str,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
) -> float:
    """Return ``value`` if it is finite and within ``[low, high]``.

    Parameters
    ----------
    field, unit : str
        Name and unit for the error message.
    value : object
        Value to check, in ``unit``; see :func:`finite`.
    low, high : float or None
        Inclusive bounds in ``unit``; None means unbounded.
    low_open : bool
        Make the lower bound exclusive (for strictly positive quantities).

    Returns
    -------
    float
        The checked value, in ``unit``.
    """
    number = finite(field, value, unit)
    below = low is not None and (number <= low if low_open else number < low)
    above = high is not None and number > high
    if below or above:
        left = "(" if low_open else "["
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise InputError(field, value, unit, f"a value in {left}{lo}, {hi}] {unit}")
    return number


def permille(field: str, value: object, low: float, high: float) -> float:
    """Check a gradient or resistance given in per mille and return it.

    A non-zero magnitude below 0.1 permille is refused as a probable ratio,
    since 0.018 where 18 permille is meant would make a steep hump flat.

    Parameters
    ----------
    field : str
        Field name; by convention it ends in ``_permille``.
    value : object
        The value in per mille [‰]; see :func:`finite`.
    low, high : float
        Plausible inclusive range [‰].

    Returns
    -------
    float
        The checked value in per mille [‰].
    """
    number = finite(field, value, "permille")
    if 0.0 < abs(number) < RATIO_SUSPECT_PERMILLE:
        raise InputError(
            field,
            value,
            "permille",
            f"per mille, not a ratio: {number:g} looks like {number * 1000:g} permille "
            f"given as a ratio; use a value in [{low:g}, {high:g}] permille",
        )
    return in_range(field, number, "permille", low, high)


def read_yaml(field: str, path: str | Path) -> object:
    """The content of a YAML file.

    Parameters
    ----------
    field : str
        Field named by the error when the file cannot be read or parsed.
    path : str or Path
        The file.

    Returns
    -------
    object
        What ``yaml.safe_load`` makes of the text (mapping, list, scalar or None),
        unchecked: the caller validates it.

    Raises
    ------
    InputError
        On ``field``, when the file is unreadable or not valid YAML.
    """
    try:
        return yaml.safe_load(Path(path).read_text())
    except OSError as err:
        raise InputError(
            field, str(path), "file", f"a readable YAML file ({err.strerror})"
        ) from None
    except yaml.YAMLError as err:
        raise InputError(field, str(path), "file", f"valid YAML ({err})") from None
