"""What each node costs, run as its own process with its default settings and an idle feed;
the strain_sensor also with 16 gauges at 10 kHz; the whole ``monitor`` on its scenario.

    PYTHONPATH=test:bench .venv/bin/python bench/node_cpu.py [--seconds 10] [--smoke]
        [--json FILE]

CPU time comes from /proc (user + system) over a window after a warm-up. A subscriber in
this process (raw, on rclpy's EventsExecutor) counts the strain_sensor's messages and reads
their publishers' sequence numbers, so "every message received" is checked against what was
published, not against the rate. The floor of the strain_sensor is a bare rclpy node doing
the same wake-ups and publishes (a 100 Hz timer, two messages per tick) and nothing else.
Targets: each node <= 5 % of one core idle; the strain_sensor with 16 gauges at 10 kHz
<= 15 %, every published message received.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import yaml
from common import BENCH, REPO, Result, arguments, report
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from process_cpu import cpu_seconds
from rclpy.subscription import MessageInfo
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.executors import node_executor, with_message_info
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

BIN = REPO / ".venv" / "bin"
WARM_UP_S = 3.0
SMOKE_WARM_UP_S = 1.0
IDLE_TARGET, LOADED_TARGET = 5.0, 15.0


class Counter:
    """Messages received per publisher, with the range of sequence numbers seen."""

    def __init__(self) -> None:
        self.received = 0
        self.sequences: dict[bytes, list[int]] = {}

    def __call__(self, _: bytes, info: MessageInfo) -> None:
        self.received += 1
        gid_info, number_info = info["publisher_gid"], info["publication_sequence_number"]
        assert gid_info is not None
        assert number_info is not None
        gid, number = bytes(gid_info["data"]), int(number_info)
        seen = self.sequences.setdefault(gid, [number, number])
        seen[0], seen[1] = min(seen[0], number), max(seen[1], number)

    def published(self) -> int:
        """Messages published between the first and the last seen, per their numbers."""
        return sum(last - first + 1 for first, last in self.sequences.values())


def cpu_share(
    command: Sequence[str],
    seconds: float,
    ros: RosHarness | None = None,
    warm_up_s: float = WARM_UP_S,
) -> float:
    """% of one core the process used over ``seconds`` after the warm-up."""
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:

        def pause(duration: float) -> None:
            until = time.monotonic() + duration
            if ros is None:
                time.sleep(duration)
            else:
                ros.spin_until(
                    lambda: time.monotonic() >= until, awaiting="time", timeout_s=duration + 5
                )

        pause(warm_up_s)
        start, cpu = time.monotonic(), cpu_seconds(process.pid)
        pause(seconds)
        return 100.0 * (cpu_seconds(process.pid) - cpu) / (time.monotonic() - start)
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=30)


def node_file(directory: Path, node: str, parameters: dict[str, object]) -> str:
    path = directory / f"{node}.yaml"
    path.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": parameters}}), "utf-8")
    return str(path)


def idle_rows(directory: Path, seconds: float, warm_up_s: float) -> list[Result]:
    nodes = {
        "strain_sensor": ["--ros-args", "-p", f"state_directory:={directory}"],
        "lateral_force_model": [],
        "supervisor": ["--ros-args", "-p", f"recording.directory:={directory}"],
        "plant_feed": [
            "--ros-args",
            "--params-file",
            node_file(
                directory,
                "plant_feed",
                {"particle_size": {"source": "parameter", "value": 0.03}},
            ),
        ],
    }
    bare = [sys.executable, str(BENCH / "bare.py"), "tick", "100", "2"]
    floor = cpu_share(bare, seconds, warm_up_s=warm_up_s)
    rows = []
    for node, extra in nodes.items():
        share = cpu_share([str(BIN / node), *extra], seconds, warm_up_s=warm_up_s)
        rows.append(
            Result(
                benchmark="node_cpu",
                figure=f"{node}, defaults, idle feed",
                value=share,
                unit="% of a core",
                floor=floor if node == "strain_sensor" else None,
                target=f"<= {IDLE_TARGET:g} %",
                met=share <= IDLE_TARGET,
                note="floor: bare rclpy, 100 Hz timer, 2 messages a tick"
                if node == "strain_sensor"
                else "",
            )
        )
    return rows


def loaded_row(directory: Path, seconds: float, warm_up_s: float) -> Result:
    gauges = 16
    parameters = node_file(
        directory,
        "strain_sensor",
        {
            "gauges": [f"gauge_{k}" for k in range(gauges)],
            "force_gains": [1.0e5] * gauges,
            "strain_offsets": [3.0e-5] * gauges,
            "sample_rate": 10_000.0,
            "publish_rate": 100.0,
            "state_directory": "",
        },
    )
    counter = Counter()
    with RosHarness(node_executor) as ros:
        listener = ros.node("counter")
        for kind, topic in ((Vector3Stamped, "belt/strain"), (WrenchStamped, "belt/lateral_force")):
            listener.create_subscription(
                kind, topic, with_message_info(counter), SENSOR_QOS, raw=True
            )
        share = cpu_share(
            [str(BIN / "strain_sensor"), "--ros-args", "--params-file", parameters],
            seconds,
            ros,
            warm_up_s,
        )
        end = time.monotonic() + 1.0
        ros.spin_until(lambda: time.monotonic() >= end, awaiting="the last messages")
    published = counter.published()
    return Result(
        benchmark="node_cpu",
        figure=f"strain_sensor, {gauges} gauges at 10 kHz, published at 100 Hz",
        value=share,
        unit="% of a core",
        target=f"<= {LOADED_TARGET:g} %, all received",
        met=share <= LOADED_TARGET and counter.received == published,
        note=f"received {counter.received} of {published} published (sequence numbers)",
    )


def monitor_row(directory: Path, smoke: bool) -> Result:
    scenario = REPO / "config" / "scenarios" / "oversize_lumps.yaml"
    command = [str(BIN / "monitor"), "--scenario", str(scenario), "--output", str(directory)]
    share = cpu_share(
        command, 2.0 if smoke else 30.0, warm_up_s=SMOKE_WARM_UP_S if smoke else WARM_UP_S
    )
    return Result(
        benchmark="node_cpu",
        figure="monitor (all nodes, one process), default scenario",
        value=share,
        unit="% of a core",
        note="the scenario's seconds 3 to 33" if not smoke else "smoke: seconds 1 to 3",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    options = arguments(__doc__, parser)
    seconds = 0.5 if options.smoke else options.seconds
    warm_up_s = SMOKE_WARM_UP_S if options.smoke else WARM_UP_S
    with tempfile.TemporaryDirectory() as directory:
        rows = idle_rows(Path(directory), seconds, warm_up_s)
        rows.append(loaded_row(Path(directory), seconds, warm_up_s))
        rows.append(monitor_row(Path(directory), options.smoke))
    report(rows, options.json)


if __name__ == "__main__":
    main()
