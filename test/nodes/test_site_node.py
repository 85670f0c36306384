"""The site node in one process with stand-ins for two conveyors' supervisors: each conveyor
at its own level, a silent one STALE and an ERROR never hidden, conveyors found in the
graph, a status of no level refused, and the last overload events taken by a site that
starts after them.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from asyncua import ua
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from loopback import HOST, free_port
from opcua_clients import client_identity, connected
from pymodbus.client import ModbusTcpClient
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.fieldbus.site_opcua import NAMESPACE_URI
from pipe_conveyor_monitor.fieldbus.site_registers import CONVEYOR_STRIDE, FIRST_CONVEYOR_ADDRESS
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.site import SiteNode

pytestmark = pytest.mark.ros


def conveyor(ros: RosHarness, namespace: str, level: int, message: str) -> Node:
    """A stand-in for a conveyor's supervisor: its overload status every 0.1 s."""
    node = ros.node("supervisor", namespace=namespace)
    publisher = node.create_publisher(DiagnosticArray, "/diagnostics", STREAM_QOS)

    def publish() -> None:
        status = DiagnosticStatus(
            name=f"{namespace}/supervisor: overload",
            message=message,
            hardware_id=namespace.strip("/"),
            values=[KeyValue(key="open_incidents", value="1" if level else "0")],
        )
        status.level = bytes([level])
        publisher.publish(DiagnosticArray(status=[status]))

    node.create_timer(0.1, publish)
    return node


def site_node(ros: RosHarness, *extra: Parameter[Any]) -> SiteNode:
    overrides = [
        Parameter("stale_after", value=1.0),
        Parameter("diagnostic_period", value=0.2),
        Parameter("discovery_period", value=0.2),
        *extra,
    ]
    return ros.add(SiteNode(context=ros.context, parameter_overrides=overrides))


def levels_of(site: SiteNode) -> Callable[[], dict[str, Level]]:
    return lambda: {view.name: view.level for view in site.views()}


def published(ros: RosHarness) -> dict[str, DiagnosticStatus]:
    """The site's statuses as it publishes them, by name, the latest of each."""
    latest: dict[str, DiagnosticStatus] = {}
    listener = ros.node("site_listener")

    def take(message: DiagnosticArray) -> None:
        for status in message.status:
            if status.name.startswith("/site: "):
                latest[status.name] = status

    listener.create_subscription(DiagnosticArray, "/diagnostics", take, STREAM_QOS)
    return latest


def level(status: DiagnosticStatus | None) -> int | None:
    return None if status is None else status.level[0]


def test_each_conveyor_at_its_level_a_silent_one_stale_and_an_error_never_hidden(
    ros: RosHarness,
) -> None:
    seen = published(ros)
    site = site_node(ros)
    failing = conveyor(ros, "/conveyor_1", Level.ERROR, "absolute_limit on gauge_0")
    running = conveyor(ros, "/conveyor_2", Level.OK, "no overload")
    ros.spin_until(
        lambda: (
            (
                level(seen.get("/site: /conveyor_1")),
                level(seen.get("/site: /conveyor_2")),
                level(seen.get("/site: site")),
            )
            == (Level.ERROR, Level.OK, Level.ERROR)
        ),
        awaiting="the site to publish conveyor_1 ERROR, conveyor_2 OK, the site ERROR",
    )
    assert "absolute_limit on gauge_0" in seen["/site: /conveyor_1"].message
    for node in (failing, running):  # both PCs fall silent
        for timer in list(node.timers):
            node.destroy_timer(timer)
    ros.spin_until(
        lambda: levels_of(site)() == {"/conveyor_1": Level.ERROR, "/conveyor_2": Level.STALE},
        awaiting="conveyor_2 STALE while conveyor_1 stays ERROR",
    )
    ros.spin_until(
        lambda: level(seen.get("/site: /conveyor_2")) == Level.STALE,
        awaiting="the site to publish conveyor_2 STALE",
    )
    assert level(seen["/site: /conveyor_1"]) == Level.ERROR
    assert seen["/site: /conveyor_1"].message.startswith("silent for ")
    assert level(seen["/site: site"]) == Level.ERROR


def test_a_conveyor_found_in_the_graph_is_watched_before_it_reports(ros: RosHarness) -> None:
    site = site_node(ros)
    ros.node("supervisor", namespace="/conveyor_7")  # joined, publishes nothing yet
    ros.spin_until(
        lambda: levels_of(site)() == {"/conveyor_7": Level.STALE},
        awaiting="the site to find /conveyor_7 in the graph",
    )
    (view,) = site.views()
    assert view.message == "never heard"


def test_a_status_of_no_level_is_refused_and_counted_and_the_site_goes_on(
    ros: RosHarness,
) -> None:
    seen = published(ros)
    site = site_node(ros)
    bogus = ros.node("supervisor", namespace="/conveyor_8")
    publisher = bogus.create_publisher(DiagnosticArray, "/diagnostics", STREAM_QOS)
    status = DiagnosticStatus(name="/conveyor_8/supervisor: overload", message="?")
    status.level = bytes([9])
    bogus.create_timer(0.1, lambda: publisher.publish(DiagnosticArray(status=[status])))
    conveyor(ros, "/conveyor_2", Level.OK, "no overload")
    ros.spin_until(
        lambda: (
            "/site: site" in seen
            and {kv.key: kv.value for kv in seen["/site: site"].values}.get("refused_statuses")
            not in (None, "0")
            and level(seen.get("/site: /conveyor_2")) == Level.OK
            and levels_of(site)().get("/conveyor_8") is Level.STALE  # found, never a level
        ),
        awaiting="the site to count the refused status and go on with conveyor_2",
    )


