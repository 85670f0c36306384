"""A publisher in a process of its own that floods ``<namespace>/belt/lateral_force`` (best
effort) faster than a recorder can take it: 5 messages 20 ms apart, ``count`` as fast as it
can, a 1 s pause for the recorder to drain, then 5 more 20 ms apart, so that the first and
the last are surely taken (the pauses are the flood's shape). Once it has matched a
subscriber it prints ``matched`` and starts at the line ``go`` on its standard input: the
caller sends it when its subscription has matched this publisher too. Prints the number
published.

    python test/flood_publisher.py NAMESPACE COUNT
"""

from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

MARKERS = 5


def main() -> None:
    namespace, count = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = Node("flood", namespace=namespace)
    publisher = node.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("matched", flush=True)
    if sys.stdin.readline().strip() != "go":
        raise SystemExit("flood_publisher: expected 'go' on standard input")
    message = WrenchStamped()
    message.header.frame_id = "gauge_0"
    published = 0

    def send() -> None:
        nonlocal published
        message.header.stamp = node.get_clock().now().to_msg()
        message.wrench.force.x = float(published)
        publisher.publish(message)
        published += 1

    for _ in range(MARKERS):
        send()
        time.sleep(0.02)
    for _ in range(count):
        send()
    time.sleep(1.0)  # the recorder drains its queue, so that the last markers are taken
    for _ in range(MARKERS):
        send()
        time.sleep(0.02)
    print(published, flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
