"""The one mapping between hump_predictor_msgs messages and core values.

Stamps become float seconds since the epoch; every unit is already SI in both
worlds, so no value is rescaled here.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, WindObservation

from .envelope import Envelope, Status
from .events import Loading, Measurement, Release, WindSample
from .predictor import DiagnosticReport


def stamp_to_s(stamp: Time) -> float:
    """A ROS time to seconds since the epoch [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def s_to_stamp(seconds: float) -> Time:
    """Seconds since the epoch [s] to a ROS time (non-finite or negative gives 0)."""
    if not math.isfinite(seconds) or seconds < 0:
        return Time()
    sec = math.floor(seconds)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return Time(sec=min(int(sec), 2**31 - 1), nanosec=int(nanosec))


def wind_from_msg(msg: WindObservation) -> WindSample:
    """WindObservation -> WindSample."""
    return WindSample(stamp_s=stamp_to_s(msg.header.stamp), anemometer_id=msg.header.frame_id,
                      speed_mps=msg.speed, direction_from_deg=msg.direction_from,
                      gust_mps=msg.gust)


def wind_to_msg(sample: WindSample) -> WindObservation:
    """WindSample -> WindObservation."""
    msg = WindObservation()
    msg.header.stamp = s_to_stamp(sample.stamp_s)
    msg.header.frame_id = sample.anemometer_id
    msg.speed = float(sample.speed_mps)
    msg.direction_from = float(sample.direction_from_deg)
    msg.gust = float(sample.gust_mps)
    return msg


def release_from_msg(msg: ReleaseEvent) -> Release:
    """ReleaseEvent -> Release; an unknown loading_state value maps to UNKNOWN."""
    loading = Loading(msg.loading_state) if msg.loading_state in (0, 1, 2) else Loading.UNKNOWN
    return Release(stamp_s=stamp_to_s(msg.header.stamp), cut_id=msg.cut_id,
                   sequence=int(msg.sequence), speed_mps=msg.speed, mass_kg=msg.mass,
                   wagon_count=int(msg.wagon_count), loading=loading,
                   frontal_area_m2=msg.frontal_area, drag_coefficient=msg.drag_coefficient)


def release_to_msg(release: Release) -> ReleaseEvent:
    """Release -> ReleaseEvent."""
    msg = ReleaseEvent()
    msg.header.stamp = s_to_stamp(release.stamp_s)
    msg.cut_id = release.cut_id
    msg.sequence = int(release.sequence)
    msg.speed = float(release.speed_mps)
    msg.mass = float(release.mass_kg)
    msg.wagon_count = int(release.wagon_count)
    msg.loading_state = int(release.loading)
    msg.frontal_area = float(release.frontal_area_m2)
    msg.drag_coefficient = float(release.drag_coefficient)
    return msg


def measurement_from_msg(msg: SpeedMeasurement) -> Measurement:
    """SpeedMeasurement -> Measurement."""
    return Measurement(stamp_s=stamp_to_s(msg.header.stamp), cut_id=msg.cut_id,
                       detector_id=msg.detector_id, chainage_m=msg.chainage,
                       speed_mps=msg.speed)


def measurement_to_msg(measurement: Measurement) -> SpeedMeasurement:
    """Measurement -> SpeedMeasurement."""
    msg = SpeedMeasurement()
    msg.header.stamp = s_to_stamp(measurement.stamp_s)
    msg.header.frame_id = measurement.detector_id
    msg.cut_id = measurement.cut_id
    msg.detector_id = measurement.detector_id
    msg.chainage = float(measurement.chainage_m)
    msg.speed = float(measurement.speed_mps)
    return msg


def envelope_to_msg(envelope: Envelope) -> SpeedEnvelope:
    """Envelope -> SpeedEnvelope (rows P5, P50, P95 to the _p05, _p50, _p95 arrays)."""
    msg = SpeedEnvelope()
    msg.header.stamp = s_to_stamp(envelope.stamp_s)
    msg.cut_id = envelope.cut_id
    msg.chainage_name = list(envelope.chainage_name)
    msg.chainage = envelope.chainage_m.tolist()
    msg.speed_p05, msg.speed_p50, msg.speed_p95 = (row.tolist() for row in envelope.speed_mps)
    msg.time_p05, msg.time_p50, msg.time_p95 = (row.tolist() for row in envelope.time_s)
    msg.energy_p05, msg.energy_p50, msg.energy_p95 = (row.tolist() for row in envelope.energy_j)
    msg.arrival_probability = envelope.arrival_probability.tolist()
    msg.wind_along_track = float(envelope.wind_along_track_mps)
    msg.coupling_speed_limit = float(envelope.coupling_speed_limit_mps)
    msg.coupling_overspeed_probability = float(envelope.coupling_overspeed_probability)
    msg.retarder_energy_p50 = float(envelope.retarder_energy_p50_j)
    msg.retarder_energy_p95 = float(envelope.retarder_energy_p95_j)
    msg.catch_up_gap_p05 = float(envelope.catch_up_gap_p05_s)
    msg.season = envelope.season
    msg.calibration_id = envelope.calibration_id
    msg.samples = int(envelope.samples)
    msg.status = int(envelope.status)
    return msg


def envelope_from_msg(msg: SpeedEnvelope) -> Envelope:
    """SpeedEnvelope -> Envelope."""
    return Envelope(
        cut_id=msg.cut_id,
        stamp_s=stamp_to_s(msg.header.stamp),
        chainage_name=tuple(msg.chainage_name),
        chainage_m=np.asarray(msg.chainage, dtype=float),
        speed_mps=np.array([msg.speed_p05, msg.speed_p50, msg.speed_p95], dtype=float),
        time_s=np.array([msg.time_p05, msg.time_p50, msg.time_p95], dtype=float),
        energy_j=np.array([msg.energy_p05, msg.energy_p50, msg.energy_p95], dtype=float),
        arrival_probability=np.asarray(msg.arrival_probability, dtype=float),
        wind_along_track_mps=msg.wind_along_track,
        coupling_speed_limit_mps=msg.coupling_speed_limit,
        coupling_overspeed_probability=msg.coupling_overspeed_probability,
        retarder_energy_p50_j=msg.retarder_energy_p50,
        retarder_energy_p95_j=msg.retarder_energy_p95,
        catch_up_gap_p05_s=msg.catch_up_gap_p05,
        season=msg.season,
        calibration_id=msg.calibration_id,
        samples=int(msg.samples),
        status=Status(int(msg.status)),
    )


_LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN,
           "ERROR": DiagnosticStatus.ERROR, "STALE": DiagnosticStatus.STALE}


def diagnostics_to_msg(reports: list[DiagnosticReport], stamp_s: float, node_name: str,
                       hardware_id: str) -> DiagnosticArray:
    """Diagnostic reports -> DiagnosticArray, one status named '<node>: <report>' each."""
    msg = DiagnosticArray()
    msg.header.stamp = s_to_stamp(stamp_s)
    for report in reports:
        status = DiagnosticStatus()
        status.level = _LEVELS[report.level]
        status.name = f"{node_name}: {report.name}"
        status.message = report.message
        status.hardware_id = hardware_id
        status.values = [KeyValue(key=k, value=v) for k, v in report.values.items()]
        msg.status.append(status)
    return msg
