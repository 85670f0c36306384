"""The graph agrees with msg_schemas/topics.yaml, and namespaces keep conveyors apart."""

from __future__ import annotations

from pathlib import Path

import yaml
from model_probe import ModelProbe, values
from ros_harness import RosHarness

from pipe_conveyor_monitor.detection.levels import Level
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode

CONTRACT = yaml.safe_load(
    (Path(__file__).parents[2] / "msg_schemas" / "topics.yaml").read_text(encoding="utf-8")
)
INFRASTRUCTURE = {"/rosout", "/parameter_events"}


def contract_topics(node_name: str, role: str, namespace: str) -> set[tuple[str, str]]:
    """(fully qualified topic, type) of the contract's topics ``node_name`` has ``role`` in."""
    return {
        (
            t["name"] if t["name"].startswith("/") else f"{namespace.rstrip('/')}/{t['name']}",
            t["type"],
        )
        for t in CONTRACT["topics"]
        if node_name in t[role]
    }


def graph_topics(names_and_types: list[tuple[str, list[str]]]) -> set[tuple[str, str]]:
    return {
        (name, kind)
        for name, kinds in names_and_types
        for kind in kinds
        if name not in INFRASTRUCTURE
    }


def test_every_contract_entry_is_complete() -> None:
    for topic in CONTRACT["topics"]:
        assert set(topic) == {"name", "type", "publishers", "subscribers", "qos", "units", "fields"}
        assert topic["qos"] in CONTRACT["qos_profiles"]
        assert topic["fields"]


def test_the_model_node_publishes_and_subscribes_exactly_what_the_contract_says(
    ros: RosHarness,
) -> None:
    namespace = "/conveyor_7"
    ros.add(LateralForceModelNode(context=ros.context, namespace=namespace))
    observer = ros.node("contract_observer")
    expected_publications = contract_topics("lateral_force_model", "publishers", namespace)
    expected_subscriptions = contract_topics("lateral_force_model", "subscribers", namespace)

    def published() -> set[tuple[str, str]]:
        return graph_topics(
            observer.get_publisher_names_and_types_by_node("lateral_force_model", namespace)
        )

    def subscribed() -> set[tuple[str, str]]:
        return graph_topics(
            observer.get_subscriber_names_and_types_by_node("lateral_force_model", namespace)
        )

    ros.spin_until(
        lambda: published() == expected_publications and subscribed() == expected_subscriptions,
        awaiting=f"the graph to show publications {sorted(expected_publications)} "
        f"and subscriptions {sorted(expected_subscriptions)}",
    )


def test_two_conveyors_in_one_graph_do_not_hear_each_other(ros: RosHarness) -> None:
    for namespace in ("/conveyor_1", "/conveyor_2"):
        ros.add(LateralForceModelNode(context=ros.context, namespace=namespace))
    first, second = ModelProbe(ros, "/conveyor_1"), ModelProbe(ros, "/conveyor_2")
    first.wait_for_model()
    second.wait_for_model()
    first.feed(flow=40.0, size=0.03)
    first.wait_for_forces(1)
    second.wait_for_more_statuses(2)
    assert second.forces == []
    assert second.fill_ratios == []
    assert second.statuses[-1].level[0] == Level.ERROR
    assert second.statuses[-1].message.startswith("no feed yet")
    assert values(first.wait_for_status(Level.OK))["particle_size_m"] == "0.03"
