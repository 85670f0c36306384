"""The suite's topics as msg_schemas/topics.yaml lists them: name (relative, so that a
namespace moves it, unless it starts with '/'), type and QoS profile. Code names a topic
from here; test/core/test_topics.py holds this table and the file to each other.
"""

from __future__ import annotations

import dataclasses

__all__ = [
    "BELT_SPEED",
    "DIAGNOSTICS",
    "FILL_RATIO",
    "MASS_FLOW",
    "MEASURED_FORCE",
    "OVERLOAD",
    "PARTICLE_SIZE",
    "PREDICTED_FORCE",
    "PREDICTION_INTERVAL",
    "STATION_NET_FORCE",
    "STATION_PATTERN",
    "STRAIN",
    "SUITE_TOPICS",
    "Topic",
]


@dataclasses.dataclass(frozen=True)
class Topic:
    """A topic of the contract: its name, ROS type and QoS profile name."""

    name: str
    type_name: str
    qos: str

    def under(self, namespace: str) -> str:
        """Its fully qualified name in ``namespace`` ('/' for none)."""
        if self.name.startswith("/"):
            return self.name
        return f"{namespace.rstrip('/')}/{self.name}"


PARTICLE_SIZE = Topic("feed/particle_size", "std_msgs/msg/Float64", "stream")
MASS_FLOW = Topic("feed/mass_flow", "std_msgs/msg/Float64", "stream")
BELT_SPEED = Topic("belt/speed", "std_msgs/msg/Float64", "stream")
PREDICTED_FORCE = Topic("model/lateral_force", "geometry_msgs/msg/WrenchStamped", "stream")
PREDICTION_INTERVAL = Topic(
    "model/lateral_force_interval", "geometry_msgs/msg/WrenchStamped", "stream"
)
FILL_RATIO = Topic("model/fill_ratio", "std_msgs/msg/Float64", "stream")
STRAIN = Topic("belt/strain", "geometry_msgs/msg/Vector3Stamped", "sensor")
MEASURED_FORCE = Topic("belt/lateral_force", "geometry_msgs/msg/WrenchStamped", "sensor")
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "stream")
OVERLOAD = Topic("supervisor/overload", "diagnostic_msgs/msg/DiagnosticStatus", "events")
STATION_PATTERN = Topic("station/pattern", "diagnostic_msgs/msg/DiagnosticStatus", "stream")
STATION_NET_FORCE = Topic("station/net_force", "geometry_msgs/msg/Vector3Stamped", "stream")
SUITE_TOPICS = (
    PARTICLE_SIZE,
    MASS_FLOW,
    BELT_SPEED,
    PREDICTED_FORCE,
    PREDICTION_INTERVAL,
    FILL_RATIO,
    STRAIN,
    MEASURED_FORCE,
    DIAGNOSTICS,
    OVERLOAD,
    STATION_PATTERN,
    STATION_NET_FORCE,
)
