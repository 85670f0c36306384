"""A publisher in a process of its own that floods a recorder faster than it can take.

It publishes on ``<namespace>/belt/lateral_force`` (best effort), driven line by line by
the test: once it has matched a subscriber it prints ``matched``; then each line on its
standard input is a command, answered with the number published so far:

    one     publish one message (the test brackets the flood with messages it saw taken)
    flood   publish COUNT messages as fast as it can

It ends at the end of its input.

    python test/flood_publisher.py NAMESPACE COUNT
"""

from __future__ import annotations

import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS


def main() -> None:
    namespace, count = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = Node("flood", namespace=namespace)
    publisher = node.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("matched", flush=True)
    message = WrenchStamped()
    message.header.frame_id = "gauge_0"
    published = 0

    def send() -> None:
        nonlocal published
        message.header.stamp = node.get_clock().now().to_msg()
        message.wrench.force.x = float(published)
        publisher.publish(message)
        published += 1

    for line in sys.stdin:
        command = line.strip()
        if command == "one":
            send()
        elif command == "flood":
            for _ in range(count):
                send()
        else:
            raise SystemExit(f"flood_publisher: unknown command {command!r}")
        print(published, flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
