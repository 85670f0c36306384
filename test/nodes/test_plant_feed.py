"""plant_feed: the model fed from a real Modbus server on loopback (a belt scale in t/h, the
drive's speed, a fixed particle size) predicts as it does from the same values on the
topics; the server only ever sees reads; a dead PLC is ERROR with the reason, the model
goes STALE, both recover when it answers again.
"""

from __future__ import annotations

from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from loopback import HOST, free_port
from modbus_server import LoopbackModbusServer
from model_probe import ModelProbe, values
from pymodbus.client import ModbusTcpClient
from rclpy.parameter import Parameter
from rclpy.time import Time
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.fieldbus.alarm_registers import HealthBit
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.ros_parameters import ParameterError
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.ros

READ_INPUT = 4
PREDICTION_STALE = HealthBit.PREDICTION_STALE.value
SIZE_M = 0.03
SCALE_T_H, SPEED_M_S = 300.0, 2.0  # 3000 counts of 0.1 t/h; 200 counts of 0.01 m/s
FLOW_KG_S = SCALE_T_H / 3.6
MODEL = [Parameter("feed_timeout", value=0.5), Parameter("diagnostic_period", value=0.1)]


def plant_feed_parameters(port: int) -> list[Parameter[Any]]:
    return [
        Parameter("period", value=0.05),
        Parameter("particle_size.source", value="parameter"),
        Parameter("particle_size.value", value=SIZE_M),
        Parameter("mass_flow.source", value="modbus"),
        Parameter("mass_flow.address", value=2),
        Parameter("mass_flow.scale", value=0.1),
        Parameter("mass_flow.unit", value="t/h"),
        Parameter("belt_speed.source", value="modbus"),
        Parameter("belt_speed.address", value=3),
        Parameter("belt_speed.scale", value=0.01),
        Parameter("modbus.host", value=HOST),
        Parameter("modbus.port", value=port),
        Parameter("modbus.max_backoff", value=0.2),
        Parameter("diagnostic_period", value=0.1),
    ]


class FeedStatuses:
    """The plant_feed's statuses on /diagnostics."""

    def __init__(self, ros: RosHarness) -> None:
        self.ros = ros
        self.received: list[DiagnosticStatus] = []
        ros.node("feed_listener").create_subscription(
            DiagnosticArray,
            "/diagnostics",
            lambda m: self.received.extend(s for s in m.status if s.name == "/plant_feed: feed"),
            STREAM_QOS,
        )

    def wait_for(self, level: Level, containing: str = "") -> DiagnosticStatus:
        def newest() -> bool:
            return bool(self.received) and (
                self.received[-1].level[0] == level and containing in self.received[-1].message
            )

        self.ros.spin_until(newest, awaiting=f"plant_feed {level.name} {containing!r}")
        return self.received[-1]


