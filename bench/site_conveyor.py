"""One node of a conveyor's suite as the site sees it, for the site benchmark: a process with
a node of the suite's name in the conveyor's namespace that publishes its status on
``/diagnostics`` every second, as the suite's nodes do, and nothing else.

    site_conveyor.py NAMESPACE NODE [--toggle PERIOD]

The ``supervisor`` publishes its ``overload`` status; with ``--toggle`` it turns from OK to
ERROR and back every PERIOD seconds, publishes the change at once and prints
``<CLOCK_MONOTONIC s> <level>`` when it does (one clock for every network namespace).
"""

from __future__ import annotations

import argparse
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import SingleThreadedExecutor

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

PERIOD_S = 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("namespace")
    parser.add_argument("node")
    parser.add_argument("--toggle", type=float, default=0.0)
    options = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node(options.node, namespace=options.namespace)
    publisher = node.create_publisher(DiagnosticArray, "/diagnostics", STREAM_QOS)
    part = "overload" if options.node == "supervisor" else "status"
    level = Level.OK

    def publish() -> None:
        status = DiagnosticStatus(
            name=f"{options.namespace}/{options.node}: {part}",
            message="lump" if level is Level.ERROR else "no overload",
            values=[KeyValue(key="open_incidents", value=str(int(level is Level.ERROR)))],
        )
        status.level = bytes([level])
        publisher.publish(DiagnosticArray(status=[status]))

    def toggle() -> None:
        nonlocal level
        level = Level.OK if level is Level.ERROR else Level.ERROR
        publish()
        print(f"{time.monotonic():.4f} {int(level)}", flush=True)

    node.create_timer(PERIOD_S, publish)
    if options.toggle:
        node.create_timer(options.toggle, toggle)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.spin()  # until SIGTERM ends the process


if __name__ == "__main__":
    main()
