"""The blind validation's scored readings, kept by column.

A year of one hump's blind runs holds millions of scored readings.  As a list of dicts
each costs about 1.5 kB; by column (numbers in ``array('d')``, the repeated texts shared)
about 150 bytes, so the whole year stays within ``calibrate``'s memory budget.  A row is
built as a dict only when it is asked for (:meth:`Scored.iter_rows`).
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np

from hump_predictor.service.metrics import RunningMetrics

#: Text columns (the run key, its classes, the detector), in row order with the others.
TEXT = ("run", "season", "loading", "track", "route_group", "wind_class", "detector_id")
#: Every column, in the order of a row (and of validation.csv).
COLUMNS = (
    "run",
    "season",
    "loading",
    "track",
    "route_group",
    "wind_mps",
    "wind_class",
    "mass_kg",
    "release_speed_mps",
    "detector_id",
    "chainage_m",
    "measured_mps",
    "predicted_p05_mps",
    "predicted_p50_mps",
    "predicted_p95_mps",
    "error_mps",
    "inside",
    "pit",
    "crps_mps",
)
NUMBERS = tuple(c for c in COLUMNS if c not in TEXT and c != "inside")


class Scored:
    """Measured against release-time predicted speeds of the validation runs.

    One scored measurement per row: the run (``run``, its key), ``season``, ``loading``,
    ``track``, ``route_group``, ``wind_mps`` [m/s] and ``wind_class``, ``mass_kg`` [kg],
    ``release_speed_mps`` [m/s], the detector (``detector_id``) and its ``chainage_m`` [m],
    the measured and predicted P5/P50/P95 speeds and the error [m/s], whether it fell inside
    P5-P95 (``inside``), its PIT (``pit`` [-]) and CRPS (``crps_mps`` [m/s]) against the
    cut's ensemble.  A row given without a column holds NaN (a number) or "" (a text) there.

    Parameters
    ----------
    rows : iterable of mapping
        Rows to start with.
    """

    def __init__(self, rows: Iterable[Mapping[str, Any]] = ()) -> None:
        self._text: dict[str, list[str]] = {k: [] for k in TEXT}
        self._numbers: dict[str, array[float]] = {k: array("d") for k in NUMBERS}
        self._inside = array("b")
        self._shared: dict[str, str] = {}  # one object per distinct text
        for row in rows:
            self.add(row)

    def add(self, row: Mapping[str, Any]) -> None:
        """Append one scored reading."""
        for key, column in self._text.items():
            text = str(row.get(key, ""))
            column.append(self._shared.setdefault(text, text))
        for key, values in self._numbers.items():
            values.append(float(row.get(key, math.nan)))
        self._inside.append(bool(row.get("inside", False)))

    def extend(self, other: Scored) -> None:
        """Append ``other``'s rows, in order."""
        for key, column in self._text.items():
            column.extend(self._shared.setdefault(t, t) for t in other._text[key])
        for key, values in self._numbers.items():
            values.extend(other._numbers[key])
        self._inside.extend(other._inside)

    def __len__(self) -> int:
        return len(self._inside)

    def iter_rows(self) -> Iterator[dict[str, Any]]:
        """Each row as a dict, in :data:`COLUMNS` order, built as it is reached."""
        for i in range(len(self)):
            row: dict[str, Any] = {}
            for key in COLUMNS:
                if key == "inside":
                    row[key] = bool(self._inside[i])
                elif key in self._text:
                    row[key] = self._text[key][i]
                else:
                    row[key] = self._numbers[key][i]
            yield row

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Every row as a dict (built now: for a large set use :meth:`iter_rows` or
        :meth:`column`)."""
        return list(self.iter_rows())

    def column(self, key: str) -> np.ndarray:
        """One column: float64 for a number [its unit], bool for ``inside``, str for a
        text; shape (len(self),)."""
        if key == "inside":
            return np.frombuffer(self._inside, dtype=np.int8).astype(bool)
        if key in self._numbers:
            return np.array(self._numbers[key], dtype=np.float64)
        if key in self._text:
            return np.array(self._text[key], dtype=str)
        raise KeyError(key)

    def texts(self, key: str) -> list[str]:
        """A text column as it is kept (no copy of the strings)."""
        return self._text[key]

    def select(self, index: np.ndarray) -> Scored:
        """The rows at ``index`` (integer positions), in that order."""
        out = Scored()
        for key, column in self._text.items():
            out._text[key] = [column[i] for i in index]
        for key, values in self._numbers.items():
            out._numbers[key] = array("d", np.asarray(values)[index].tolist())
        out._inside = array("b", np.frombuffer(self._inside, dtype=np.int8)[index].tolist())
        return out

    def metrics(self, *keys: str) -> dict[tuple[str, ...], RunningMetrics]:
        """The metrics of the rows grouped by the values of the text columns ``keys``
        (e.g. ``"season", "loading"`` or ``"route_group"``), in sorted order."""
        groups = list(zip(*(self._text[k] for k in keys), strict=True))
        error, pit, crps = (self._numbers[k] for k in ("error_mps", "pit", "crps_mps"))
        detector = self._text["detector_id"]
        out: dict[tuple[str, ...], RunningMetrics] = {}
        for i in sorted(range(len(self)), key=groups.__getitem__):
            out.setdefault(groups[i], RunningMetrics()).add(
                error[i], bool(self._inside[i]), pit[i], crps[i], detector[i]
            )
        return out
