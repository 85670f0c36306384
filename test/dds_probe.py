"""A DDS talker or listener for the plant network tests, run inside a host's namespace.

dds_probe.py talk TOPIC            publish std_msgs/String on TOPIC every 0.1 s
dds_probe.py listen TOPIC SECONDS  print how many arrived within SECONDS, and when the
                                   first did (s after start; -1: none)
dds_probe.py graph                 print the graph's nodes (namespace/name, space-separated)
                                   each time they change, with the CLOCK_MONOTONIC time
dds_probe.py site                  print each change of level of the site's statuses and of
                                   the supervisors' overload statuses, with the time it was
                                   seen (CLOCK_MONOTONIC, s: one clock for every namespace)
"""

from __future__ import annotations

import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

OVERLOAD = "/supervisor: overload"


def main(argv: list[str]) -> None:
    role, topic = argv[0], argv[1] if len(argv) > 1 else ""
    rclpy.init()
    node = rclpy.create_node(f"probe_{role}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    start = time.monotonic()
    if role == "talk":
        publisher = node.create_publisher(String, topic, 10)
        node.create_timer(0.1, lambda: publisher.publish(String(data="plant")))
        while True:
            executor.spin_once(timeout_sec=0.1)
    if role == "graph":
        shown: list[str] = []
        while True:
            executor.spin_once(timeout_sec=0.1)
            names = sorted(
                f"{namespace.rstrip('/')}/{name}"
                for name, namespace in node.get_node_names_and_namespaces()
            )
            if names != shown:
                shown = names
                print(f"{time.monotonic():.3f} {' '.join(names)}", flush=True)
    if role == "site":
        levels: dict[str, int] = {}

        def take(message: DiagnosticArray) -> None:
            for status in message.status:
                level = status.level[0]
                shown = status.name.startswith("/site: ") or status.name.endswith(OVERLOAD)
                if shown and levels.get(status.name) != level:
                    levels[status.name] = level
                    seen = time.monotonic()
                    print(f"{seen:.3f} {status.name} {level} {status.message}", flush=True)

        node.create_subscription(DiagnosticArray, "/diagnostics", take, 100)
        while True:
            executor.spin_once(timeout_sec=0.1)
    received: list[float] = []
    node.create_subscription(String, topic, lambda _: received.append(time.monotonic()), 10)
    seconds = float(argv[2])
    after = float(argv[3]) if len(argv) > 3 else 0.0
    while time.monotonic() - start < seconds:
        executor.spin_once(timeout_sec=0.1)
    first = received[0] - start if received else -1.0
    late = sum(1 for t in received if t - start >= after)
    print(f"received {len(received)} after {late} first {first:.3f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
