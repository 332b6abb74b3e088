"""Yard events as the core sees them: plain values with units, no ROS types.

The ``*_from_msg`` readers take any object with the hump_predictor_msgs fields
(an rclpy message, or one read from a bag by rosbags); the other direction is in
:mod:`hump_predictor.ros.conversions`.  Times are seconds since the Unix epoch [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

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


def stamp_to_s(stamp: Any) -> float:
    """A ROS time to seconds since the epoch [s]; NaN if nanosec is not below 1e9."""
    if not 0 <= stamp.nanosec < 1_000_000_000:
        return math.nan
    return stamp.sec + stamp.nanosec * 1e-9


def wind_from_msg(msg: Any) -> WindSample:
    """WindObservation -> WindSample."""
    return WindSample(
        stamp_s=stamp_to_s(msg.header.stamp),
        anemometer_id=msg.header.frame_id,
        speed_mps=msg.speed,
        direction_from_deg=msg.direction_from,
        gust_mps=msg.gust,
    )


def release_from_msg(msg: Any) -> Release:
    """ReleaseEvent -> Release; a loading_state outside LOADING_* stays a bare int, refused
    by the predictor as bad_loading_state (never silently taken as unknown)."""
    state = int(msg.loading_state)
    loading = Loading(state) if state in {m.value for m in Loading} else state
    return Release(
        stamp_s=stamp_to_s(msg.header.stamp),
        cut_id=msg.cut_id,
        sequence=int(msg.sequence),
        speed_mps=msg.speed,
        mass_kg=msg.mass,
        wagon_count=int(msg.wagon_count),
        loading=loading,
        frontal_area_m2=msg.frontal_area,
        drag_coefficient=msg.drag_coefficient,
    )


def measurement_from_msg(msg: Any) -> Measurement:
    """SpeedMeasurement -> Measurement."""
    return Measurement(
        stamp_s=stamp_to_s(msg.header.stamp),
        cut_id=msg.cut_id,
        detector_id=msg.detector_id,
        chainage_m=msg.chainage,
        speed_mps=msg.speed,
    )
