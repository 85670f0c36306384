"""The node's ROS time, kept out of other nodes' hands.

- ``use_sim_time`` is fixed at start-up: a ``ros2 param set ... use_sim_time`` at run time
  is refused by name (switching a wall-clock supervisor to a simulated clock nobody
  publishes would freeze its heartbeat and blind its staleness checks).
- A ``/clock`` message whose time is no time (negative seconds, nanoseconds of a second or
  more) is refused and counted instead of ending the node (rclpy raises on it inside the
  executor); the node's clock keeps the last good time. Jumps of a valid clock are
  detection's to handle.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pipe_conveyor_monitor.core.units import NS_PER_S

__all__ = ["ClockRefusals", "guard_ros_time"]

CLOCK_TOPIC = "/clock"
LOG_THROTTLE_S = 5.0


def clock_problem(message: Clock) -> str | None:
    """Why a /clock message is no time (None: it is one)."""
    sec, nanosec = int(message.clock.sec), int(message.clock.nanosec)
    if sec < 0:
        return f"time {sec} s is negative"
    if nanosec >= NS_PER_S:
        return f"nanoseconds {nanosec} are not below one second"
    return None


class ClockRefusals:
    """The /clock messages refused so far; ``on_refused`` hears each with its reason."""

    def __init__(self, on_refused: Callable[[str], None]) -> None:
        self.count = 0
        self._on_refused = on_refused

    def refuse(self, reason: str) -> None:
        self.count += 1
        self._on_refused(reason)


def _refuse_use_sim_time(changed: list[Parameter[Any]]) -> SetParametersResult:
    if any(parameter.name == "use_sim_time" for parameter in changed):
        return SetParametersResult(
            successful=False,
            reason="use_sim_time is read-only at run time: restart the node with the value",
        )
    return SetParametersResult(successful=True)


def guard_ros_time(node: Node, on_refused: Callable[[str], None] | None = None) -> ClockRefusals:
    """Make ``use_sim_time`` read-only at run time and screen the node's /clock messages;
    each refusal goes to ``on_refused``, or without one is logged (at most every 5 s, with
    the count). Call from the node's constructor, before an executor takes it.
    """

    def refused(reason: str) -> None:
        if on_refused is not None:
            on_refused(reason)
            return
        node.get_logger().warning(
            f"refused a /clock message: {reason} ({refusals.count} so far)",
            throttle_duration_sec=LOG_THROTTLE_S,
        )

    refusals = ClockRefusals(refused)
    node.add_on_set_parameters_callback(_refuse_use_sim_time)
    for subscription in node.subscriptions:
        if subscription.topic_name != CLOCK_TOPIC:
            continue
        take_time = cast(
            Callable[[Clock], None], subscription.callback
        )  # rclpy's own: one argument

        def screened(message: Clock, take_time: Callable[[Clock], None] = take_time) -> None:
            problem = clock_problem(message)
            if problem is None:
                take_time(message)
            else:
                refusals.refuse(problem)

        subscription.callback = screened
    return refusals
