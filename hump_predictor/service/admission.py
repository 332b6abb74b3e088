"""Admission: what a release or a measured speed must satisfy before the service uses it.

Each check returns a :class:`Refusal` (the diagnostics key and a sentence naming the field,
its value and what was expected, in the field's unit) or ``None``; nothing here raises.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from hump_predictor.physics.inputs import MAX_MASS_KG, MAX_SPEED_MPS, MIN_MASS_KG, Loading
from hump_predictor.service.events import Measurement, Occupancy, Release

MAX_CUT_ID_LENGTH = 64
MAX_WAGONS = 200
# A release may override the configured frontal area and drag coefficient within the ranges
# of vehicle.frontal_area_m2 and vehicle.drag_coefficient.
FRONTAL_AREA_RANGE_M2 = (1.0, 30.0)
DRAG_COEFFICIENT_RANGE = (0.1, 5.0)
ID_RULE = f"expected 1-{MAX_CUT_ID_LENGTH} printable characters, not all blank"


class Refusal(NamedTuple):
    """Why an input was refused.

    Attributes
    ----------
    reason : str
        The diagnostics key (``bad_speed``, ``duplicate``, ...).
    detail : str
        The field, its value and what was expected, with the unit, for the log.
    """

    reason: str
    detail: str


def check_release(
    r: Release,
    now_s: float,
    future_tolerance_s: float,
    max_age_s: float,
    tracks: Sequence[str],
) -> Refusal | None:
    """The first problem of a release, or None.

    Parameters
    ----------
    r : Release
    now_s : float
        Receive time [s since the epoch].
    future_tolerance_s : float
        Largest accepted stamp ahead of ``now_s`` [s].
    max_age_s : float
        Largest accepted age of the stamp at ``now_s`` [s]; 0 = no limit.
    tracks : sequence of str
        The yard's classification tracks, one of which ``destination_track`` must be.
    """
    if not good_id(r.cut_id):
        return Refusal("bad_cut_id", f"cut_id = {shown(r.cut_id)}: {ID_RULE}")
    refusal = _numbers(("speed", r.speed_mps, "m/s"), ("mass", r.mass_kg, "kg"))
    refusal = refusal or _stamp(r.stamp_s, now_s, future_tolerance_s)
    if refusal:
        return refusal
    if max_age_s > 0 and r.stamp_s < now_s - max_age_s:
        return Refusal(
            "old_stamp",
            f"stamp {now_s - r.stamp_s:.3f} s old when received: expected at most "
            f"release.max_age_s = {max_age_s:g} s",
        )
    if not isinstance(r.loading, Loading):
        return Refusal(
            "bad_loading_state",
            f"loading_state = {r.loading}: expected 0 (unknown), 1 (empty) or 2 (loaded)",
        )
    if not 0 < r.speed_mps <= MAX_SPEED_MPS:
        return Refusal(
            "bad_speed", f"speed = {r.speed_mps:g} m/s: expected (0, {MAX_SPEED_MPS:g}] m/s"
        )
    if not MIN_MASS_KG <= r.mass_kg <= MAX_MASS_KG:
        hint = " (tonnes given as kg?)" if MIN_MASS_KG <= r.mass_kg * 1000 <= MAX_MASS_KG else ""
        return Refusal(
            "bad_mass",
            f"mass = {r.mass_kg:g} kg: expected [{MIN_MASS_KG:g}, {MAX_MASS_KG:g}] kg{hint}",
        )
    if not 1 <= r.wagon_count <= MAX_WAGONS:
        return Refusal(
            "bad_wagon_count", f"wagon_count = {r.wagon_count}: expected 1-{MAX_WAGONS}"
        )
    low, high = FRONTAL_AREA_RANGE_M2
    if not (math.isnan(r.frontal_area_m2) or low <= r.frontal_area_m2 <= high):
        return Refusal(
            "bad_frontal_area",
            f"frontal_area = {r.frontal_area_m2:g} m^2: expected [{low:g}, {high:g}] m^2, or NaN "
            "for the configured value",
        )
    low, high = DRAG_COEFFICIENT_RANGE
    if not (math.isnan(r.drag_coefficient) or low <= r.drag_coefficient <= high):
        return Refusal(
            "bad_drag_coefficient",
            f"drag_coefficient = {r.drag_coefficient:g}: expected [{low:g}, {high:g}], or NaN "
            "for the configured value",
        )
    if r.destination_track not in tracks:
        return Refusal(
            "unknown_track",
            f"destination_track = {shown(r.destination_track)}: expected one of the yard's "
            f"tracks {list(tracks)}",
        )
    return None


def check_measurement(m: Measurement, route_length_m: float) -> Refusal | None:
    """The first problem of a measured speed, or None.

    Parameters
    ----------
    m : Measurement
    route_length_m : float
        Length of the route from the release point [m]; the detector must lie on it.
    """
    if not good_id(m.cut_id):
        return Refusal("bad_cut_id", f"cut_id = {shown(m.cut_id)}: {ID_RULE}")
    if not good_id(m.detector_id):
        return Refusal("bad_detector_id", f"detector_id = {shown(m.detector_id)}: {ID_RULE}")
    refusal = _numbers(
        ("stamp", m.stamp_s, "s since the epoch"),
        ("chainage", m.chainage_m, "m"),
        ("speed", m.speed_mps, "m/s"),
    )
    if refusal:
        return refusal
    if not 0 <= m.speed_mps <= MAX_SPEED_MPS:
        return Refusal(
            "bad_speed", f"speed = {m.speed_mps:g} m/s: expected [0, {MAX_SPEED_MPS:g}] m/s"
        )
    if not 0 < m.chainage_m <= route_length_m:
        return Refusal(
            "bad_chainage",
            f"chainage = {m.chainage_m:g} m: expected (0, {route_length_m:g}] m from the release "
            "point",
        )
    return None


def _numbers(*fields: tuple[str, float, str]) -> Refusal | None:
    """``non_finite`` for the first (name, value, unit) whose value is not a finite number."""
    for name, value, unit in fields:
        if not math.isfinite(value):
            return Refusal("non_finite", f"{name} = {value} {unit}: expected a finite number")
    return None


def _stamp(stamp_s: float, now_s: float, future_tolerance_s: float) -> Refusal | None:
    """A stamp [s since the epoch] that is not finite, not after the epoch, or too far ahead
    of ``now_s`` (more than ``future_tolerance_s`` [s], release.future_tolerance_s)."""
    if not math.isfinite(stamp_s) or stamp_s <= 0:
        expected = "a time after the epoch" if math.isfinite(stamp_s) else "a finite number"
        unit = "s" if math.isfinite(stamp_s) else "s since the epoch"
        return Refusal("non_finite", f"stamp = {stamp_s} {unit}: expected {expected}")
    if stamp_s > now_s + future_tolerance_s:
        return Refusal(
            "future_stamp",
            f"stamp {stamp_s - now_s:.3f} s ahead of the node's clock: expected at most "
            f"release.future_tolerance_s = {future_tolerance_s:g} s",
        )
    return None


def shown(text: object) -> str:
    """A received id for a log line: quoted, and cut short when huge."""
    text_repr = repr(text)
    if len(text_repr) <= 80:
        return text_repr
    return f"{text_repr[:60]}... ({len(str(text))} characters)"


def good_id(text: object) -> bool:
    """A cut or detector id: a printable, non-blank string of at most MAX_CUT_ID_LENGTH."""
    return (
        isinstance(text, str)
        and bool(text.strip())
        and len(text) <= MAX_CUT_ID_LENGTH
        and text.isprintable()
    )


def check_occupancy(
    o: Occupancy, now_s: float, future_tolerance_s: float, usable_length_m: dict[str, float]
) -> Refusal | None:
    """The first problem of an occupancy report, or None.

    Parameters
    ----------
    o : Occupancy
    now_s : float
        Receive time [s since the epoch].
    future_tolerance_s : float
        Largest accepted stamp ahead of ``now_s`` [s].
    usable_length_m : dict of str to float
        Each track's length from its clearance point to its end [m].
    """
    if o.track not in usable_length_m:
        return Refusal(
            "unknown_track", f"track = {shown(o.track)}: expected one of {list(usable_length_m)}"
        )
    refusal = _numbers(("free_length", o.free_length_m, "m"))
    refusal = refusal or _stamp(o.stamp_s, now_s, future_tolerance_s)
    if refusal:
        return refusal
    length = usable_length_m[o.track]
    if not 0.0 <= o.free_length_m <= length + 1.0:
        return Refusal(
            "bad_free_length",
            f"free_length = {o.free_length_m:g} m: expected [0, {length:g}] m, track "
            f"{o.track}'s length from its clearance point",
        )
    return None
