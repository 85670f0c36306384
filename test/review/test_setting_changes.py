"""The settings as they were at each moment: a plant (fixed feed, the model, the simulated
rig, the supervisor) records while ``absolute_limit`` and ``prediction_tolerance`` are set live and
the gauge is tared; the review lists each change at its time, and redetection with the
recorded settings applies each change at its time, reproducing exactly the incidents the
supervisor raised across them.
"""

from __future__ import annotations

import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from model_probe import values
from rclpy.client import Client
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import RosHarness
from std_srvs.srv import Trigger

from pipe_conveyor_monitor.core.units import NS_PER_S, nanoseconds
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.review.recordings import RecordedMessage
from pipe_conveyor_monitor.review.setting_changes import PARAMETER_EVENTS, changes_of
from pipe_conveyor_monitor.tools.review import main as review_main

pytestmark = pytest.mark.ros

FEED = [
    Parameter("particle_size.source", value="parameter"),
    Parameter("particle_size.value", value=0.03),
    Parameter("mass_flow.source", value="parameter"),
    Parameter("mass_flow.value", value=83.3),
    Parameter("belt_speed.source", value="parameter"),
    Parameter("belt_speed.value", value=2.0),
]


def spin_for(ros: RosHarness, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    ros.spin_until(lambda: time.monotonic() > deadline, awaiting=f"{seconds} s of the plant")


@pytest.fixture(scope="module")
def changed_recording(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The supervisor's files of a run with two live changes of the limit, one of the
    tolerance and a tare.
    """
    directory = tmp_path_factory.mktemp("changes")
    with RosHarness() as ros:
        ros.add(PlantFeedNode(context=ros.context, parameter_overrides=FEED))
        ros.add(LateralForceModelNode(context=ros.context))
        ros.add(
            StrainSensorNode(
                context=ros.context,
                parameter_overrides=[
                    Parameter("state_directory", value=str(directory / "state")),
                    Parameter("tare_window", value=0.3),
                    Parameter("tare_max_deviation", value=1.0e-3),  # the belt is loaded
                ],
            )
        )
        supervisor = ros.add(
            SupervisorNode(
                context=ros.context,
                parameter_overrides=[
                    Parameter("recording.directory", value=str(directory / "recordings")),
                    Parameter("rerun.mode", value="none"),
                ],
            )
        )
        probe = ros.node("probe")
        events: list[DiagnosticStatus] = []
        probe.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
        client = AsyncParameterClient(probe, "/supervisor")
        tare: Client[Trigger.Request, Trigger.Response] = probe.create_client(
            Trigger, "/strain_sensor/tare"
        )
        ros.spin_until(client.services_are_ready, awaiting="the supervisor's parameters")
        ros.spin_until(tare.service_is_ready, awaiting="the tare service")
        spin_for(ros, 1.0)

        def set_parameter(name: str, value: Any) -> None:
            future = client.set_parameters([Parameter(name, value=value)])
            ros.spin_until(future.done, awaiting=f"{name} set")
            assert future.result().results[0].successful  # type: ignore[union-attr]

        def opened(rule: str, state: str) -> bool:
            return any(
                values(e).get("rule") == rule and values(e)["state"] == state for e in events
            )

        set_parameter("absolute_limit", 5.0)
        ros.spin_until(lambda: opened("absolute_limit", "opened"), awaiting="the overload")
        spin_for(ros, 0.5)
        set_parameter("prediction_tolerance", 2.0)
        set_parameter("absolute_limit", 150.0)
        ros.spin_until(lambda: opened("absolute_limit", "cleared"), awaiting="the clearing")
        future = tare.call_async(Trigger.Request())
        ros.spin_until(future.done, awaiting="the tare")
        assert future.result().success  # type: ignore[union-attr]
        spin_for(ros, 1.0)
        ros.executor.remove_node(supervisor)
        supervisor.destroy_node()
        return list(supervisor.recorder_status().files)


def test_the_review_lists_every_change_of_the_suite_at_its_time(
    changed_recording: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert review_main(list(map(str, changed_recording))) == 0
    text = capsys.readouterr().out
    section = text[text.index("setting changes (") : text.index("incidents (")]
    lines = section.splitlines()[1:]
    said = [line.split(" s  ", 1)[1] for line in lines]
    assert said == [
        "/supervisor absolute_limit = 5.0",
        "/supervisor prediction_tolerance = 2.0",
        "/supervisor absolute_limit = 150.0",
        said[3],
    ]
    assert said[3].startswith("/strain_sensor strain_offsets = [")
    times = [float(line.split(" s  ", 1)[0]) for line in lines]
    assert times == sorted(times)
    assert times[0] > 0.5


def test_redetection_applies_each_change_at_its_time_and_raises_exactly_the_recorded(
    changed_recording: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert review_main([*map(str, changed_recording), "--redetect"]) == 0
    out = capsys.readouterr().out
    comparison = out[out.index("redetected with ") :]
    heading, *rows = comparison.splitlines()
    found, recorded = heading.split(": ", 1)[1].split(" incidents (")
    assert heading.startswith("redetected with the recorded settings: ")
    assert found == recorded.split(" ")[0]
    assert any("absolute_limit on gauge_0" in row for row in rows)
    assert all("as recorded" in row for row in rows), comparison


def parameter_event(stamp_ns: int, log_time_ns: int) -> RecordedMessage:
    """A recorded /parameter_events message setting the supervisor's absolute_limit to 5."""
    event = SimpleNamespace(
        node="/supervisor",
        stamp=SimpleNamespace(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S),
        new_parameters=[],
        changed_parameters=[
            SimpleNamespace(name="absolute_limit", value=SimpleNamespace(type=3, double_value=5.0))
        ],
    )
    return RecordedMessage(
        PARAMETER_EVENTS, "rcl_interfaces/msg/ParameterEvent", log_time_ns, b"", lambda _: event
    )


@pytest.mark.parametrize(
    ("stamp_s", "taken_s"),
    [
        (99.9, 99.9),  # the node's stamp: it set the limit 0.1 s before the recorder heard of it
        (0.0, 100.0),  # no stamp: the receipt
        (100.5, 100.0),  # a stamp after the receipt cannot be: the receipt
        (90.0, 100.0),  # 10 s on the way cannot be either
    ],
)
def test_a_change_is_dated_when_the_node_set_it_if_its_stamp_can_say_so(
    stamp_s: float, taken_s: float
) -> None:
    message = parameter_event(nanoseconds(stamp_s), nanoseconds(100.0))
    (change,) = changes_of(message)
    assert (change.time_ns, change.node, change.name, change.value) == (
        nanoseconds(taken_s),
        "/supervisor",
        "absolute_limit",
        "5.0",
    )
