"""A test node that records what a strain_sensor node publishes, per gauge, by stamp."""

from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.client import Client
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.nodes.messages import stamp_ns
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode

__all__ = ["SensorProbe", "stamp_ns"]


class SensorProbe:
    """Records belt/lateral_force, belt/strain and the sensor's /diagnostics statuses; feeds
    feed/* for the simulated rig; calls ~/tare.
    """

    def __init__(self, ros: RosHarness) -> None:
        self.ros = ros
        self.node: Node = ros.node("sensor_probe")
        self.forces: list[WrenchStamped] = []
        self.strains: list[Vector3Stamped] = []
        self.statuses: list[DiagnosticStatus] = []
        self._subscriptions = [
            self.node.create_subscription(
                WrenchStamped, "belt/lateral_force", self.forces.append, SENSOR_QOS
            ),
            self.node.create_subscription(
                Vector3Stamped, "belt/strain", self.strains.append, SENSOR_QOS
            ),
            self.node.create_subscription(
                DiagnosticArray, "/diagnostics", self._on_diagnostics, STREAM_QOS
            ),
        ]
        self._size = self.node.create_publisher(Float64, "feed/particle_size", STREAM_QOS)
        self._flow = self.node.create_publisher(Float64, "feed/mass_flow", STREAM_QOS)
        self._tare: Client[Trigger.Request, Trigger.Response] = self.node.create_client(
            Trigger, "/strain_sensor/tare"
        )

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        self.statuses.extend(s for s in message.status if s.name.startswith("/strain_sensor:"))

    def start(
        self, *overrides: Parameter[Any], feed: tuple[float, float] | None = None
    ) -> StrainSensorNode:
        """Create the sensor node; with ``feed`` (m, kg/s) deliver it before the first sample."""
        node = StrainSensorNode(context=self.ros.context, parameter_overrides=list(overrides))
        if feed is not None:
            self.ros.spin_until(
                lambda: (
                    self._size.get_subscription_count() > 0
                    and self._flow.get_subscription_count() > 0
                ),
                awaiting="the sensor subscribed to the feed",
            )
            self.feed(*feed)
        return self.ros.add(node)

    def feed(self, size: float, flow: float) -> None:
        """Publish a particle size (m) and mass flow (kg/s)."""
        self._size.publish(Float64(data=size))
        self._flow.publish(Float64(data=flow))

    def force_series(self, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """(seconds since the first force stamp of any gauge, force N) of one gauge."""
        origin = min(stamp_ns(m) for m in self.forces)
        mine = [m for m in self.forces if m.header.frame_id == frame]
        times = np.array([(stamp_ns(m) - origin) / NS_PER_S for m in mine])
        return times, np.array([m.wrench.force.x for m in mine])

    def wait_for_force_stamps(self, seconds: float) -> None:
        """Until forces span ``seconds`` of acquisition time."""

        def spanned() -> bool:
            stamps = [stamp_ns(m) for m in self.forces]
            return bool(stamps) and (max(stamps) - min(stamps)) >= seconds * NS_PER_S

        self.ros.spin_until(spanned, awaiting=f"{seconds} s of forces", timeout_s=seconds + 10.0)

    def wait_for_status(self, frame: str, level: Level, containing: str = "") -> DiagnosticStatus:
        """The first status of ``frame`` at ``level`` whose message contains ``containing``."""

        def matching() -> list[DiagnosticStatus]:
            return [
                s
                for s in self.statuses
                if s.name.endswith(f"gauge {frame}")
                and s.level == bytes([int(level)])
                and containing in s.message
            ]

        self.ros.spin_until(
            lambda: bool(matching()), awaiting=f"{frame} {level.name} {containing!r}"
        )
        return matching()[0]

    def tare(self) -> Trigger.Response:
        """Call ~/tare and wait for the answer."""
        self.ros.spin_until(self._tare.service_is_ready, awaiting="the tare service")
        future = self._tare.call_async(Trigger.Request())
        self.ros.spin_until(future.done, awaiting="the tare answer")
        response = future.result()
        assert response is not None
        return response
