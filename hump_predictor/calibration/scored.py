"""The blind validation's scored readings, kept by column.

A year of one hump's blind runs holds millions of scored readings.  As a list of dicts
each costs about 1.5 kB; by column about 120 bytes (the numbers in ``array('d')``, each
text a 4-byte code into its column's distinct texts), so the whole year stays within
``calibrate``'s memory budget.  A row is built as a dict only when it is asked for
(:meth:`Scored.iter_rows`).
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
        # a text column is kept as codes into its distinct values (a run key once per run)
        self._codes: dict[str, array[int]] = {k: array("i") for k in TEXT}
        self._values: dict[str, list[str]] = {k: [] for k in TEXT}
        self._index: dict[str, dict[str, int]] = {k: {} for k in TEXT}
        self._numbers: dict[str, array[float]] = {k: array("d") for k in NUMBERS}
        self._inside = array("b")
        for row in rows:
            self.add(row)

    def _code(self, key: str, text: str) -> int:
        index = self._index[key]
        code = index.get(text)
        if code is None:
            code = index[text] = len(self._values[key])
            self._values[key].append(text)
        return code

    def add(self, row: Mapping[str, Any]) -> None:
        """Append one scored reading."""
        for key, codes in self._codes.items():
            codes.append(self._code(key, str(row.get(key, ""))))
        for key, values in self._numbers.items():
            values.append(float(row.get(key, math.nan)))
        self._inside.append(bool(row.get("inside", False)))

    def extend(self, other: Scored) -> None:
        """Append ``other``'s rows, in order."""
        for key, codes in self._codes.items():
            mapping = np.array([self._code(key, t) for t in other._values[key]], dtype=np.int32)
            theirs = np.frombuffer(other._codes[key], dtype=np.int32)
            codes.frombytes(mapping[theirs].tobytes() if theirs.size else b"")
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
                elif key in self._codes:
                    row[key] = self._values[key][self._codes[key][i]]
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
        if key in self._codes:
            return np.array(self._values[key], dtype=str)[self._codes_of(key)]
        raise KeyError(key)

    def texts(self, key: str) -> list[str]:
        """A text column as a list (each distinct text one object)."""
        values = self._values[key]
        return [values[c] for c in self._codes[key]]

    def _codes_of(self, key: str) -> np.ndarray:
        return np.frombuffer(self._codes[key], dtype=np.int32)

    def metrics(self, *keys: str) -> dict[tuple[str, ...], RunningMetrics]:
        """The metrics of the rows grouped by the values of the text columns ``keys``
        (e.g. ``"season", "loading"`` or ``"route_group"``), in sorted order."""
        # each text's rank among its column's distinct texts: sorting the ranks sorts the texts
        ranks = []
        for key in keys:
            values = self._values[key]
            rank = np.empty(len(values), dtype=np.int64)
            rank[np.argsort(np.array(values, dtype=object), kind="stable")] = np.arange(
                len(values)
            )
            ranks.append(rank[self._codes_of(key)] if len(values) else np.zeros(0, np.int64))
        order = np.lexsort(ranks[::-1]) if keys else np.arange(len(self))
        error, pit, crps = (self._numbers[k] for k in ("error_mps", "pit", "crps_mps"))
        detector = self._values["detector_id"]
        detector_codes = self._codes["detector_id"]
        codes = [self._codes[k] for k in keys]
        out: dict[tuple[str, ...], RunningMetrics] = {}
        for i in order.tolist():
            group = tuple(self._values[k][c[i]] for k, c in zip(keys, codes, strict=True))
            out.setdefault(group, RunningMetrics()).add(
                error[i], bool(self._inside[i]), pit[i], crps[i], detector[detector_codes[i]]
            )
        return out
