"""scenario_feed node: publishes a scenario file's feed schedule, as the plant's feed
instruments would: ``feed/particle_size`` (m) and ``feed/mass_flow`` (kg/s) every
``feed_period`` from the start of the run. After the scenario's duration its last step
holds, as the simulated rig's does, until the node stops: a demo that waits for a busy
supervisor to judge the last instant never sees a feed that merely ended.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from std_msgs.msg import Float64

from pipe_conveyor_monitor.acquisition.sources.scenario import Scenario
from pipe_conveyor_monitor.core.topics import MASS_FLOW, PARTICLE_SIZE
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

__all__ = ["ScenarioFeedNode"]


class ScenarioFeedNode(Node):
    """Plays one :class:`Scenario`'s feed on its own clock, which starts at the first tick."""

    def __init__(self, scenario: Scenario, feed_period: float = 0.5, **kwargs: Any) -> None:  # noqa: ANN401
        super().__init__("scenario_feed", **kwargs)
        self.scenario = scenario
        self._start_ns: int | None = None
        self._size = self.create_publisher(Float64, PARTICLE_SIZE.name, STREAM_QOS)
        self._flow = self.create_publisher(Float64, MASS_FLOW.name, STREAM_QOS)
        self.create_timer(feed_period, self._publish)

    @property
    def elapsed(self) -> float:
        """Seconds of scenario played (0 before the first tick)."""
        if self._start_ns is None:
            return 0.0
        return (self.get_clock().now().nanoseconds - self._start_ns) / NS_PER_S

    @property
    def end_ns(self) -> int | None:
        """When (ROS time, ns) the scenario ends (None before the first tick)."""
        if self._start_ns is None:
            return None
        return self._start_ns + round(self.scenario.duration * NS_PER_S)

    @property
    def finished(self) -> bool:
        """The scenario's duration has passed."""
        return self.elapsed >= self.scenario.duration

    def _publish(self) -> None:
        if self._start_ns is None:
            self._start_ns = self.get_clock().now().nanoseconds
        step = self.scenario.feed_at(self.elapsed)
        if step is None:
            return
        self._size.publish(Float64(data=step.particle_size))
        self._flow.publish(Float64(data=step.mass_flow))
