"""Recordings of the simulated station faster than real time: the strain_sensor's own rig
and signal chain, built from the shipped ``config/simulated_station.yaml`` as the node builds
them, run on simulated time, and written with mcap's writer as the supervisor records: each
roller's force at the publish rate, the feed and the fill ratio the model would publish,
and the supervisor's parameters (its station) in the file's metadata.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import yaml
from geometry_msgs.msg import WrenchStamped
from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from pipe_conveyor_monitor.acquisition.signal_chain import ChainOutput, SignalChain
from pipe_conveyor_monitor.core.config_files import flattened
from pipe_conveyor_monitor.core.settings import settings_from
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.station_monitor import StationSettings
from pipe_conveyor_monitor.nodes.bridge_sources import simulated_rig_from
from pipe_conveyor_monitor.nodes.recorded_context import parameter_text
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import StrainSensorSettings
from pipe_conveyor_monitor.physics.fill import fill_ratio
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.recording.message_definitions import ros2msg_definition

__all__ = [
    "NAMESPACE",
    "STATION_CONFIG",
    "Feed",
    "RigStep",
    "rig_steps",
    "shipped_station",
    "station_recording",
    "supervisor_parameters",
]

STATION_CONFIG = Path(__file__).parents[1] / "config" / "simulated_station.yaml"
NAMESPACE = "/conveyor_3"
READ_PERIOD_S = 0.5
"""s between the rig's reads, and the feed's messages."""
START_NS = 1_765_000_000 * NS_PER_S

Feed = tuple[float, float, float, float]
"""From this time (s): particle size (m), mass flow (kg/s), belt speed (m/s)."""


def _sections() -> dict[str, dict[str, Any]]:
    document = yaml.safe_load(STATION_CONFIG.read_text(encoding="utf-8"))
    return {
        key.removeprefix("/**/"): flattened(section["ros__parameters"])
        for key, section in document.items()
    }


def supervisor_parameters() -> dict[str, Any]:
    """The supervisor's parameters in the shipped station file, by ROS name."""
    return _sections()["supervisor"]


@dataclasses.dataclass(frozen=True)
class RigStep:
    """One read of the rig: when (ns), the feed then (m, kg/s, m/s) with the fill ratio the
    model would publish (1), and the chain's output (each roller's force at the publish
    rate).
    """

    now_ns: int
    feed: tuple[float, float, float]
    fill_ratio: float
    output: ChainOutput


def shipped_station() -> StationSettings:
    """The supervisor's station in the shipped file."""
    return settings_from(StationSettings, supervisor_parameters(), "station.")


def rig_steps(feeds: Sequence[Feed], seconds: float, *, seed: int) -> Iterator[RigStep]:
    """``seconds`` of the station's rig and chain on ``feeds`` (seeded)."""
    values = _sections()["strain_sensor"] | {"simulated.seed": seed}
    settings = settings_from(StrainSensorSettings, values)
    rig = simulated_rig_from(settings)
    chain = SignalChain(
        settings.chain_settings(settings.sample_rate),
        settings.calibration(),
        channels=len(settings.gauges),
    )
    model = ModelParameters()
    for step in range(1, round(seconds / READ_PERIOD_S) + 1):
        now_ns = START_NS + round(step * READ_PERIOD_S * NS_PER_S)
        size, flow, speed = _feed(feeds, step * READ_PERIOD_S)
        rig.set_feed(size, flow, speed)
        fill = fill_ratio(
            flow,
            bulk_density=model.bulk_density,
            belt_speed=speed,
            inner_diameter=model.inner_diameter,
        )
        yield RigStep(now_ns, (size, flow, speed), float(fill), chain.process(rig.read(now_ns)))


def station_recording(
    path: Path, feeds: Sequence[Feed], seconds: float, *, seed: int, with_parameters: bool = True
) -> Path:
    """``seconds`` of the station on ``feeds`` (seeded), as a finished MCAP file at ``path``;
    ``with_parameters``: the supervisor's parameters in its metadata, as it records them.
    """
    gauges = supervisor_parameters()["station.gauges"]
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="test station_recordings")
        channels = {
            name: writer.register_channel(
                f"{NAMESPACE}/{name}",
                "cdr",
                writer.register_schema(
                    type_name, "ros2msg", ros2msg_definition(type_name).encode()
                ),
            )
            for name, type_name in (
                ("belt/lateral_force", "geometry_msgs/msg/WrenchStamped"),
                ("model/fill_ratio", "std_msgs/msg/Float64"),
                ("feed/particle_size", "std_msgs/msg/Float64"),
                ("feed/mass_flow", "std_msgs/msg/Float64"),
                ("belt/speed", "std_msgs/msg/Float64"),
            )
        }
        if with_parameters:
            supervisor = {k: parameter_text(v) for k, v in supervisor_parameters().items()}
            writer.add_metadata(f"parameters {NAMESPACE}/supervisor", supervisor)

        def write(name: str, data: bytes, time_ns: int) -> None:
            writer.add_message(channels[name], time_ns, data, time_ns)

        force = WrenchStamped()
        for step in rig_steps(feeds, seconds, seed=seed):
            size, flow, speed = step.feed
            for name, value in (
                ("model/fill_ratio", step.fill_ratio),
                ("feed/particle_size", size),
                ("feed/mass_flow", flow),
                ("belt/speed", speed),
            ):
                write(name, _float(value), step.now_ns)
            output = step.output
            for row, time_ns in enumerate(output.times_ns.tolist()):
                force.header.stamp.sec, force.header.stamp.nanosec = divmod(time_ns, NS_PER_S)
                for column, gauge in enumerate(gauges):
                    if output.valid[row, column]:
                        force.header.frame_id = gauge
                        force.wrench.force.x = float(output.force[row, column])
                        write("belt/lateral_force", serialize_message(force), step.now_ns)
        writer.finish()  # type: ignore[no-untyped-call]
    return path


def _feed(feeds: Sequence[Feed], t: float) -> tuple[float, float, float]:
    current = feeds[0]
    for feed in feeds:
        if feed[0] <= t:
            current = feed
    return current[1], current[2], current[3]


def _float(value: float) -> bytes:
    message = Float64()
    message.data = value
    return bytes(serialize_message(message))