def test_a_site_started_after_the_events_gets_the_last_ones_at_once(ros: RosHarness) -> None:
    """A restarted site: the supervisor's overload events are transient local, so the site
    knows the newest one before the next incident.
    """
    supervisor = ros.node("supervisor", namespace="/conveyor_1")
    events = supervisor.create_publisher(
        DiagnosticStatus, "/conveyor_1/supervisor/overload", EVENT_QOS
    )
    for message in ("opened: absolute_limit on gauge_0", "cleared after 0.31 s (peak: ...)"):
        events.publish(DiagnosticStatus(name="/conveyor_1/supervisor: overload", message=message))
    site = site_node(ros)
    ros.spin_until(
        lambda: (
            [(v.events, v.last_event) for v in site.views()]
            == [(2, "cleared after 0.31 s (peak: ...)")]
        ),
        awaiting="the restarted site to take the supervisor's last events",
    )


def test_scada_reads_over_opc_ua_what_the_site_publishes_and_a_silent_conveyor_goes_stale(
    ros: RosHarness, tmp_path: Path
) -> None:
    port = free_port()
    seen = published(ros)
    site_node(
        ros,
        Parameter("opcua.enabled", value=True),
        Parameter("opcua.address", value=HOST),
        Parameter("opcua.port", value=port),
        Parameter("opcua.state_directory", value=str(tmp_path / "opcua")),
    )
    scada = client_identity(tmp_path / "clients", "control_room")
    scada.trust(tmp_path / "opcua" / "trusted")
    conveyor(ros, "/conveyor_1", Level.ERROR, "absolute_limit on gauge_0")
    running = conveyor(ros, "/conveyor_2", Level.OK, "no overload")

    def levels() -> tuple[object, ...]:
        async def session() -> tuple[object, ...]:
            async with connected(f"opc.tcp://{HOST}:{port}/", scada) as client:
                namespace = ua.Int16(await client.get_namespace_index(NAMESPACE_URI))
                paths = ("Site/Level", "Site/conveyor_1/Level", "Site/conveyor_2/Level")
                nodes = [client.get_node(ua.NodeId(ua.String(p), namespace)) for p in paths]
                return tuple([await n.read_value() for n in nodes])

        return asyncio.run(session())

    ros.spin_until(
        lambda: (
            level(seen.get("/site: opcua")) == Level.OK
            and level(seen.get("/site: /conveyor_2")) == Level.OK
        ),
        awaiting="the site serving OPC UA with both conveyors heard",
    )
    assert levels() == (Level.ERROR, Level.ERROR, Level.OK)
    for timer in list(running.timers):
        running.destroy_timer(timer)
    ros.spin_until(
        lambda: level(seen.get("/site: /conveyor_2")) == Level.STALE,
        awaiting="the site to publish conveyor_2 STALE",
    )
    # the OPC UA server applies each change on its own loop: it follows within moments
    ros.spin_until(
        lambda: levels() == (Level.ERROR, Level.ERROR, Level.STALE),
        awaiting="SCADA to read conveyor_2 STALE",
    )


def test_a_plc_reads_each_conveyor_in_its_block_of_the_site_registers(ros: RosHarness) -> None:
    port = free_port()
    seen = published(ros)
    site_node(
        ros,
        Parameter("conveyors", value=["/conveyor_2"]),
        Parameter("alarm_server.enabled", value=True),
        Parameter("alarm_server.address", value=HOST),
        Parameter("alarm_server.port", value=port),
    )
    conveyor(ros, "/conveyor_1", Level.ERROR, "absolute_limit on gauge_0")
    conveyor(ros, "/conveyor_2", Level.OK, "no overload")
    ros.spin_until(
        lambda: (
            level(seen.get("/site: alarm_server")) == Level.OK
            and level(seen.get("/site: /conveyor_1")) == Level.ERROR
            and level(seen.get("/site: /conveyor_2")) == Level.OK
        ),
        awaiting="the site serving its registers with both conveyors heard",
    )
    plc = ModbusTcpClient(HOST, port=port, timeout=2.0, retries=0)
    assert plc.connect()
    try:
        answer = plc.read_input_registers(0, count=125, device_id=1)
        refused = plc.write_register(FIRST_CONVEYOR_ADDRESS, 0, device_id=1)
    finally:
        plc.close()
    assert not answer.isError(), answer
    registers = answer.registers
    blocks = [FIRST_CONVEYOR_ADDRESS + k * CONVEYOR_STRIDE for k in range(2)]
    # /conveyor_2 named first takes slot 0; /conveyor_1, found, slot 1
    assert [registers[2], registers[4], registers[blocks[0]], registers[blocks[1]]] == [
        Level.ERROR,
        2,
        Level.OK,
        Level.ERROR,
    ]
    assert refused.isError()
    slots = {kv.key: kv.value for kv in seen["/site: alarm_server"].values}
    assert (slots["slot_0"], slots["slot_1"]) == ("/conveyor_2", "/conveyor_1")
