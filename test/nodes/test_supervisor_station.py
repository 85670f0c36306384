"""The supervisor reading a six-roller station as one: its pattern published (and judged
with load on the belt), its net radial force, belt_rotation raised on supervisor/overload
once the overlap turns past the limit, named in the event, and with a learned band, a
roller alone out of it raised as roller_out_of_band on its gauge.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from loopback import HOST, free_port
from pymodbus.client import ModbusTcpClient
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.roller_band import RollerBand
from pipe_conveyor_monitor.fieldbus.alarm_registers import FIRST_STATION_ADDRESS
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.physics.idler_ring import IdlerRing, ring_forces

pytestmark = pytest.mark.ros

GAUGES = [f"station_3_roller_{k}" for k in range(1, 7)]
RING = IdlerRing.evenly_spaced((0.0,) * 6, overlap_gain=0.2, overlap_angle=0.0)
MATERIAL = 45.0
PUBLISH_PERIOD_S = 0.1
"""Each roller's force ten times a second: five in the station's half-second window, few
enough for a loaded machine's executor to take at once (a stale window is no pattern)."""


def start(ros: RosHarness, tmp_path: Any, *overrides: Parameter[Any]) -> SupervisorNode:
    parameters = [
        Parameter("recording.directory", value=str(tmp_path)),
        Parameter("gauges", value=GAUGES),
        Parameter("station.name", value="station_3"),
        Parameter("station.gauges", value=GAUGES),
        Parameter("station.window", value=0.5),
        Parameter("station.period", value=0.1),
        Parameter("belt_rotation_debounce", value=0.5),
        Parameter("stale_timeout", value=60.0),  # no prediction here: its staleness aside
        *overrides,
    ]
    return ros.add(SupervisorNode(context=ros.context, parameter_overrides=parameters))


def publish_rollers(
    supervisor: SupervisorNode, forces: Publisher[WrenchStamped], row: np.ndarray
) -> None:
    """Each roller's force in ``row`` (N), stamped now, as the strain_sensor publishes."""
    stamp = supervisor.get_clock().now().to_msg()
    for gauge, force in zip(GAUGES, row, strict=True):
        message = WrenchStamped()
        message.header.stamp, message.header.frame_id = stamp, gauge
        message.wrench.force.x = float(force)
        forces.publish(message)


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {pair.key: pair.value for pair in status.values}


def station_block(port: int) -> list[int]:
    """The station block of the alarm registers, as a PLC reads it."""
    plc = ModbusTcpClient(HOST, port=port, timeout=2.0, retries=0)
    assert plc.connect()
    try:
        answer = plc.read_input_registers(FIRST_STATION_ADDRESS, count=16, device_id=1)
    finally:
        plc.close()
    assert not answer.isError(), answer
    return list(answer.registers)


def test_the_stations_pattern_is_published_and_a_turned_overlap_raises_belt_rotation(
    ros: RosHarness, tmp_path: Any
) -> None:
    port = free_port()
    supervisor = start(
        ros,
        tmp_path,
        Parameter("alarm_server.enabled", value=True),
        Parameter("alarm_server.address", value=HOST),
        Parameter("alarm_server.port", value=port),
        Parameter("alarm_server.hold", value=0.0),
    )
    rig = ros.node("rollers")
    forces = rig.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    patterns: list[DiagnosticStatus] = []
    nets: list[Vector3Stamped] = []
    events: list[DiagnosticStatus] = []
    listener = ros.node("listener")
    listener.create_subscription(DiagnosticStatus, "station/pattern", patterns.append, STREAM_QOS)
    listener.create_subscription(Vector3Stamped, "station/net_force", nets.append, STREAM_QOS)
    listener.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
    overlap = [0.0]
    turned_to = [0.0]

    def publish() -> None:
        # the belt turns 5 degrees a publication (50 degrees a second) towards where it goes
        overlap[0] = min(turned_to[0], overlap[0] + math.radians(5.0))
        row = ring_forces(RING, np.array([MATERIAL]), np.array([overlap[0]]))[0]
        publish_rollers(supervisor, forces, row)

    rig.create_timer(PUBLISH_PERIOD_S, publish)
    ros.spin_until(
        lambda: bool(patterns and nets) and values(patterns[-1]).get("judged") == "true",
        awaiting="the station's pattern, judged, and its net force",
    )
    seen = values(patterns[-1])
    assert float(seen["mean_force_n"]) == pytest.approx(MATERIAL * 1.2 / 6 * 1 + MATERIAL * 5 / 6)
    assert float(seen["overlap_offset_rad"]) == pytest.approx(0.0, abs=1e-6)
    assert seen["strongest"] == "station_3_roller_1"  # the overlap's roller
    assert seen["band"] == "off: no band learned (calibrate --mcap --stations learns one)"
    assert patterns[-1].level == bytes([Level.OK])
    assert nets[-1].header.frame_id == "station_3"
    assert nets[-1].vector.x == pytest.approx(0.2 * MATERIAL, rel=1e-6)  # the overlap's extra
    assert [e for e in events if "belt_rotation" in e.name] == []

    turned_to[0] = math.radians(45.0)  # past the 30 degree limit
    ros.spin_until(
        lambda: any("belt_rotation on station_3" in e.name for e in events),
        awaiting="belt_rotation on supervisor/overload",
    )
    (opened,) = [e for e in events if "belt_rotation" in e.name]
    assert opened.level == bytes([Level.WARN])
    event = values(opened)
    assert (event["rule"], event["subject"], event["state"]) == (
        "belt_rotation",
        "station_3",
        "opened",
    )
    assert 30.0 < math.degrees(float(event["peak"])) <= 46.6
    assert "set at 0.0" in event["detail"]
    ros.spin_until(
        lambda: patterns[-1].level == bytes([Level.WARN]),
        awaiting="the station's pattern status WARN with the rule open",
    )
    turned = math.degrees(float(values(patterns[-1])["overlap_offset_rad"]))
    assert turned == pytest.approx(45.0, abs=1.6)  # the estimate's bound on a hexagon
    block = station_block(port)
    assert block[:4] == [Level.WARN, Level.WARN, Level.WARN, Level.OK]  # belt_rotation open
    assert (block[6], block[7]) == (0b11, 2)  # judged; the second roller the strongest
    offset = ModbusTcpClient.convert_from_registers(block[8:10], ModbusTcpClient.DATATYPE.FLOAT32)
    assert isinstance(offset, float)
    assert math.degrees(offset) == pytest.approx(45.0, abs=1.6)


