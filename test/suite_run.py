"""The whole suite in one process on a lump scenario, watched by an observer that hears every
contract topic the way the supervisor does. The nodes start only once the supervisor and the
observer have matched every publisher, so the first sample of the rig is the first received.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from model_probe import values
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from pipe_conveyor_monitor.acquisition.sources.scenario import load_scenario
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.nodes.messages import message_class, stamp_ns
from pipe_conveyor_monitor.nodes.qos import CONTRACT_QOS
from pipe_conveyor_monitor.nodes.scenario_feed import ScenarioFeedNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.nodes.topic_contract import contract_topics
from pipe_conveyor_monitor.tools.monitor import build_nodes

GRAPH_INFRASTRUCTURE = ("/rosout", "/parameter_events")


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
        """Messages received per topic (topics with none left out)."""
        return {topic: len(messages) for topic, messages in self.received.items() if messages}


@dataclasses.dataclass
class SuiteRun:
    """The running suite: the supervisor, the other nodes, the observer."""

    ros: RosHarness
    supervisor: SupervisorNode
    others: list[Node]
    observer: Observer

    @property
    def feed(self) -> ScenarioFeedNode:
        (feed,) = [n for n in self.others if isinstance(n, ScenarioFeedNode)]
        return feed

    def events(self, *, state: str, rule: str) -> list[DiagnosticStatus]:
        """The supervisor/overload events of ``rule`` that ``state`` (opened or cleared)."""
        topic = self.supervisor.resolve_topic_name("supervisor/overload")
        return [
            s
            for s in self.observer.received[topic]
            if (values(s)["state"], values(s)["rule"]) == (state, rule)
        ]

    def first_sample_s(self) -> float:
        """Stamp of the first measured force, s: the rig's clock starts at its first sample."""
        return min(stamp_ns(m) for m in self.observer.received["/belt/lateral_force"]) / NS_PER_S

    def stop_publishers(self) -> None:
        """Stop spinning every node but the supervisor. They are destroyed with the harness,
        once its executor has shut down: a callback of theirs may still be running on a
        worker thread now, and would publish through a destroyed publisher.
        """
        for node in self.others:
            self.ros.executor.remove_node(node)


def start_suite(
    ros: RosHarness,
    scenario_path: Path,
    output: Path,
    supervisor_overrides: Sequence[Parameter[Any]] = (),
) -> SuiteRun:
    """The suite of ``monitor`` on ``scenario_path``, recording to ``output``; returns once
    every node spins.
    """
    supervisor, others = build_nodes(
        ros.context, load_scenario(scenario_path), scenario_path, output, supervisor_overrides
    )
    observer = Observer(ros.node("observer"))
    ros.add(supervisor)
    publishers = [
        p for node in others for p in node.publishers if p.topic_name not in GRAPH_INFRASTRUCTURE
    ]
    ros.spin_until(
        lambda: all(p.get_subscription_count() >= 2 for p in publishers),
        awaiting="every publisher matched by the supervisor and the observer",
    )
    for node in others:
        ros.add(node)
    return SuiteRun(ros, supervisor, others, observer)
