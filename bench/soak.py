"""Soak: an hour of plant time through strain_sensor (simulated rig), plant_feed (a fixed
feed), lateral_force_model and the recording supervisor, as fast as they go on sim time.

    PYTHONPATH=test:bench .venv/bin/python bench/soak.py [--plant-s 3600] [--speed 10]
        [--smoke] [--json FILE]

All four nodes run in this process on the monitor's executor with ``use_sim_time``; a clock
node publishes /clock ``--speed`` times faster than the wall clock (every 1 ms), so the rig
produces its samples, and every timer fires, that much faster. Figures: the speed reached
(plant seconds per wall second), this process's resident memory at the start of the
measured hour and at its end, and messages recorded against published (published: the
publishers' sequence numbers, as the supervisor's loss counter reads them; recorded: what
the MCAP file holds, read back). Targets: >= 10 x real time, RSS growth <= 5 %, 0 lost.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from common import Result, arguments, report
from mcap.reader import make_reader
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from rosgraph_msgs.msg import Clock

from pipe_conveyor_monitor.nodes.executors import MonitorExecutor
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.messages import stamp_from_ns
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

STEP_S = 0.001
WARM_UP_PLANT_S = 10.0
START_NS = 1_800_000_000 * 1_000_000_000  # plant time starts at a fixed, recent-looking epoch


def rss_mib() -> float:
    """This process's resident memory, MiB."""
    for line in Path("/proc/self/status").read_text(encoding="ascii").splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


class SimClock:
    """Publishes /clock, ``speed`` times faster than the wall clock."""

    def __init__(self, node: Node, speed: float) -> None:
        self.now_ns = START_NS
        self._step_ns = round(speed * STEP_S * 1e9)
        self._publisher = node.create_publisher(Clock, "/clock", 10)
        node.create_timer(STEP_S, self._tick)

    def _tick(self) -> None:
        self.now_ns += self._step_ns
        self._publisher.publish(Clock(clock=stamp_from_ns(self.now_ns)))


def recorded_counts(directory: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for path in directory.glob("*.mcap"):
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        assert summary.statistics is not None
        topics = {c.id: c.topic for c in summary.channels.values()}
        for channel, n in summary.statistics.channel_message_counts.items():
            counts[topics[channel]] = counts.get(topics[channel], 0) + n
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--plant-s", type=float, default=3600.0)
    parser.add_argument("--speed", type=float, default=10.0)
    options = arguments(__doc__, parser)
    plant_s = 30.0 if options.smoke else options.plant_s
    sim = Parameter("use_sim_time", value=True)
    with tempfile.TemporaryDirectory() as directory, RosHarness(MonitorExecutor) as ros:
        clock = SimClock(ros.node("sim_clock"), options.speed)
        context = ros.context
        supervisor = ros.add(
            SupervisorNode(
                context=context,
                parameter_overrides=[sim, Parameter("recording.directory", value=directory)],
            )
        )
        feed = [
            Parameter(f"{quantity}.{key}", value=value)
            for quantity, number in (
                ("particle_size", 0.03),
                ("mass_flow", 83.3),
                ("belt_speed", 2.0),
            )
            for key, value in (("source", "parameter"), ("value", number))
        ]
        ros.add(PlantFeedNode(context=context, parameter_overrides=[sim, *feed]))
        ros.add(LateralForceModelNode(context=context, parameter_overrides=[sim]))
        ros.add(
            StrainSensorNode(
                context=context,
                parameter_overrides=[
                    sim,
                    Parameter("state_directory", value=""),
                    Parameter("strain_offsets", value=[3.0e-5]),
                ],
            )
        )

        def plant_time_s() -> float:
            return (clock.now_ns - START_NS) / 1e9

        ros.spin_until(
            lambda: plant_time_s() >= WARM_UP_PLANT_S, awaiting="the warm-up", timeout_s=60.0
        )
        rss_start, wall_start, plant_start = rss_mib(), time.monotonic(), plant_time_s()
        ros.spin_until(
            lambda: plant_time_s() >= plant_start + plant_s,
            awaiting="an hour of plant time",
            timeout_s=plant_s + 60.0,
        )
        speed = (plant_time_s() - plant_start) / (time.monotonic() - wall_start)
        rss_end = rss_mib()
        ros.executor.remove_node(supervisor)
        losses = supervisor.losses()
        supervisor.destroy_node()
        recorded = recorded_counts(Path(directory))
    topics = [
        t for t in ("/belt/lateral_force", "/belt/strain", "/model/lateral_force") if t in losses
    ]
    published = sum(losses[t].taken + losses[t].missed for t in topics)
    kept = sum(recorded.get(t, 0) for t in topics)
    growth = 100.0 * (rss_end - rss_start) / rss_start
    rows = [
        Result(
            benchmark="soak",
            figure=f"speed, {plant_s:g} s of plant time",
            value=speed,
            unit="x real time",
            target=">= 10 x",
            met=speed >= 10.0,
            note=f"clock asked for {options.speed:g} x",
        ),
        Result(
            benchmark="soak",
            figure="resident memory growth over the run",
            value=growth,
            unit="%",
            target="<= 5 %",
            met=growth <= 5.0,
            note=f"{rss_start:.0f} MiB at the start, {rss_end:.0f} MiB at the end",
        ),
        Result(
            benchmark="soak",
            figure="messages lost (force, strain, prediction)",
            value=float(published - kept),
            unit="messages",
            target="0",
            met=published == kept,
            note=f"recorded {kept} of {published} published",
        ),
    ]
    report(rows, options.json)


if __name__ == "__main__":
    main()