def test_the_model_fed_from_the_plc_predicts_as_from_the_topics_and_rides_out_an_outage(
    ros: RosHarness,
) -> None:
    port = free_port()
    statuses = FeedStatuses(ros)
    from_plc = ModelProbe(ros)  # listens to the model in / (it publishes no feed here)
    by_topics = ModelProbe(ros, namespace="/by_topics")
    ros.add(LateralForceModelNode(context=ros.context, parameter_overrides=MODEL))
    ros.add(
        LateralForceModelNode(
            context=ros.context, namespace="/by_topics", parameter_overrides=MODEL
        )
    )
    with LoopbackModbusServer(port) as server:
        server.set_registers(2, [3000, 200])
        ros.add(PlantFeedNode(context=ros.context, parameter_overrides=plant_feed_parameters(port)))
        publishing = statuses.wait_for(Level.OK, "publishing")
        assert values(publishing)["mass_flow"] == (
            f"modbus {HOST}:{port} unit 1 input register 2 (int16 x 0.1 t/h)"
        )
        assert values(publishing)["particle_size"] == "parameter particle_size.value"
        by_topics.wait_for_model()
        by_topics.feed(size=SIZE_M, flow=FLOW_KG_S, speed=SPEED_M_S)
        expected = by_topics.wait_for_forces(1).wrench.force.x
        from_plc.wait_for_status(Level.OK, "predicting")
        count = len(from_plc.forces)
        assert from_plc.wait_for_forces(count + 3).wrench.force.x == pytest.approx(
            expected, rel=1e-12
        )
        ros.spin_until(
            lambda: values(from_plc.statuses[-1]).get("belt_speed_measured") == "true",
            awaiting="the model to report the measured belt speed",
        )
        status = from_plc.statuses[-1]
        assert float(values(status)["mass_flow_kg_s"]) == pytest.approx(FLOW_KG_S)
        assert float(values(status)["belt_speed_m_s"]) == pytest.approx(SPEED_M_S)
        # where the input comes from (the probe publishes on the feed topics too, silently)
        assert values(status)["mass_flow_from"] == "/model_probe, /plant_feed"

        assert float(values(publishing)["last_output_s_ago"]) < 1.0  # it publishes
        server.stop()
        down = statuses.wait_for(Level.ERROR, "source down")
        assert f"{HOST}:{port} unit 1" in down.message
        from_plc.wait_for_status(Level.STALE)
        server.start()
        server.set_registers(2, [3000, 200])
        statuses.wait_for(Level.OK, "publishing")
        from_plc.wait_for_status(Level.OK, "predicting")
        assert set(server.request_codes) == {READ_INPUT}


@pytest.mark.parametrize(
    ("overrides", "said"),
    [
        ({}, "nothing to publish: set particle_size.source"),
        ({"mass_flow.source": "parameter"}, "mass_flow.value must be set above 0, got 0.0"),
        (
            {"mass_flow.source": "modbus", "mass_flow.scale": 0.0},
            "mass_flow.scale must be finite and not 0",
        ),
    ],
)
def test_a_feed_it_cannot_publish_is_refused_at_start(
    ros: RosHarness, overrides: dict[str, Any], said: str
) -> None:
    parameters = [Parameter(name, value=value) for name, value in overrides.items()]
    with pytest.raises(ParameterError, match=said):
        PlantFeedNode(context=ros.context, parameter_overrides=parameters)


def test_a_bad_reply_from_the_plc_is_an_error_with_its_reason_and_never_a_value(
    ros: RosHarness,
) -> None:
    port = free_port()
    statuses = FeedStatuses(ros)
    flows: list[float] = []
    ros.node("flow_listener").create_subscription(
        Float64, "feed/mass_flow", lambda m: flows.append(m.data), STREAM_QOS
    )
    with LoopbackModbusServer(port) as server:
        server.set_registers(2, [3000, 200])
        ros.add(PlantFeedNode(context=ros.context, parameter_overrides=plant_feed_parameters(port)))
        statuses.wait_for(Level.OK, "publishing")
        ros.spin_until(lambda: len(flows) > 3, awaiting="mass flows from the PLC")
        server.answer_badly("short", "wrong_function")
        short = statuses.wait_for(Level.ERROR, "reply of 1 registers to a read of 2")
        assert short.message.startswith(f"source down: {HOST}:{port} unit 1: ")
        ros.spin_until(
            lambda: any(
                "reply with function code 3 to a read with 4" in s.message
                for s in statuses.received
            ),
            awaiting="the wrong function code reported",
        )
        statuses.wait_for(Level.OK, "publishing")
        after = len(flows)
        ros.spin_until(lambda: len(flows) > after + 3, awaiting="mass flows again")
    assert server.faulty_replies_sent == 2
    assert flows == pytest.approx([FLOW_KG_S] * len(flows))  # nothing of the bad replies


