"""Soak: an hour of plant time through strain_sensor (simulated rig), plant_feed (a fixed
feed), lateral_force_model and the recording supervisor, on sim time, ten times faster than
real time.

    PYTHONPATH=test:bench .venv/bin/python bench/soak.py [--plant-s 3600] [--speed 12]
        [--smoke] [--json FILE]

Each node runs as its own process (the commands, ``use_sim_time``); a bare clock process
publishes /clock ``--speed`` times faster than the wall clock, so the rig produces its
samples, and every timer fires, that much faster. On sim time nothing is published before
the first /clock, so the clock starts only once every node has been discovered: everything
published can be recorded. A subscriber in this process reads the force, strain and
prediction messages' stamps and their publishers' sequence numbers. After the run the clock
stops (so does publishing), and the supervisor's MCAP file is read back.
Figures: the speed reached (plant seconds of force stamps per wall second), each node's
resident memory at the start and the end of the measured run, and messages recorded against
published (the publishers' highest sequence numbers). Targets: >= 10 x real time, RSS growth
<= 5 %, 0 lost, every node stopped by SIGINT.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from common import BENCH, REPO, Result, arguments, recorded_counts, report
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.subscription import MessageInfo
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.cdr_fields import stamped_first_float64
from pipe_conveyor_monitor.core.units import seconds
from pipe_conveyor_monitor.nodes.executors import node_executor, with_message_info
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS, STREAM_QOS

BIN = REPO / ".venv" / "bin"
DISCOVERY_S = 5.0
WARM_UP_S = 5.0
STOP_S = 30.0
TOPICS = {
    "/belt/lateral_force": (WrenchStamped, SENSOR_QOS),
    "/belt/strain": (Vector3Stamped, SENSOR_QOS),
    "/model/lateral_force": (WrenchStamped, STREAM_QOS),
}


class Published:
    """Per topic, the highest sequence number of each publisher (= what it has published, as
    numbering starts at 1), and the latest stamp seen.
    """

    def __init__(self) -> None:
        self.highest: dict[str, dict[bytes, int]] = {topic: {} for topic in TOPICS}
        self.latest_stamp_ns: dict[str, int] = dict.fromkeys(TOPICS, 0)

    def handler(self, topic: str) -> Callable[..., None]:
        def received(data: bytes, info: MessageInfo) -> None:
            gid_info, number = info["publisher_gid"], info["publication_sequence_number"]
            assert gid_info is not None
            assert number is not None
            seen = self.highest[topic]
            gid = bytes(gid_info["data"])
            seen[gid] = max(seen.get(gid, 0), int(number))
            stamp = stamped_first_float64(data)[0]
            self.latest_stamp_ns[topic] = max(self.latest_stamp_ns[topic], stamp)

        return with_message_info(received)

    def count(self, topic: str) -> int:
        return sum(self.highest[topic].values())


def rss_mib(pid: int) -> float:
    """Resident memory of process ``pid``, MiB."""
    for line in Path(f"/proc/{pid}/status").read_text(encoding="ascii").splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for {pid}")


def node_commands(directory: Path) -> dict[str, list[str]]:
    sim = ["--ros-args", "-p", "use_sim_time:=true"]
    fixed = [
        arg
        for quantity, value in (("particle_size", 0.03), ("mass_flow", 83.3), ("belt_speed", 2.0))
        for arg in ("-p", f"{quantity}.source:=parameter", "-p", f"{quantity}.value:={value}")
    ]
    return {
        "supervisor": [
            str(BIN / "supervisor"),
            *sim,
            "-p",
            f"recording.directory:={directory}",
        ],
        "plant_feed": [str(BIN / "plant_feed"), *sim, *fixed],
        "lateral_force_model": [str(BIN / "lateral_force_model"), *sim],
        "strain_sensor": [
            str(BIN / "strain_sensor"),
            *sim,
            "-p",
            "state_directory:=''",
            "-p",
            "strain_offsets:=[3.0e-5]",
        ],
    }


def stopped(process: subprocess.Popen[bytes], timeout_s: float) -> bool:
    """Whether ``process`` ends within ``timeout_s``; killed if not."""
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=10)
        return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--plant-s", type=float, default=3600.0)
    parser.add_argument("--speed", type=float, default=12.0, help="the clock's, x real time")
    options = arguments(__doc__, parser)
    plant_s = 30.0 if options.smoke else options.plant_s
    published = Published()
    with tempfile.TemporaryDirectory() as scratch, RosHarness(node_executor) as ros:
        directory = Path(scratch)
        listener = ros.node("soak_counter")
        for topic, (kind, qos) in TOPICS.items():
            listener.create_subscription(kind, topic, published.handler(topic), qos, raw=True)
        nodes = {
            name: subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for name, command in node_commands(directory).items()
        }

        def wait(seconds: float) -> None:
            until = time.monotonic() + seconds
            ros.spin_until(
                lambda: time.monotonic() >= until, awaiting="time", timeout_s=seconds + 10
            )

        # on sim time nothing is published before the first /clock: the clock starts once
        # every node has been discovered, so that all that is published can be recorded
        wait(DISCOVERY_S)
        clock = subprocess.Popen(
            [sys.executable, str(BENCH / "bare.py"), "clock", str(options.speed)]
        )
        force = "/belt/lateral_force"
        try:
            wait(WARM_UP_S)
            rss_start = {name: rss_mib(p.pid) for name, p in nodes.items()}
            wall_start, plant_start = time.monotonic(), published.latest_stamp_ns[force]
            wait(plant_s / options.speed)
            plant = seconds(published.latest_stamp_ns[force] - plant_start)
            speed = plant / (time.monotonic() - wall_start)
            rss_end = {name: rss_mib(p.pid) for name, p in nodes.items()}
        finally:
            clock.send_signal(signal.SIGINT)  # plant time stops: nothing more is published
            clock.wait(timeout=30)
            wait(2.0)
            for process in nodes.values():
                process.send_signal(signal.SIGINT)
            stuck = [name for name, process in nodes.items() if not stopped(process, STOP_S)]
        recorded = recorded_counts(directory)
    sent = {topic: published.count(topic) for topic in TOPICS}
    kept = {topic: recorded.get(topic, 0) for topic in TOPICS}
    growth = {name: 100.0 * (rss_end[name] - rss_start[name]) / rss_start[name] for name in nodes}
    worst = max(growth, key=lambda name: growth[name])
    lost = sum(sent.values()) - sum(kept.values())
    rows = [
        Result(
            benchmark="soak",
            figure=f"speed, {plant_s:g} s of plant time",
            value=speed,
            unit="x real time",
            target=">= 10 x",
            met=speed >= 10.0,
            note=f"clock at {options.speed:g} x; each node its own process",
        ),
        Result(
            benchmark="soak",
            figure="largest resident memory growth of a node",
            value=growth[worst],
            unit="%",
            target="<= 5 %",
            met=growth[worst] <= 5.0,
            note="; ".join(
                f"{name} {rss_start[name]:.0f} -> {rss_end[name]:.0f} MiB" for name in nodes
            ),
        ),
        Result(
            benchmark="soak",
            figure=f"nodes not stopped {STOP_S:g} s after SIGINT (then killed)",
            value=float(len(stuck)),
            unit="nodes",
            target="0",
            met=not stuck,
            note=", ".join(stuck) or "every node stopped",
        ),
        Result(
            benchmark="soak",
            figure="messages lost (force, strain, prediction)",
            value=float(lost),
            unit="messages",
            target="0",
            met=lost == 0,
            note="; ".join(f"{t}: {kept[t]} of {sent[t]}" for t in TOPICS),
        ),
    ]
    report(rows, options.json)


if __name__ == "__main__":
    main()
