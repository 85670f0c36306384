"""A site as it runs: two conveyor PCs and the site PC (and the backup server's) as network
namespaces on a plant network that drops multicast (test/plant_network.py), every process
started as its unit starts it. Each conveyor's suite runs in its own namespace on its
simulated rig, one with a lump wedged at its gauge (an ERROR), the other normal; the site node
shows each at its own level, and so does SCADA on a host of its own, subscribed over OPC UA.
One conveyor PC's cable pulled for 10 s: the site (and SCADA) show it STALE while the other
stays as it was, and live again once it is back; that conveyor went on recording locally
without a gap.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from deployment import NODES, REPO
from opcua_clients import client_identity
from plant_network import Host, needs_network_namespaces, plant_network
from ros_domain import worker_domain
from site_hosts import (
    MODBUS_PORT,
    OPCUA_PORT,
    PORT,
    PREFIX,
    PROBE,
    SCADA,
    environment,
    scada_level,
    scada_values,
    site_levels,
    site_parameters,
    site_statuses,
    start_servers,
    start_unit,
)
from waiting import wait_until

from pipe_conveyor_monitor.fieldbus.site_registers import CONVEYOR_STRIDE, FIRST_CONVEYOR_ADDRESS

pytestmark = [pytest.mark.process, pytest.mark.slow, needs_network_namespaces]

PLC_READ = (
    "import sys; from pymodbus.client import ModbusTcpClient as C; c = C(sys.argv[1], "
    "port=int(sys.argv[2]), timeout=5.0); c.connect(); "
    "print(*c.read_input_registers(0, count=125, device_id=1).registers)"
)
"""A PLC's read of the site registers' first 125 words."""
WATCHED = ("Site/conveyor_1/Level", "Site/conveyor_2/Level", "Site/conveyor_1/Gauges/gauge_0/Level")
EVENTS = "Site/conveyor_1/Events"
DEFAULTS = ("strain_sensor.yaml", "plant_feed.yaml", "lateral_force_model.yaml", "supervisor.yaml")
STALE_AFTER_S = 3.0
LUMP = {
    "duration": 3600.0,
    "events": [{"kind": "lump", "start": 4.0, "duration": 3600.0, "force": 200.0}],
}
"""A lump wedged at the failing conveyor's gauge from 4 s on: 200 N more than the feed
explains, above the 150 N absolute limit (an ERROR that holds)."""
ERROR, OK, STALE = 2, 0, 3
WAIT_S = 90.0
"""Long enough for two suites and the site to start on a busy two-core machine."""


def plant_file(directory: Path, *, scenario: Path | None) -> Path:
    """The shipped defaults, one section per node, with a fixed feed (30 mm coal at 300 t/h
    on a belt at 2 m/s), the gauge tared by parameter, the files kept in ``directory``.
    """
    sections: dict[str, Any] = {}
    for name in DEFAULTS:
        sections |= yaml.safe_load((REPO / "config" / name).read_text("utf-8"))
    feed = sections["/**/plant_feed"]["ros__parameters"]
    for quantity, value in (("particle_size", 0.03), ("mass_flow", 83.3), ("belt_speed", 2.0)):
        feed[quantity] |= {"source": "parameter", "value": value}
    sensor = sections["/**/strain_sensor"]["ros__parameters"]
    sensor["strain_offsets"] = [sensor["simulated"]["zero_offset"]]
    sensor["state_directory"] = str(directory / "state")
    sensor["simulated"]["scenario"] = "" if scenario is None else str(scenario)
    sections["/**/supervisor"]["ros__parameters"]["recording"]["directory"] = str(
        directory / "recordings"
    )
    path = directory / "plant.yaml"
    path.write_text(yaml.safe_dump(sections), "utf-8")
    return path


def first_seen(log: Path, status: str, level: int, saying: str) -> float | None:
    """When the DDS probe first saw ``status`` at ``level`` with a message that says
    ``saying`` (CLOCK_MONOTONIC s).
    """
    for line in log.read_text("utf-8").splitlines():
        found = re.fullmatch(r"([\d.]+) (.+?) (\d) ?(.*)", line)
        if found and (found[2], int(found[3])) == (status, level) and saying in found[4]:
            return float(found[1])
    return None


def print_error_latency(seen: Path, scada: Path) -> None:
    """How long conveyor_1's lump ERROR took from its supervisor to the site's status and to
    SCADA's OPC UA notification (not measured if the site showed it in ERROR before).
    """
    raised = first_seen(seen, "/conveyor_1/supervisor: overload", ERROR, "absolute_limit")
    shown = first_seen(seen, "/site: /conveyor_1", ERROR, "absolute_limit")
    changes = scada_values(scada)[WATCHED[0]]
    if raised is None or shown is None or any(t < raised and v == str(ERROR) for t, v in changes):
        print("conveyor_1's ERROR latency not measured: it was in ERROR before its lump")
        return
    notified = next(t for t, v in changes if v == str(ERROR))
    print(
        f"conveyor_1's lump ERROR: the site's status {shown - raised:.3f} s after its "
        f"supervisor's, SCADA's OPC UA notification {notified - raised:.3f} s after it"
    )


def lump_shown(log: Path) -> bool:
    """The site shows conveyor_1 in ERROR for its lump (not a passing start-up fault)."""
    level, message = site_statuses(log).get("/site: /conveyor_1", (OK, ""))
    return level == ERROR and "absolute_limit" in message


def plc_levels(plc: Host, address: str, directory: Path) -> list[int]:
    """The site's level and its first two conveyors' as a PLC on ``plc`` reads them from
    the site registers.
    """
    read = plc.run(
        [sys.executable, "-c", PLC_READ, address, str(MODBUS_PORT)], environment(directory)
    )
    assert read.returncode == 0, read.stderr
    registers = [int(word) for word in read.stdout.split()]
    blocks = [FIRST_CONVEYOR_ADDRESS + k * CONVEYOR_STRIDE for k in range(2)]
    return [registers[2], registers[blocks[0]], registers[blocks[1]]]


def start_conveyors(
    hosts: dict[str, Host], common: dict[str, str], directory: Path
) -> dict[tuple[str, str], subprocess.Popen[bytes]]:
    """Each conveyor's four node units in its namespace: conveyor_1 with the lump."""
    units = {}
    scenario = directory / "lump.yaml"
    scenario.write_text(yaml.safe_dump(LUMP), "utf-8")
    for name, failing in (("conveyor_1", True), ("conveyor_2", False)):
        files = directory / name
        files.mkdir()
        plant = plant_file(files, scenario=scenario if failing else None)
        variables = common | {"PARAMS_FILE": str(plant), "CONVEYOR_NAMESPACE": f"/{name}"}
        for node in NODES:
            units[name, node] = start_unit(hosts[name], node, variables, directory)
    return units


