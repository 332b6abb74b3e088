"""rclpy's message classes behind the mappings of :mod:`hump_predictor.interface`.

``to_message(value, MESSAGES)`` gives the rclpy message of a core value; the
``*_from_msg`` readers of the interface read rclpy messages as they are.
"""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hump_predictor_msgs.msg import (
    ReleaseEvent,
    SpeedEnvelope,
    SpeedMeasurement,
    TrackOccupancy,
    WindObservation,
)
from std_msgs.msg import Header

from hump_predictor.interface import (
    DIAGNOSTIC_ARRAY_TYPE,
    DIAGNOSTIC_STATUS_TYPE,
    ENVELOPE_TYPE,
    HEADER_TYPE,
    KEY_VALUE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    RELEASE_TYPE,
    ROLE_TYPES,
    TIME_TYPE,
    WIND_TYPE,
    MessageFactory,
)


def _float_array(values: np.ndarray) -> array.array[float]:
    # rclpy takes array('d') as it is; a numpy array it refuses
    return array.array("d", values)


MESSAGES = MessageFactory(
    types={
        WIND_TYPE: WindObservation,
        RELEASE_TYPE: ReleaseEvent,
        MEASUREMENT_TYPE: SpeedMeasurement,
        OCCUPANCY_TYPE: TrackOccupancy,
        ENVELOPE_TYPE: SpeedEnvelope,
        TIME_TYPE: Time,
        HEADER_TYPE: Header,
        DIAGNOSTIC_ARRAY_TYPE: DiagnosticArray,
        DIAGNOSTIC_STATUS_TYPE: DiagnosticStatus,
        KEY_VALUE_TYPE: KeyValue,
    },
    float_array=_float_array,
    byte_array=lambda code: array.array("B", code),
)
"""The rclpy classes of every type the interface maps."""

MESSAGE_CLASSES = {role: MESSAGES.types[msgtype] for role, msgtype in ROLE_TYPES.items()}
"""Role (``wind``, ``release``, ``measured_speed``, ``track_occupancy``, ``envelope``) -> its
rclpy class."""
