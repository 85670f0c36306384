"""Detection latency of the suite, from message stamps: a 40 N lump on the simulated rig at
2.5 s; latency = stamp of the measurement that fired the WARN - stamp at which the lump began.

    PYTHONPATH=.:test .venv/bin/python test/benchmarks/detection_latency.py [--runs 3]

The rule waits ``debounce`` (0.5 s) on purpose; the rest is the 20 Hz filter's delay and the
publish-rate quantisation. A benchmark, not a test: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the ROS packages

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from model_probe import values
from ros_harness import RosHarness
from scenario_files import lump_scenario
from sensor_probe import NS_PER_S, stamp_ns

from pipe_conveyor_monitor.acquisition.sources.scenario import load_scenario
from pipe_conveyor_monitor.nodes.executors import MonitorExecutor
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, SENSOR_QOS
from pipe_conveyor_monitor.tools.monitor import build_nodes

LUMP_START_S = 2.5


def one_run(directory: Path) -> float:
    scenario_path = lump_scenario(
        directory / "lump.yaml", duration=4.0, lump_start=LUMP_START_S, lump_duration=1.0
    )
    with RosHarness(executor=MonitorExecutor) as ros:
        forces: list[WrenchStamped] = []
        events: list[DiagnosticStatus] = []
        probe = ros.node("probe")
        probe.create_subscription(WrenchStamped, "belt/lateral_force", forces.append, SENSOR_QOS)
        probe.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
        supervisor, others = build_nodes(
            ros.context, load_scenario(scenario_path), scenario_path, directory / "recordings"
        )
        for node in (supervisor, *others):
            ros.add(node)
        ros.spin_until(lambda: bool(events), awaiting="the overload event", timeout_s=20.0)
        lump_start = min(stamp_ns(m) for m in forces) / NS_PER_S + LUMP_START_S
        return float(values(events[0])["time_s"]) - lump_start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    arguments = parser.parse_args()
    latencies = []
    for _ in range(arguments.runs):
        with tempfile.TemporaryDirectory() as directory:
            latencies.append(one_run(Path(directory)))
    shown = ", ".join(f"{latency * 1e3:.0f} ms" for latency in latencies)
    print(
        f"detection latency from stamps (debounce 500 ms included), {arguments.runs} runs: {shown}"
    )


if __name__ == "__main__":
    main()