def pull_the_cable(cut: Host, seen: Path, scada: Path) -> None:
    """conveyor_2's cable pulled for 10 s: STALE at the site and at SCADA, conveyor_1 still in
    ERROR; plugged back in: OK again at both.
    """
    cut.link(up=False)
    pulled = time.monotonic()
    wait_until(
        lambda: site_levels(seen).get("/site: /conveyor_2") == STALE,
        awaiting="the site to show conveyor_2 STALE with its cable pulled",
        timeout_s=WAIT_S,
    )
    print(f"conveyor_2 shown STALE {time.monotonic() - pulled:.1f} s after its cable was pulled")
    wait_until(
        lambda: scada_level(scada, WATCHED[1]) == STALE,
        awaiting="SCADA to get conveyor_2 STALE over OPC UA",
        timeout_s=WAIT_S,
    )
    assert lump_shown(seen)
    time.sleep(max(0.0, 10.0 - (time.monotonic() - pulled)))  # the cable stays out 10 s
    cut.link(up=True)
    plugged = time.monotonic()
    wait_until(
        lambda: site_levels(seen).get("/site: /conveyor_2") == OK,
        awaiting="the site to show conveyor_2 live again",
        timeout_s=WAIT_S,
    )
    print(f"conveyor_2 live again {time.monotonic() - plugged:.1f} s after its cable was back")
    assert lump_shown(seen)
    wait_until(
        lambda: scada_level(scada, WATCHED[1]) == OK,
        awaiting="SCADA to get conveyor_2 OK again over OPC UA",
        timeout_s=WAIT_S,
    )
    assert scada_level(scada, WATCHED[0]) == ERROR


def super_client_graph(site: Host, common: dict[str, str], directory: Path) -> set[str]:
    """The nodes a ros2cli-like introspection on the site PC sees as a Fast DDS super client
    (ROS_SUPER_CLIENT with the site's ROS_DISCOVERY_SERVER), once every conveyor's are seen.
    """
    log = directory / "graph.log"
    variables = common | {"ROS_SUPER_CLIENT": "TRUE"}
    probe = site.start(
        [sys.executable, str(PROBE), "graph"], environment(directory, **variables), log
    )

    def nodes() -> set[str]:
        lines = [line for line in log.read_text("utf-8").splitlines() if line[:1].isdigit()]
        return set(lines[-1].split()[1:]) if lines else set()

    try:
        wait_until(
            lambda: sum(1 for name in nodes() if name.startswith("/conveyor_")) >= 2 * len(NODES),
            awaiting="the super client to see every conveyor's nodes",
            timeout_s=WAIT_S,
        )
        return nodes()
    finally:
        probe.terminate()
        probe.wait(timeout=30)


