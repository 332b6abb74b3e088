"""rclpy QoS profiles of the yard topics, made from the plain data of
:data:`hump_predictor.interface.QOS`."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hump_predictor.interface import QOS, TopicQos


def qos_profile(qos: TopicQos) -> QoSProfile:
    """The rclpy profile of ``qos``: KEEP_LAST ``depth``, the policies by name."""
    profile = QoSProfile(
        reliability=ReliabilityPolicy[qos.reliability.name],
        history=HistoryPolicy.KEEP_LAST,
        depth=qos.depth,
        durability=DurabilityPolicy[qos.durability.name],
    )
    if qos.deadline_s is not None:
        profile.deadline = Duration(nanoseconds=round(qos.deadline_s * 1e9))
    return profile


PROFILES = {role: qos_profile(qos) for role, qos in QOS.items()}
"""Role (a key of :data:`hump_predictor.interface.TOPICS`) -> its rclpy QoSProfile."""
