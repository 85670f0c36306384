"""The graph agrees with msg_schemas/topics.yaml, and namespaces keep conveyors apart."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from model_probe import ModelProbe, values
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSReliabilityPolicy
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.qos import CONTRACT_QOS
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.ros

CONTRACT = yaml.safe_load(
    (Path(__file__).parents[2] / "msg_schemas" / "topics.yaml").read_text(encoding="utf-8")
)
INFRASTRUCTURE = {"/rosout", "/parameter_events"}
SUPERVISOR_SUBSCRIPTIONS = {
    # decoded for detection and the viewer
    ("belt/lateral_force", "geometry_msgs/msg/WrenchStamped"),
    ("model/lateral_force", "geometry_msgs/msg/WrenchStamped"),
    ("model/fill_ratio", "std_msgs/msg/Float64"),
    ("feed/particle_size", "std_msgs/msg/Float64"),
    ("feed/mass_flow", "std_msgs/msg/Float64"),
    ("belt/strain", "geometry_msgs/msg/Vector3Stamped"),
    # recorded only
    ("model/lateral_force_interval", "geometry_msgs/msg/WrenchStamped"),
    ("belt/speed", "std_msgs/msg/Float64"),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    ("supervisor/overload", "diagnostic_msgs/msg/DiagnosticStatus"),
    ("station/pattern", "diagnostic_msgs/msg/DiagnosticStatus"),
    ("station/net_force", "geometry_msgs/msg/Vector3Stamped"),
}
"""What the supervisor must hear, written here: it builds its subscriptions from the
contract file, so the file cannot be the test's expectation for it."""


def qualified(name: str, namespace: str) -> str:
    return name if name.startswith("/") else f"{namespace.rstrip('/')}/{name}"


def contract_topics(node_name: str, role: str, namespace: str) -> set[tuple[str, str]]:
    """(fully qualified topic, type) of the contract's topics ``node_name`` has ``role`` in."""
    return {
        (qualified(t["name"], namespace), t["type"])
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
    for service in CONTRACT["services"]:
        assert set(service) == {"name", "type", "servers", "fields"}


NODES: dict[str, Callable[..., Node]] = {
    "lateral_force_model": LateralForceModelNode,
    "plant_feed": PlantFeedNode,
    "strain_sensor": StrainSensorNode,
    "supervisor": SupervisorNode,
}
PARAMETER_SERVICES = {
    "describe_parameters",
    "get_parameter_types",
    "get_parameters",
    "get_type_description",
    "list_parameters",
    "set_parameters",
    "set_parameters_atomically",
}
DURABILITY = {
    "volatile": QoSDurabilityPolicy.VOLATILE,
    "transient_local": QoSDurabilityPolicy.TRANSIENT_LOCAL,
}
RELIABILITY = {
    "reliable": QoSReliabilityPolicy.RELIABLE,
    "best_effort": QoSReliabilityPolicy.BEST_EFFORT,
}


@pytest.mark.parametrize("node_name", sorted(NODES))
def test_each_node_offers_exactly_what_the_contract_says(
    ros: RosHarness, node_name: str, tmp_path: Path
) -> None:
    namespace = "/conveyor_7"
    overrides = {
        "supervisor": [  # with a station: its pattern's topics too
            Parameter("recording.directory", value=str(tmp_path)),
            Parameter("gauges", value=["roller_1", "roller_2", "roller_3"]),
            Parameter("station.name", value="station_7"),
            Parameter("station.gauges", value=["roller_1", "roller_2", "roller_3"]),
        ],
        "plant_feed": [  # every quantity published
            Parameter(f"{quantity}.{key}", value=value)
            for quantity in ("particle_size", "mass_flow", "belt_speed")
            for key, value in (("source", "parameter"), ("value", 1.0))
        ],
    }.get(node_name, [])
    ros.add(
        NODES[node_name](context=ros.context, namespace=namespace, parameter_overrides=overrides)
    )
    observer = ros.node("contract_observer")
    expected_publications = contract_topics(node_name, "publishers", namespace)
    expected_subscriptions = (
        {(qualified(name, namespace), kind) for name, kind in SUPERVISOR_SUBSCRIPTIONS}
        if node_name == "supervisor"
        else contract_topics(node_name, "subscribers", namespace)
    )
    expected_services = {
        (f"{namespace}/{s['name']}", s["type"])
        for s in CONTRACT["services"]
        if node_name in s["servers"]
    }

    def published() -> set[tuple[str, str]]:
        return graph_topics(observer.get_publisher_names_and_types_by_node(node_name, namespace))

    def subscribed() -> set[tuple[str, str]]:
        return graph_topics(observer.get_subscriber_names_and_types_by_node(node_name, namespace))

    def served() -> set[tuple[str, str]]:
        return {
            (name, kind)
            for name, kinds in observer.get_service_names_and_types_by_node(node_name, namespace)
            for kind in kinds
            if not name.startswith(f"{namespace}/{node_name}/") or name.endswith("/tare")
        }

    ros.spin_until(
        lambda: (
            published() == expected_publications
            and subscribed() == expected_subscriptions
            and served() >= expected_services
            and {n for n, _ in served()} - {n for n, _ in expected_services} == set()
        ),
        awaiting=f"the graph to show publications {sorted(expected_publications)}, "
        f"subscriptions {sorted(expected_subscriptions)} and services {sorted(expected_services)}",
    )
    for topic in CONTRACT["topics"]:
        if node_name not in topic["publishers"]:
            continue
        name = topic["name"] if topic["name"].startswith("/") else f"{namespace}/{topic['name']}"
        profile = CONTRACT["qos_profiles"][topic["qos"]]
        offered = [
            info.qos_profile
            for info in observer.get_publishers_info_by_topic(name)
            if info.node_name == node_name
        ]
        # DDS does not announce the history depth; reliability and durability it does
        assert [q.reliability for q in offered] == [RELIABILITY[profile["reliability"]]]
        assert [q.durability for q in offered] == [DURABILITY[profile["durability"]]]


def test_the_contract_lists_the_supervisor_as_a_subscriber_of_what_it_must_hear() -> None:
    assert contract_topics("supervisor", "subscribers", "/") == {
        (qualified(name, "/"), kind) for name, kind in SUPERVISOR_SUBSCRIPTIONS
    }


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


def test_the_nodes_qos_profiles_are_the_contracts_depth_and_history_included() -> None:
    """nodes/qos.py builds each profile the YAML names: the graph shows only reliability and
    durability, so depth and history are held here.
    """
    assert set(CONTRACT_QOS) == set(CONTRACT["qos_profiles"])
    for name, profile in CONTRACT["qos_profiles"].items():
        built = CONTRACT_QOS[name]
        assert built.reliability == RELIABILITY[profile["reliability"]], name
        assert built.durability == DURABILITY[profile["durability"]], name
        assert built.history == QoSHistoryPolicy.KEEP_LAST, name
        assert profile["history"] == "keep_last", name
        assert built.depth == profile["depth"], name
