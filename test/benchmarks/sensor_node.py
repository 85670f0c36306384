"""CPU cost of the strain_sensor node itself: the simulated rig, the chain and one rclpy
message per gauge per sample on two topics, in a single-threaded executor.

    PYTHONPATH=.:test .venv/bin/python test/benchmarks/sensor_node.py [--gauges 16] [--seconds 5]

Prints the messages published per second and the share of one core the process used
(process time over wall time); below 100 % the node keeps up. No subscriber is attached.
A benchmark, not a test: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from rclpy.parameter import Parameter
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--gauges", type=int, default=16)
    parser.add_argument("--rate", type=float, default=1000.0, help="sample rate, Hz")
    parser.add_argument("--seconds", type=float, default=5.0)
    arguments = parser.parse_args()
    gauges = [f"gauge_{k}" for k in range(arguments.gauges)]
    with RosHarness() as ros:
        ros.add(
            StrainSensorNode(
                context=ros.context,
                parameter_overrides=[
                    Parameter("gauges", value=gauges),
                    Parameter("force_gains", value=[1.0e5] * len(gauges)),
                    Parameter("strain_offsets", value=[0.0] * len(gauges)),
                    Parameter("sample_rate", value=arguments.rate),
                ],
            )
        )
        wall, cpu = time.monotonic(), time.process_time()
        until = wall + arguments.seconds
        ros.spin_until(lambda: time.monotonic() >= until, awaiting="the run", timeout_s=60.0)
        wall, cpu = time.monotonic() - wall, time.process_time() - cpu
    messages = 2 * 100.0 * wall * len(gauges)  # the rig catches up, so all are published
    print(
        f"{len(gauges)} gauges at {arguments.rate:g} Hz, published at 100 Hz: "
        f"{messages / wall:.0f} messages/s on belt/strain and belt/lateral_force, "
        f"{100 * cpu / wall:.0f} % of one core"
    )


if __name__ == "__main__":
    main()
