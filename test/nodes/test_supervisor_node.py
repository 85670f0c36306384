"""The supervisor node on its own: recording other topics, and monitoring on when recording
and the viewer fail.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from mcap_files import read_with_rosbags
from model_probe import values
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_rosout_default
from ros_harness import RosHarness
from std_msgs.msg import String

from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.ros


def start(ros: RosHarness, *overrides: Parameter[Any]) -> SupervisorNode:
    return ros.add(SupervisorNode(context=ros.context, parameter_overrides=list(overrides)))


def test_with_all_topics_it_records_a_topic_outside_the_contract(
    ros: RosHarness, tmp_path: Path
) -> None:
    latched = QoSProfile(
        depth=50,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    publisher = ros.node("operator_notes").create_publisher(String, "/operator/notes", latched)
    for k in range(20):
        publisher.publish(String(data=f"note {k}"))
    supervisor = start(
        ros,
        Parameter("recording.directory", value=str(tmp_path)),
        Parameter("recording.all_topics", value=True),
        Parameter("diagnostic_period", value=60.0),  # nothing of its own to record meanwhile
    )
    ros.spin_until(
        lambda: supervisor.recorder_status().written >= 20, awaiting="the notes recorded"
    )
    ros.executor.remove_node(supervisor)
    supervisor.destroy_node()
    recorded = read_with_rosbags(list(supervisor.recorder_status().files))
    notes = [r.message.data for r in recorded if r.topic == "/operator/notes"]
    assert notes == [f"note {k}" for k in range(20)]  # the latched history, through matched QoS


def test_monitoring_goes_on_when_recording_and_the_viewer_fail(
    ros: RosHarness, tmp_path: Path
) -> None:
    blocker = tmp_path / "not_a_directory"
    blocker.write_text("a file where the recordings should go", encoding="utf-8")
    probe = ros.node("probe")
    statuses: list[DiagnosticStatus] = []
    events: list[DiagnosticStatus] = []
    probe.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
    )
    probe.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
    logged: list[str] = []
    probe.create_subscription(
        Log, "/rosout", lambda m: logged.append(m.msg), qos_profile_rosout_default
    )
    measured = probe.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    predicted = probe.create_publisher(WrenchStamped, "model/lateral_force", STREAM_QOS)
    start(
        ros,
        Parameter("recording.directory", value=str(blocker / "recordings")),
        Parameter("rerun.mode", value="save"),
        Parameter("rerun.path", value=str(blocker / "monitor.rrd")),
        Parameter("diagnostic_period", value=0.1),
        Parameter("debounce", value=0.0),
    )
    ros.spin_until(
        lambda: measured.get_subscription_count() > 0 and predicted.get_subscription_count() > 0,
        awaiting="the supervisor subscribed",
    )
    prediction = WrenchStamped()
    prediction.wrench.force.x = 30.0
    predicted.publish(prediction)
    ros.spin_until(
        lambda: any(
            s.name == "/supervisor: overload" and values(s)["predicted_force_n"] == "30"
            for s in statuses
        ),
        awaiting="the prediction taken",
    )
    force = WrenchStamped()
    force.header.stamp = probe.get_clock().now().to_msg()
    force.header.frame_id = "gauge_0"
    force.wrench.force.x = 60.0
    measured.publish(force)
    ros.spin_until(lambda: bool(events), awaiting="the overload event")
    assert values(events[0])["rule"] == "exceeds_prediction"

    def latest(part: str) -> DiagnosticStatus:
        return [s for s in statuses if s.name == f"/supervisor: {part}"][-1]

    recording = latest("recording")
    assert recording.level == b"\x02"
    assert recording.message.startswith("cannot open")
    assert int(values(recording)["not_written"]) > 0
    viewer = latest("rerun")
    assert viewer.level == b"\x01"
    assert viewer.message.startswith("rerun save:")
    ros.spin_until(
        lambda: (
            any("recording failed, monitoring goes on: cannot open" in m for m in logged)
            and any("viewer stopped, monitoring goes on: rerun save:" in m for m in logged)
        ),
        awaiting="the failures in the log",
    )


def test_a_threshold_set_live_takes_effect_and_one_out_of_range_is_refused(
    ros: RosHarness, tmp_path: Path
) -> None:
    probe = ros.node("probe")
    events: list[DiagnosticStatus] = []
    probe.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
    measured = probe.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    start(ros, Parameter("recording.directory", value=str(tmp_path)))
    client = AsyncParameterClient(probe, "/supervisor")
    ros.spin_until(client.services_are_ready, awaiting="the parameter services")

    def set_limit(newtons: float) -> Any:
        future = client.set_parameters([Parameter("absolute_limit", value=newtons)])
        ros.spin_until(future.done, awaiting="set_parameters")
        return future.result().results[0]  # type: ignore[union-attr]

    assert not set_limit(-1.0).successful
    assert set_limit(50.0).successful
    ros.spin_until(lambda: measured.get_subscription_count() > 0, awaiting="the subscription")
    force = WrenchStamped()
    force.header.stamp = probe.get_clock().now().to_msg()
    force.header.frame_id = "gauge_0"
    force.wrench.force.x = 60.0
    measured.publish(force)
    ros.spin_until(lambda: bool(events), awaiting="the overload event")
    assert (values(events[0])["rule"], values(events[0])["limit"]) == ("absolute_limit", "50")
    assert events[0].level == b"\x02"
