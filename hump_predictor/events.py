"""Yard events as the core sees them: plain values with units, no ROS types.

:mod:`hump_predictor.conversions` maps the hump_predictor_msgs messages to and
from these.  Times are seconds since the Unix epoch [s] (the message stamps).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class Loading(enum.IntEnum):
    """Loading state; values equal ReleaseEvent.LOADING_* constants."""

    UNKNOWN = 0
    EMPTY = 1
    LOADED = 2

    @property
    def label(self) -> str:
        """``unknown``, ``empty`` or ``loaded``."""
        return self.name.lower()


@dataclass(frozen=True)
class WindSample:
    """One anemometer observation.

    Attributes
    ----------
    stamp_s : float
        Measurement time [s since epoch].
    anemometer_id : str
    speed_mps : float
        Mean wind speed [m/s], >= 0.
    direction_from_deg : float
        Direction the wind blows from, clockwise from true north [deg].
    gust_mps : float
        Gust speed [m/s]; NaN when the sensor gives none.
    """

    stamp_s: float
    anemometer_id: str
    speed_mps: float
    direction_from_deg: float
    gust_mps: float = math.nan


@dataclass(frozen=True)
class Release:
    """One cut released over the crest.

    Attributes
    ----------
    stamp_s : float
        Time the cut passed the release point [s since epoch].
    cut_id : str
    sequence : int
        Increasing per release source.
    speed_mps : float
        Release speed [m/s].
    mass_kg : float
        Cut mass [kg].
    wagon_count : int
    loading : Loading
    frontal_area_m2 : float
        Override [m^2]; NaN means use the configured value.
    drag_coefficient : float
        Override [-]; NaN means use the configured value.
    """

    stamp_s: float
    cut_id: str
    sequence: int
    speed_mps: float
    mass_kg: float
    wagon_count: int
    loading: Loading
    frontal_area_m2: float = math.nan
    drag_coefficient: float = math.nan


@dataclass(frozen=True)
class Measurement:
    """A downstream detector seeing a cut.

    Attributes
    ----------
    stamp_s : float
        Detection time [s since epoch].
    cut_id, detector_id : str
    chainage_m : float
        Detector position [m from the release point].
    speed_mps : float
        Measured speed [m/s].
    """

    stamp_s: float
    cut_id: str
    detector_id: str
    chainage_m: float
    speed_mps: float
