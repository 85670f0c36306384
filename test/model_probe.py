"""A test node that feeds a lateral_force_model node and records what it publishes."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

RATED_FLOW = 600 / 3.6  # kg/s


class ModelProbe:
    """Publishes feed/* and belt/speed in ``namespace``; records model/* and the model's
    own /diagnostics statuses (matched by the node's fully qualified name).
    """

    def __init__(self, ros: RosHarness, namespace: str = "/") -> None:
        self.ros = ros
        self.node: Node = ros.node("model_probe", namespace=namespace)
        prefix = namespace.rstrip("/")
        self.status_name = f"{prefix}/lateral_force_model: lateral force prediction"
        self.forces: list[WrenchStamped] = []
        self.intervals: list[WrenchStamped] = []
        self.fill_ratios: list[float] = []
        self.statuses: list[DiagnosticStatus] = []
        self._size = self.node.create_publisher(Float64, "feed/particle_size", STREAM_QOS)
        self._flow = self.node.create_publisher(Float64, "feed/mass_flow", STREAM_QOS)
        self._speed = self.node.create_publisher(Float64, "belt/speed", STREAM_QOS)
        self._subscriptions = [
            self.node.create_subscription(
                WrenchStamped, "model/lateral_force", self.forces.append, STREAM_QOS
            ),
            self.node.create_subscription(
                WrenchStamped, "model/lateral_force_interval", self.intervals.append, STREAM_QOS
            ),
            self.node.create_subscription(
                Float64, "model/fill_ratio", lambda m: self.fill_ratios.append(m.data), STREAM_QOS
            ),
            self.node.create_subscription(
                DiagnosticArray, "/diagnostics", self._on_diagnostics, STREAM_QOS
            ),
        ]

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        self.statuses.extend(s for s in message.status if s.name == self.status_name)

    def wait_for_model(self) -> None:
        """Until the model and the probe have matched on every topic between them."""
        publishers = (self._size, self._flow, self._speed)
        self.ros.spin_until(
            lambda: (
                all(p.get_subscription_count() > 0 for p in publishers)
                and all(s.get_publisher_count() > 0 for s in self._subscriptions)
            ),
            awaiting="the model node and the probe to match on every topic",
        )

    def feed(
        self, *, size: float | None = None, flow: float | None = None, speed: float | None = None
    ) -> None:
        for publisher, value in ((self._flow, flow), (self._speed, speed), (self._size, size)):
            if value is not None:
                publisher.publish(Float64(data=value))

    def wait_for_forces(self, count: int) -> WrenchStamped:
        self.ros.spin_until(
            lambda: len(self.forces) >= count, awaiting=f"{count} force prediction(s)"
        )
        return self.forces[-1]

    def wait_for_status(self, level: Level, message_start: str = "") -> DiagnosticStatus:
        def newest_matches() -> bool:
            return (
                bool(self.statuses)
                and self.statuses[-1].level[0] == level
                and (self.statuses[-1].message.startswith(message_start))
            )

        self.ros.spin_until(
            newest_matches, awaiting=f"a {level.name} status starting {message_start!r}"
        )
        return self.statuses[-1]

    def wait_for_more_statuses(self, count: int) -> None:
        target = len(self.statuses) + count
        self.ros.spin_until(
            lambda: len(self.statuses) >= target, awaiting=f"{count} more diagnostics reports"
        )


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}
