"""Yard events as the core sees them: plain values with units, no ROS types.

Messages map to and from them in :mod:`hump_predictor.interface`.  Times are seconds since
the Unix epoch [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hump_predictor.physics.inputs import Loading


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
    loading : Loading or int
        An int only for a received loading_state outside LOADING_*; refused.
    frontal_area_m2 : float
        Override [m^2]; NaN means use the configured value.
    drag_coefficient : float
        Override [-]; NaN means use the configured value.
    destination_track : str
        The classification track the cut is routed to.  A later release of the same cut_id
        with a higher sequence and another track re-routes the cut.
    """

    stamp_s: float
    cut_id: str
    sequence: int
    speed_mps: float
    mass_kg: float
    wagon_count: int
    loading: Loading | int
    frontal_area_m2: float = math.nan
    drag_coefficient: float = math.nan
    destination_track: str = ""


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


@dataclass(frozen=True)
class Occupancy:
    """One occupancy report of a classification track (track circuits or operators).

    Attributes
    ----------
    stamp_s : float
        When it was valid [s since epoch].
    track : str
        The classification track.
    free_length_m : float
        From the track's clearance point to the last standing wagon [m].
    wagons_standing : int
        Wagons standing on the track [-].
    """

    stamp_s: float
    track: str
    free_length_m: float
    wagons_standing: int
