"""Detection latency of the suite, from message stamps: a 40 N lump on the simulated rig at
2.5 s; latency = stamp of the measurement that opened the ``exceeds_prediction`` WARN - stamp
at which the lump began (the rig's first sample + 2.5 s).

    PYTHONPATH=.:test .venv/bin/python test/benchmarks/detection_latency.py [--runs 3]

The nodes start once the supervisor and the observer have matched every publisher (as in
the end-to-end test), so the first force received is the rig's first sample. The rule waits
``debounce`` (0.5 s) on purpose; the rest is the 20 Hz filter's delay and the publish-rate
quantisation. A benchmark, not a test: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the ROS packages

from model_probe import values
from ros_harness import RosHarness
from scenario_files import lump_scenario
from suite_run import start_suite

from pipe_conveyor_monitor.nodes.executors import MonitorExecutor

LUMP_START_S = 2.5


def one_run(directory: Path) -> float:
    """Latency (s) of one run; raises if the lump opened anything but the one WARN."""
    scenario_path = lump_scenario(
        directory / "lump.yaml", duration=4.0, lump_start=LUMP_START_S, lump_duration=1.0
    )
    with RosHarness(executor=MonitorExecutor) as ros:
        run = start_suite(ros, scenario_path, directory / "recordings")
        ros.spin_until(
            lambda: bool(run.events(state="opened", rule="exceeds_prediction")),
            awaiting="the exceeds_prediction WARN",
            timeout_s=20.0,
        )
        (event,) = run.events(state="opened", rule="exceeds_prediction")
        return float(values(event)["time_s"]) - (run.first_sample_s() + LUMP_START_S)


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
