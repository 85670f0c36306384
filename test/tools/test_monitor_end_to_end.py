"""The whole suite in one process on a scenario: the overload is detected from the stamps,
and the MCAP holds exactly what was published, read back with rosbags.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from mcap_files import counts, read_with_rosbags
from model_probe import values
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from rrd_files import column_values, read_rrd
from scenario_files import lump_scenario
from sensor_probe import NS_PER_S, stamp_ns

from pipe_conveyor_monitor.acquisition.sources.scenario import load_scenario
from pipe_conveyor_monitor.nodes.executors import MonitorExecutor
from pipe_conveyor_monitor.nodes.messages import message_class
from pipe_conveyor_monitor.nodes.qos import CONTRACT_QOS
from pipe_conveyor_monitor.nodes.scenario_feed import ScenarioFeedNode
from pipe_conveyor_monitor.nodes.topic_contract import contract_topics
from pipe_conveyor_monitor.tools.monitor import build_nodes

LUMP_START_S, DEBOUNCE_S = 2.5, 0.5
FILTER_DELAY_S = 0.05  # group delay of the 4th-order 20 Hz Butterworth is about 0.03 s


class Observer:
    """Subscribes to every contract topic as the supervisor does, and keeps what arrives."""

    def __init__(self, node: Node) -> None:
        self.received: dict[str, list[Any]] = {}
        for topic in contract_topics():
            name = node.resolve_topic_name(topic.name)
            self.received[name] = []
            node.create_subscription(
                message_class(topic.type_name),
                name,
                self.received[name].append,
                CONTRACT_QOS[topic.qos],
            )

    def counts(self) -> dict[str, int]:
        return {topic: len(messages) for topic, messages in self.received.items() if messages}


@pytest.fixture
def ros() -> Any:
    with RosHarness(executor=MonitorExecutor) as harness:
        yield harness


def test_the_injected_overload_is_warned_within_debounce_and_every_message_is_recorded(
    ros: RosHarness, tmp_path: Path
) -> None:
    scenario_path = lump_scenario(
        tmp_path / "lump.yaml", duration=5.0, lump_start=LUMP_START_S, lump_duration=2.0
    )
    scenario = load_scenario(scenario_path)
    output = tmp_path / "recordings"
    supervisor, others = build_nodes(
        ros.context,
        scenario,
        scenario_path,
        output,
        # transitions only, and no staleness while the suite is being stopped
        [Parameter("diagnostic_period", value=60.0), Parameter("stale_timeout", value=60.0)],
    )
    observer = Observer(ros.node("observer"))
    ros.add(supervisor)
    publishers = [
        p
        for node in others
        for p in node.publishers
        if p.topic_name not in ("/rosout", "/parameter_events")
    ]
    ros.spin_until(
        lambda: all(p.get_subscription_count() >= 2 for p in publishers),
        awaiting="every publisher matched by the supervisor and the observer",
    )
    for node in others:
        ros.add(node)
    (feed,) = [n for n in others if isinstance(n, ScenarioFeedNode)]
    overload = supervisor.resolve_topic_name("supervisor/overload")

    def warned() -> list[DiagnosticStatus]:
        return [s for s in observer.received[overload] if values(s)["state"] == "opened"]

    ros.spin_until(lambda: bool(warned()), awaiting="the overload event", timeout_s=15.0)
    ros.spin_until(lambda: feed.finished, awaiting="the end of the scenario", timeout_s=15.0)

    # the latency from the stamps: the rig's clock starts at its first sample
    forces = observer.received["/belt/lateral_force"]
    lump_start = min(stamp_ns(m) for m in forces) / NS_PER_S + LUMP_START_S
    (event,) = warned()
    detected = float(values(event)["time_s"])
    assert values(event)["rule"] == "exceeds_prediction"
    assert DEBOUNCE_S <= detected - lump_start <= DEBOUNCE_S + FILTER_DELAY_S
    diagnostics = [
        s
        for array in observer.received["/diagnostics"]
        for s in array.status
        if s.name == "/supervisor: overload"
    ]
    assert any(s.level == b"\x01" and "exceeds_prediction" in s.message for s in diagnostics)

    # stop the publishers, let what is in flight arrive, then finish the file
    for node in others:
        ros.executor.remove_node(node)
        node.destroy_node()
    ros.spin_until(
        lambda: supervisor.recorder_status().written == sum(observer.counts().values()),
        awaiting="the recorder to have written what the observer received",
    )
    ros.executor.remove_node(supervisor)
    supervisor.destroy_node()

    recorded = read_with_rosbags(sorted(output.glob("*.mcap")))
    assert counts(recorded) == observer.counts()
    recorded_forces = [
        r.message.wrench.force.x for r in recorded if r.topic == "/belt/lateral_force"
    ]
    assert recorded_forces == [m.wrench.force.x for m in forces]
    assert supervisor.recorder_status().not_written == 0
    # the viewer got the same force series
    rrd = read_rrd(output / "monitor.rrd")
    assert column_values(rrd, "/conveyor/force/measured/gauge_0") == recorded_forces
