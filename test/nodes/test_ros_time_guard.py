"""No other node can take a node's time: use_sim_time is read-only at run time, and a
/clock that is no time is refused and counted, the node going on.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from loopback import free_port
from model_probe import values
from processes import start
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_harness import RosHarness
from rosgraph_msgs.msg import Clock

from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.ros

CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
NODES: dict[str, Callable[..., Node]] = {
    "strain_sensor": StrainSensorNode,
    "lateral_force_model": LateralForceModelNode,
    "plant_feed": lambda **kw: PlantFeedNode(
        parameter_overrides=[
            Parameter("particle_size.source", value="parameter"),
            Parameter("particle_size.value", value=0.03),
        ],
        **kw,
    ),
    "supervisor": lambda **kw: SupervisorNode(
        parameter_overrides=[Parameter("recording.enabled", value=False)], **kw
    ),
}


@pytest.mark.parametrize("name", sorted(NODES))
def test_use_sim_time_cannot_be_switched_at_run_time(ros: RosHarness, name: str) -> None:
    node = ros.add(NODES[name](context=ros.context))
    (result,) = node.set_parameters([Parameter("use_sim_time", value=True)])
    assert not result.successful
    assert result.reason == "use_sim_time is read-only at run time: restart the node with the value"
    assert node.get_parameter("use_sim_time").value is False


def clock(sec: int, nanosec: int = 0) -> Clock:
    return Clock(clock=TimeMsg(sec=sec, nanosec=nanosec))


def test_a_clock_that_is_no_time_is_refused_and_counted_and_the_supervisor_goes_on(
    tmp_path: Path, ros: RosHarness
) -> None:
    """The supervisor command on use_sim_time, as a replay runs it, fed a negative /clock and
    one with a nanosecond field of a second or more between good ones.
    """
    statuses: list[DiagnosticStatus] = []
    node = ros.node("replay")
    node.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
    )
    ticks = node.create_publisher(Clock, "/clock", CLOCK_QOS)
    supervisor = start(
        "supervisor",
        [
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            f"recording.directory:={tmp_path / 'recordings'}",
            "-p",
            "diagnostic_period:=0.1",
            "-p",
            f"alarm_server.port:={free_port()}",
        ],
        tmp_path,
    )
    try:
        ros.spin_until(lambda: ticks.get_subscription_count() > 0, awaiting="the supervisor")
        now = [1_800_000_000]
        bad: list[Clock] = []

        def tick() -> None:
            """The next /clock, 50 ms apart: the bad one, if any, every other time."""
            if bad and now[0] % 2:
                ticks.publish(bad[0])
            else:
                ticks.publish(clock(now[0]))
            now[0] += 1

        def refused() -> int:
            named = [s for s in statuses if s.name == "/supervisor: inputs"]
            return int(values(named[-1]).get("refused./clock.malformed", "0")) if named else 0

        def ticking(predicate: Callable[[], bool]) -> Callable[[], bool]:
            def check() -> bool:
                tick()
                return predicate()

            return check

        ros.spin_until(ticking(lambda: bool(statuses)), awaiting="the supervisor reporting")
        # the subscription keeps one /clock: a bad one a good one overtakes is never taken,
        # so each goes again until it is counted
        for message in (clock(-5), clock(now[0], 2_000_000_000)):
            bad[:] = [message]
            before = refused()
            ros.spin_until(ticking(lambda b=before: refused() > b), awaiting=f"{message} refused")  # type: ignore[misc]
        bad.clear()
        reported = len(statuses)
        ros.spin_until(
            ticking(lambda: len(statuses) > reported + 10), awaiting="it goes on reporting"
        )
        assert supervisor.poll() is None
    finally:
        supervisor.terminate()
        output, _ = supervisor.communicate(timeout=30)
    assert supervisor.returncode == 0, output
    assert "refused /clock: time -5 s is negative (further ones are counted)" in output
    assert "Traceback" not in output
