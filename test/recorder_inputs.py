"""What the recorder's tests feed it: a force channel, its messages and a wall clock moved
by hand.
"""

from __future__ import annotations

from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.recording.mcap_file import ChannelSpec
from pipe_conveyor_monitor.recording.message_definitions import ros2msg_definition
from pipe_conveyor_monitor.recording.qos_metadata import OfferedQos, offered_qos_profiles

__all__ = ["SECOND", "SPEC", "TOPIC", "FakeWallClock", "force"]

TOPIC = "/conveyor/belt/lateral_force"
SPEC = ChannelSpec(
    topic=TOPIC,
    type_name="geometry_msgs/msg/WrenchStamped",
    definition=ros2msg_definition("geometry_msgs/msg/WrenchStamped"),
    offered_qos=offered_qos_profiles([OfferedQos(reliability="best_effort", depth=1000)]),
)
SECOND = NS_PER_S


class FakeWallClock:
    """Wall time the test moves by hand (ns)."""

    def __init__(self) -> None:
        self.now = 1_765_000_000 * SECOND

    def __call__(self) -> int:
        return self.now


def force(value: float) -> bytes:
    message = WrenchStamped()
    message.header.frame_id = "gauge_0"
    message.wrench.force.x = value
    return serialize_message(message)