def band_parameters(centres: list[float]) -> list[Parameter[Any]]:
    """A band learned on one feed (constant terms only): each roller's relative force at
    ``centres``, 0.01 of scatter, held between 2 scatters either side.
    """
    band = RollerBand(
        terms=("constant",),
        coefficients=tuple((c,) for c in centres),
        scatter=(0.01,) * 6,
        scatter_force=(0.0,) * 6,
        design=((1e-4,),),
        quantiles=(2.0,) * 6,
        independent_samples=1000,
        fill_ratio_range=(0.5, 0.8),
        belt_speed_range=None,
    )
    return [
        Parameter(f"station.band.{name}", value=list(value) if isinstance(value, tuple) else value)
        for name, value in dataclasses.asdict(band.settings()).items()
        if value != ()
    ]


def test_with_a_band_a_roller_alone_out_of_it_raises_roller_out_of_band_on_that_gauge(
    ros: RosHarness, tmp_path: Any
) -> None:
    centres = [1.2, 1.0, 1.0, 1.0, 1.0, 1.0]  # the overlap's 20 % on the first roller
    port = free_port()
    supervisor = start(
        ros,
        tmp_path,
        Parameter("roller_band_debounce", value=0.5),
        Parameter("alarm_server.enabled", value=True),
        Parameter("alarm_server.address", value=HOST),
        Parameter("alarm_server.port", value=port),
        *band_parameters(centres),
    )
    rig = ros.node("rollers")
    forces = rig.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    fill = rig.create_publisher(Float64, "model/fill_ratio", STREAM_QOS)
    patterns: list[DiagnosticStatus] = []
    events: list[DiagnosticStatus] = []
    listener = ros.node("listener")
    listener.create_subscription(DiagnosticStatus, "station/pattern", patterns.append, STREAM_QOS)
    listener.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
    misset = [0.0]

    def publish() -> None:
        fill.publish(Float64(data=0.7))
        row = ring_forces(RING, np.array([MATERIAL]), np.array([0.0]))[0]
        row[3] += misset[0]
        publish_rollers(supervisor, forces, row)

    rig.create_timer(PUBLISH_PERIOD_S, publish)
    ros.spin_until(
        lambda: bool(patterns) and values(patterns[-1]).get("band") == "on",
        awaiting="the station's band on at the fill ratio",
    )
    assert float(values(patterns[-1])["station_3_roller_4_band"]) == pytest.approx(0.0, abs=1e-6)
    ros.spin_until(
        lambda: station_block(port)[6] == 0b111,
        awaiting="the station block's flags: configured, judged, the band on",
    )
    misset[0] = 3.0  # N: 0.067 of its force, 3.3 half-widths out
    ros.spin_until(
        lambda: any("roller_out_of_band on station_3_roller_4" in e.name for e in events),
        awaiting="roller_out_of_band on supervisor/overload",
    )
    (opened,) = [e for e in events if "roller_out_of_band" in e.name]
    event = values(opened)
    assert (event["rule"], event["subject"], opened.level) == (
        "roller_out_of_band",
        "station_3_roller_4",
        bytes([Level.WARN]),
    )
    assert float(event["peak"]) == pytest.approx(3.0, rel=0.02)  # N off its band's centre
    ros.spin_until(
        lambda: patterns[-1].level == bytes([Level.WARN]),
        awaiting="the station's status WARN with its roller's rule open",
    )
    assert [e for e in events if "belt_rotation" in e.name or "imbalance" in e.name] == []
