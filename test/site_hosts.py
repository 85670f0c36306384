"""A site's units on plant network hosts (test/plant_network.py), for the site's test and
benchmark: the environment a unit's process runs with there, the units as deploy/ starts
them, and what the probes on the site PC (dds_probe.py site) and at SCADA (opcua_probe.py)
saw.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import yaml
from deployment import DISCOVERY_SERVER, environment_file, exec_start
from plant_network import Host
from ros_domain import worker_domain

PREFIX = Path(sys.prefix)
PROBE = Path(__file__).parent / "dds_probe.py"
SCADA = Path(__file__).parent / "opcua_probe.py"
PORT = 11811
"""The discovery servers' port."""
OPCUA_PORT = 4840
MODBUS_PORT = 5020


def environment(working: Path, **variables: str) -> dict[str, str]:
    """What a unit's process runs with on a site's host: systemd's own, the environment
    file's with the site's discovery, UDP only (no shared memory across the "hosts").
    """
    return (
        {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": str(working), "LANG": "C.UTF-8"}
        | environment_file()
        | {
            "ROS_DOMAIN_ID": str(worker_domain()),
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
            "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
        }
        | variables
    )


def start_unit(
    host: Host, node: str, variables: dict[str, str], directory: Path
) -> subprocess.Popen[bytes]:
    """``node``'s unit on ``host``, its ExecStart with ``variables``, working in (and its
    output in) ``directory``/<host>/<node>.
    """
    working = directory / host.name / node
    working.mkdir(parents=True)
    return host.start(
        exec_start(node, PREFIX, variables),
        environment(working, **variables),
        working / "output.log",
        cwd=working,
    )


def start_servers(primary: Host, backup: Host, directory: Path) -> None:
    """The site's discovery servers, as their units start them."""
    for k, host in enumerate((primary, backup)):
        host.start(
            exec_start(str(k), PREFIX, {"DISCOVERY_ADDRESS": host.address}, DISCOVERY_SERVER),
            environment(directory),
            directory / f"server_{k}.log",
        )


def site_parameters(directory: Path, address: str, **parameters: object) -> Path:
    """The site node's parameters file in ``directory``: OPC UA (its PKI in
    ``directory``/opcua) and the site registers served on ``address``, and ``parameters``.
    """
    opcua = {
        "enabled": True,
        "address": address,
        "port": OPCUA_PORT,
        "state_directory": str(directory / "opcua"),
    }
    modbus = {"enabled": True, "address": address, "port": MODBUS_PORT}
    document = {"opcua": opcua, "alarm_server": modbus} | parameters
    path = directory / "site.yaml"
    path.write_text(yaml.safe_dump({"/**/site": {"ros__parameters": document}}), "utf-8")
    return path


def site_statuses(log: Path) -> dict[str, tuple[int, str]]:
    """The site's statuses' latest levels and messages, as the probe on the site PC saw
    their levels change.
    """
    statuses = {}
    for line in log.read_text("utf-8").splitlines():
        found = re.fullmatch(r"[\d.]+ (/site: \S+) (\d) ?(.*)", line)
        if found:
            statuses[found[1]] = (int(found[2]), found[3])
    return statuses


def site_levels(log: Path) -> dict[str, int]:
    """The site's statuses' latest levels."""
    return {name: level for name, (level, _) in site_statuses(log).items()}


def scada_values(log: Path) -> dict[str, list[tuple[float, str]]]:
    """Each OPC UA node's data changes as SCADA received them: (CLOCK_MONOTONIC s, value)."""
    changes: dict[str, list[tuple[float, str]]] = {}
    for line in log.read_text("utf-8").splitlines():
        found = re.fullmatch(r"([\d.]+) (Site/\S+) (.*)", line)
        if found:
            changes.setdefault(found[2], []).append((float(found[1]), found[3]))
    return changes


def scada_level(log: Path, path: str) -> int | None:
    """The latest level SCADA received for ``path``."""
    changes = scada_values(log).get(path)
    return int(changes[-1][1]) if changes else None