def test_a_plc_outage_leaves_no_prediction_from_held_inputs_and_the_plc_sees_it(
    ros: RosHarness,
) -> None:
    """The belt scale's PLC stops answering while the particle size, a fixed parameter,
    keeps coming: the model publishes nothing from the held mass flow, so the supervisor's
    stale_prediction opens and the PLC reading the alarm registers sees it.
    """
    plc_port, alarm_port = free_port(), free_port()
    feed_timeout = 0.5
    flows: list[Time] = []
    forces: list[WrenchStamped] = []
    listener = ros.node("listener")
    listener.create_subscription(
        Float64, "feed/mass_flow", lambda _: flows.append(listener.get_clock().now()), STREAM_QOS
    )
    listener.create_subscription(WrenchStamped, "model/lateral_force", forces.append, STREAM_QOS)
    ros.add(
        LateralForceModelNode(
            context=ros.context,
            parameter_overrides=[*MODEL, Parameter("feed_timeout", value=feed_timeout)],
        )
    )
    ros.add(
        SupervisorNode(
            context=ros.context,
            parameter_overrides=[
                Parameter("alarm_server.enabled", value=True),
                Parameter("alarm_server.port", value=alarm_port),
                Parameter("recording.enabled", value=False),
                Parameter("stale_timeout", value=0.5),
                Parameter("diagnostic_period", value=0.1),
            ],
        )
    )
    alarms = ModbusTcpClient(HOST, port=alarm_port, timeout=2.0, retries=0)

    def header() -> list[int]:
        response = alarms.read_input_registers(0, count=32, device_id=1)
        return [] if response.isError() else list(response.registers)

    def prediction_stale(registers: list[int]) -> bool:
        return registers[15] == Level.STALE and bool(registers[23] & 1 << PREDICTION_STALE)

    with LoopbackModbusServer(plc_port) as plc:
        plc.set_registers(2, [3000, 200])
        ros.add(
            PlantFeedNode(context=ros.context, parameter_overrides=plant_feed_parameters(plc_port))
        )
        assert alarms.connect()
        ros.spin_until(
            lambda: len(forces) > 5 and not prediction_stale(header()),
            awaiting="predictions from the PLC's feed",
        )
        plc.stop()
        ros.spin_until(lambda: prediction_stale(header()), awaiting="stale_prediction on the PLC")
        last_flow = flows[-1]
        newest = max(Time.from_msg(f.header.stamp) for f in forces)
        # the model may predict until its feed_timeout after the last mass flow, one
        # particle size later at most (0.05 s apart), and never after
        assert (newest - last_flow).nanoseconds / 1e9 <= feed_timeout + 0.1
        assert len(flows) == len([f for f in flows if f <= last_flow])
        plc.start()
        plc.set_registers(2, [3000, 200])
        ros.spin_until(
            lambda: not prediction_stale(header()), awaiting="the prediction back on the PLC"
        )
        ros.spin_until(
            lambda: newest < Time.from_msg(forces[-1].header.stamp), awaiting="predictions again"
        )
    alarms.close()


def test_a_signed_register_that_no_feed_can_hold_is_flagged_in_its_status_and_not_published(
    ros: RosHarness,
) -> None:
    """0x8000 and 0xFFFF read as int16 are -3276.8 t/h and -0.01 m/s: the feed says WARN,
    naming each, and publishes neither.
    """
    port = free_port()
    statuses = FeedStatuses(ros)
    flows: list[float] = []
    speeds: list[float] = []
    probe = ros.node("feed_listener_2")
    probe.create_subscription(Float64, "feed/mass_flow", lambda m: flows.append(m.data), STREAM_QOS)
    probe.create_subscription(Float64, "belt/speed", lambda m: speeds.append(m.data), STREAM_QOS)
    with LoopbackModbusServer(port) as server:
        server.set_registers(2, [3000, 200])
        ros.add(PlantFeedNode(context=ros.context, parameter_overrides=plant_feed_parameters(port)))
        statuses.wait_for(Level.OK, "publishing")
        server.set_registers(2, [0x8000, 0xFFFF])
        flagged = statuses.wait_for(Level.WARN, "implausible belt_speed -0.01 m/s")
        assert "implausible mass_flow -910.222 kg/s (check modbus.data_type and the scale)" in (
            flagged.message
        )
        assert "dropped (not published)" in flagged.message
    assert min(flows, default=0.0) > 0
    assert min(speeds, default=0.0) > 0
