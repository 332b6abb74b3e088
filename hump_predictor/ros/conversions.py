"""Core values to hump_predictor_msgs and diagnostic_msgs messages.

The other direction, message to core value, is in :mod:`hump_predictor.service.events`
(``*_from_msg``): it only reads fields, so it serves rclpy messages and the
messages of a bag read with rosbags alike, without ROS.  Stamps are float
seconds since the epoch; every unit is SI in both worlds, so nothing is rescaled.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, WindObservation

from hump_predictor.service.envelope import Envelope
from hump_predictor.service.events import Measurement, Release, WindSample
from hump_predictor.service.predictor import DiagnosticReport


def s_to_stamp(seconds: float) -> Time:
    """Seconds since the epoch [s] to a ROS time (non-finite or negative gives 0)."""
    if not math.isfinite(seconds) or seconds < 0:
        return Time()
    sec = math.floor(seconds)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return Time(sec=min(int(sec), 2**31 - 1), nanosec=int(nanosec))


def wind_to_msg(sample: WindSample) -> WindObservation:
    """WindSample -> WindObservation."""
    msg = WindObservation()
    msg.header.stamp = s_to_stamp(sample.stamp_s)
    msg.header.frame_id = sample.anemometer_id
    msg.speed = float(sample.speed_mps)
    msg.direction_from = float(sample.direction_from_deg)
    msg.gust = float(sample.gust_mps)
    return msg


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


_LEVELS = {
    "OK": DiagnosticStatus.OK,
    "WARN": DiagnosticStatus.WARN,
    "ERROR": DiagnosticStatus.ERROR,
    "STALE": DiagnosticStatus.STALE,
}


def diagnostics_to_msg(
    reports: list[DiagnosticReport], stamp_s: float, node_name: str, hardware_id: str
) -> DiagnosticArray:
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