def rebuilt(scada: Path, *, after: float) -> bool:
    """SCADA got, from a site started after ``after``, conveyor_1 in ERROR with at least one
    overload event (the supervisor's transient-local ones, taken at once).
    """
    changes = scada_values(scada)
    level = [v for t, v in changes.get(WATCHED[0], []) if t > after]
    events = [v for t, v in changes.get(EVENTS, []) if t > after]
    return bool(level and events) and level[-1] == str(ERROR) and int(events[-1]) >= 1


def test_each_conveyor_reaches_the_site_at_its_level_and_a_pulled_cable_is_stale_then_live(
    tmp_path: Path,
) -> None:
    hosts = ["site", "site_backup", "conveyor_1", "conveyor_2", "scada"]
    with plant_network(hosts, block_multicast=True) as network:
        site, backup = network.hosts["site"], network.hosts["site_backup"]
        control_room = client_identity(tmp_path / "scada", "control_room")
        control_room.trust(tmp_path / "opcua" / "trusted")
        servers = f"{site.address}:{PORT};{backup.address}:{PORT}"
        start_servers(site, backup, tmp_path)
        site_file = site_parameters(
            tmp_path,
            site.address,
            conveyors=["/conveyor_1", "/conveyor_2"],  # their register blocks, in this order
            stale_after=STALE_AFTER_S,
        )
        common = {"ROS_DISCOVERY_SERVER": servers, "CONVEYOR_NAMESPACE": "/"}
        site_variables = common | {"PARAMS_FILE": str(site_file)}
        site_unit = start_unit(site, "site", site_variables, tmp_path)
        seen = tmp_path / "seen.log"
        site.start([sys.executable, str(PROBE), "site"], environment(tmp_path, **common), seen)
        scada = tmp_path / "scada.log"
        url = f"opc.tcp://{site.address}:{OPCUA_PORT}/"
        network.hosts["scada"].start(
            [
                sys.executable,
                str(SCADA),
                url,
                str(tmp_path / "scada"),
                "control_room",
                *WATCHED,
                EVENTS,
            ],
            environment(tmp_path),
            scada,
        )
        units = start_conveyors(network.hosts, common, tmp_path)
        wait_until(
            lambda: lump_shown(seen) and site_levels(seen).get("/site: /conveyor_2") == OK,
            awaiting="the site to show conveyor_1 in ERROR for its lump and conveyor_2 OK",
            timeout_s=WAIT_S,
        )
        assert site_levels(seen)["/site: site"] == ERROR
        wait_until(
            lambda: [scada_level(scada, path) for path in WATCHED] == [ERROR, OK, ERROR],
            awaiting="SCADA to get conveyor_1 and its gauge in ERROR and conveyor_2 OK over OPC UA",
            timeout_s=WAIT_S,
        )
        print_error_latency(seen, scada)
        # the site, then conveyor_1 and conveyor_2 in their blocks (named in that order)
        assert plc_levels(network.hosts["scada"], site.address, tmp_path) == [ERROR, ERROR, OK]

        graph = super_client_graph(site, common, tmp_path)
        assert {f"/{c}/{n}" for c in ("conveyor_1", "conveyor_2") for n in NODES} <= graph
        pull_the_cable(network.hosts["conveyor_2"], seen, scada)
        restarted = time.monotonic()
        site_unit.terminate()
        assert site_unit.wait(timeout=30) == 0
        start_unit(site, "site", site_variables, tmp_path / "restarted")
        wait_until(
            lambda: rebuilt(scada, after=restarted),
            awaiting="SCADA to get the restarted site's conveyor_1 ERROR with its last events",
            timeout_s=WAIT_S,
        )
        back = time.monotonic() - restarted
        print(f"SCADA got conveyor_1's ERROR from the restarted site {back:.1f} s after its stop")

        supervisor = units["conveyor_2", "supervisor"]
        supervisor.terminate()
        assert supervisor.wait(timeout=30) == 0
        assert network.escaped_packets() == 0  # the site stayed on the plant network
    recordings = sorted((tmp_path / "conveyor_2" / "recordings").glob("*.mcap"))
    report = tmp_path / "review.json"
    reviewed = subprocess.run(
        [str(PREFIX / "bin" / "review"), *map(str, recordings), "--json", str(report)],
        capture_output=True,
        text=True,
        check=False,
        env=os.environ | {"ROS_DOMAIN_ID": str(worker_domain())},
    )
    assert reviewed.returncode == 0, reviewed.stderr
    topics = {t["name"]: t for t in json.loads(report.read_text("utf-8"))["topics"]}
    forces = topics["/conveyor_2/belt/lateral_force"]
    assert forces["count"] > 0
    assert forces["gaps"] == []  # the cable pulled, the recording went on
