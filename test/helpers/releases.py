"""Releases for the tests: one builder, with the defaults most tests want."""

from __future__ import annotations

from hump_predictor.physics.inputs import Loading
from hump_predictor.service.events import Release

# A loaded one-wagon cut of 68 t released at 0.8 m/s to track 3 of the default yard.
DEFAULTS: dict[str, object] = {
    "speed_mps": 0.8,
    "mass_kg": 68_000.0,
    "wagon_count": 1,
    "loading": Loading.LOADED,
    "destination_track": "3",
}


def release(sequence: int, stamp_s: float, /, **fields: object) -> Release:
    """Release number ``sequence`` at ``stamp_s`` [s since epoch], cut id ``C<sequence>``.

    ``fields`` override any field of :class:`Release` (``cut_id``, ``mass_kg`` [kg],
    ``loading``, even ``stamp_s``, ...).
    """
    values = {"stamp_s": stamp_s, "cut_id": f"C{sequence}", **DEFAULTS, **fields}
    return Release(sequence=sequence, **values)  # type: ignore[arg-type]
