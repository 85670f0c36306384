"""A raw subscription that takes the message info gets message and info on every executor
here: the EventsExecutor (every node's process, the monitor's, the tests' harness) and rclpy's
single-threaded one (the DDS probes and the site benchmark).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.subscription import MessageInfo
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.executors import node_executor, with_message_info
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

pytestmark = pytest.mark.ros

EXECUTORS: dict[str, Callable[..., Executor]] = {
    "single-threaded": SingleThreadedExecutor,
    "events": node_executor,
}


@pytest.mark.parametrize("name", sorted(EXECUTORS))
def test_the_callback_gets_the_bytes_and_the_publishers_sequence_number(name: str) -> None:
    got: list[tuple[bytes, Any]] = []

    def handler(data: bytes, info: MessageInfo) -> None:
        got.append((data, info))

    with RosHarness(executor=EXECUTORS[name]) as ros:
        node = ros.node("listener")
        node.create_subscription(
            WrenchStamped, "force", with_message_info(handler), SENSOR_QOS, raw=True
        )
        publisher = ros.node("talker").create_publisher(WrenchStamped, "force", SENSOR_QOS)
        ros.spin_until(lambda: publisher.get_subscription_count() == 1, awaiting="matching")
        for _ in range(3):
            publisher.publish(WrenchStamped())
        ros.spin_until(lambda: len(got) == 3, awaiting="three messages")
    assert all(isinstance(data, bytes) for data, _ in got)
    assert [info["publication_sequence_number"] for _, info in got] == [1, 2, 3]
