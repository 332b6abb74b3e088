"""What a bag of the yard's topics holds: records of core values on fully qualified topics.

A record is ``(topic, time_ns, value)``: ``time_ns`` is the receive time [ns since epoch]
(the rosbag2 message timestamp) and ``value`` a core value of
:data:`hump_predictor.interface.Value`.  Topics are stored fully qualified (``/wind``), as
``ros2 bag record`` stores them; every function of :mod:`hump_predictor.bags` accepts
``wind`` and ``/wind`` alike.
"""

from __future__ import annotations

from hump_predictor.checks import InputError
from hump_predictor.interface import ROLES, TOPICS, Value

Record = tuple[str, int, Value]
"""(topic, receive time [ns since epoch], core value)."""
STORAGES = ("mcap", "sqlite3")
"""rosbag2 storage plugins: mcap (Jazzy's default) and sqlite3."""


def canonical_topic(name: str) -> str:
    """``wind`` -> ``/wind``: the fully qualified form a bag stores."""
    if not isinstance(name, str) or not name.strip("/"):
        raise InputError("topic", name, "-", "a non-empty topic name")
    return name if name.startswith("/") else f"/{name}"


DEFAULT_TOPICS = {role: canonical_topic(TOPICS[role]) for role in ROLES}
"""Role -> topic name as stored in a bag."""
