"""Throughput and CPU cost of the strain_sensor node as its own process: the simulated rig,
the signal chain and one message per gauge per sample on belt/strain and belt/lateral_force.

    PYTHONPATH=.:test .venv/bin/python test/benchmarks/sensor_node.py \
        [--gauges 16] [--rate 10000] [--seconds 10]

A subscriber in this process counts what arrives (raw, on rclpy's EventsExecutor, so the
counting costs little); the node's CPU time comes from /proc. Prints the messages expected
(2 x gauges x publish rate) and received per second, and the share of one core the node
used. The rig skips ahead when the node falls behind, so a node that cannot keep up shows as
fewer messages received, not as a longer run. A benchmark, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import yaml
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from process_cpu import cpu_seconds
from rclpy.experimental.events_executor import EventsExecutor
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

REPO = Path(__file__).parents[2]
PUBLISH_RATE_HZ = 100.0
WARM_UP_S = 2.0


def parameters_file(directory: Path, gauges: int, rate: float) -> Path:
    path = directory / "sensor.yaml"
    names = [f"gauge_{k}" for k in range(gauges)]
    path.write_text(
        yaml.safe_dump(
            {
                "/**/strain_sensor": {
                    "ros__parameters": {
                        "gauges": names,
                        "force_gains": [1.0e5] * gauges,
                        "strain_offsets": [0.0] * gauges,
                        "sample_rate": rate,
                        "publish_rate": PUBLISH_RATE_HZ,
                    }
                }
            }
        ),
        encoding="utf-8",
    )
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--gauges", type=int, default=16)
    parser.add_argument("--rate", type=float, default=10_000.0, help="sample rate, Hz")
    parser.add_argument("--seconds", type=float, default=10.0, help="measured window, s")
    arguments = parser.parse_args()
    received = [0]

    def count(_: bytes) -> None:
        received[0] += 1

    with tempfile.TemporaryDirectory() as directory, RosHarness(EventsExecutor) as ros:
        listener = ros.node("counter")
        subscriptions = [
            listener.create_subscription(kind, topic, count, SENSOR_QOS, raw=True)
            for kind, topic in (
                (Vector3Stamped, "belt/strain"),
                (WrenchStamped, "belt/lateral_force"),
            )
        ]
        node = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "pipe_conveyor_monitor.nodes.strain_sensor",
                "--ros-args",
                "--params-file",
                str(parameters_file(Path(directory), arguments.gauges, arguments.rate)),
            ],
            env=os.environ | {"PYTHONPATH": str(REPO)},
        )
        try:
            ros.spin_until(
                lambda: all(s.get_publisher_count() > 0 for s in subscriptions),
                awaiting="the node's publishers",
                timeout_s=30.0,
            )
            warm_until = time.monotonic() + WARM_UP_S
            ros.spin_until(lambda: time.monotonic() >= warm_until, awaiting="the warm-up")
            start, cpu_start, received_start = time.monotonic(), cpu_seconds(node.pid), received[0]
            until = start + arguments.seconds
            ros.spin_until(
                lambda: time.monotonic() >= until,
                awaiting="the measured window",
                timeout_s=arguments.seconds + 10,
            )
            wall = time.monotonic() - start
            cpu = cpu_seconds(node.pid) - cpu_start
            got = received[0] - received_start
        finally:
            node.send_signal(signal.SIGINT)
            node.wait(timeout=20)
    expected = 2 * arguments.gauges * PUBLISH_RATE_HZ
    print(
        f"strain_sensor, {arguments.gauges} gauges at {arguments.rate:g} Hz, published at "
        f"{PUBLISH_RATE_HZ:g} Hz: {expected:.0f} messages/s due, {got / wall:.0f} received "
        f"in another process ({100 * got / (expected * wall):.1f} %); node CPU "
        f"{100 * cpu / wall:.0f} % of one core over {wall:.1f} s"
    )


if __name__ == "__main__":
    main()
