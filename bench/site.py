"""A site across hosts, as the plant network carries it: how long the site takes to find its
conveyors, what discovery costs the network, the site node's CPU, and how fast a conveyor's
ERROR reaches SCADA over OPC UA; for 2, 4 and 8 conveyor PCs.

    PYTHONPATH=test:bench .venv/bin/python bench/site.py [--sizes 2 4 8] [--window 30]
        [--smoke] [--json FILE]

Each conveyor PC is a network namespace on the plant network (test/plant_network.py) with
its suite's four nodes as four processes (bench/site_conveyor.py: the nodes' names in the
conveyor's namespace, each publishing its status on /diagnostics every second as the
suite's do, and nothing else: what the site and discovery see of a conveyor, without the
signal chain's CPU, which 8 PCs' worth would not leave two cores for anything else). The
site PC runs the site node as its unit starts it, serving OPC UA, and a SCADA host
subscribes to conveyor_1's level (publishing interval 100 ms). Two ways:

- ``server``: multicast dropped on the bridge, as on many plant networks, and the site's two
  discovery servers (deploy/'s units);
- ``default``: multicast passing and ROS 2's default discovery, for comparison.

Figures, per way and size: time from the conveyors' start to the site showing every one of
them heard (s); packets and bytes onto the plant network in the first ``--window`` seconds
after the conveyors started (discovery and the 1 Hz statuses: the difference between the
two ways is discovery's); the site node's CPU (% of a core) from then to the window's end;
and with the servers, the latency from conveyor_1's supervisor turning to ERROR (it does
every 2 s) to SCADA's OPC UA notification: the median and the worst over the window.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from tempfile import TemporaryDirectory

from common import BENCH, Result, arguments, report
from deployment import NODES
from opcua_clients import client_identity
from plant_network import PlantNetwork, namespaces_unavailable, plant_network
from process_cpu import cpu_seconds
from site_hosts import (
    OPCUA_PORT,
    PORT,
    PROBE,
    SCADA,
    environment,
    scada_values,
    site_levels,
    site_parameters,
    start_servers,
    start_unit,
)
from waiting import wait_until

CONVEYOR = BENCH / "site_conveyor.py"
SIZES = (2, 4, 8)
WINDOW_S = 30.0
SMOKE_WINDOW_S = 4.0
TOGGLE_S = 2.0
MATCH_TIMEOUT_S = 120.0
WATCHED = "Site/conveyor_1/Level"
ERROR = 2


def conveyors_heard(seen: Path, count: int) -> bool:
    """The site shows every one of ``count`` conveyors heard (not STALE)."""
    levels = site_levels(seen)
    return all(levels.get(f"/site: /conveyor_{k}", 3) != 3 for k in range(1, count + 1))


def error_latencies(toggles: Path, scada: Path, after: float) -> list[float]:
    """For each turn of conveyor_1's supervisor to ERROR after ``after``, the time until
    SCADA's next notification of ERROR (s).
    """
    turned = [
        float(t)
        for t, level in (line.split() for line in toggles.read_text("utf-8").splitlines())
        if int(level) == ERROR and float(t) > after
    ]
    notified = [t for t, value in scada_values(scada).get(WATCHED, []) if value == str(ERROR)]
    latencies = []
    for start, end in zip(turned, [*turned[1:], float("inf")], strict=False):
        seen = [t for t in notified if start <= t < end]
        if seen:
            latencies.append(seen[0] - start)
    return latencies


def start_conveyors(
    network: PlantNetwork, count: int, variables: dict[str, str], work: Path
) -> Path:
    """Every conveyor PC's four node processes; conveyor_1's supervisor turning to ERROR
    every TOGGLE_S (its turns logged in the file returned).
    """
    toggles = work / "toggles.log"
    for k in range(1, count + 1):
        host = network.hosts[f"conveyor_{k}"]
        for node in NODES:
            toggling = k == 1 and node == "supervisor"
            command = [sys.executable, str(CONVEYOR), f"/conveyor_{k}", node]
            log = toggles if toggling else work / f"conveyor_{k}_{node}.log"
            host.start(
                command + (["--toggle", str(TOGGLE_S)] if toggling else []),
                environment(work, **variables),
                log,
            )
    return toggles


def measure(count: int, way: str, window_s: float) -> list[Result]:
    """One site of ``count`` conveyor PCs, discovered ``way`` (server or default)."""
    hosts = ["site", "site_backup", "scada", *(f"conveyor_{k}" for k in range(1, count + 1))]
    servers = way == "server"
    with (
        TemporaryDirectory() as directory,
        plant_network(hosts, block_multicast=servers) as network,
    ):
        work = Path(directory)
        site, backup = network.hosts["site"], network.hosts["site_backup"]
        variables = {"CONVEYOR_NAMESPACE": "/"}
        if servers:
            start_servers(site, backup, work)
            variables["ROS_DISCOVERY_SERVER"] = f"{site.address}:{PORT};{backup.address}:{PORT}"
        client_identity(work / "scada", "control_room").trust(work / "opcua" / "trusted")
        site_file = site_parameters(work, site.address)
        site_unit = start_unit(site, "site", variables | {"PARAMS_FILE": str(site_file)}, work)
        seen, scada = work / "seen.log", work / "scada.log"
        site.start([sys.executable, str(PROBE), "site"], environment(work, **variables), seen)
        url = f"opc.tcp://{site.address}:{OPCUA_PORT}/"
        network.hosts["scada"].start(
            [sys.executable, str(SCADA), url, str(work / "scada"), "control_room", WATCHED],
            environment(work),
            scada,
        )
        wait_until(
            lambda: "/site: site" in site_levels(seen),
            awaiting="the site node to report",
            timeout_s=MATCH_TIMEOUT_S,
        )
        packets, octets = network.bridge_packets(), network.bridge_packets("rx_bytes")
        started = time.monotonic()
        toggles = start_conveyors(network, count, variables, work)
        wait_until(
            lambda: conveyors_heard(seen, count),
            awaiting=f"the site to hear its {count} conveyors",
            timeout_s=MATCH_TIMEOUT_S,
        )
        matched = time.monotonic()
        cpu = cpu_seconds(site_unit.pid)
        time.sleep(max(0.0, started + window_s - time.monotonic()))
        site_cpu = (cpu_seconds(site_unit.pid) - cpu) / (time.monotonic() - matched)
        sent = network.bridge_packets() - packets
        sent_bytes = network.bridge_packets("rx_bytes") - octets
        latencies = error_latencies(toggles, scada, matched) if servers else []
    size = f"{count} conveyor PCs, {way} discovery"
    rows = [
        Result(
            benchmark="site",
            figure=f"{size}: time to hear every conveyor",
            value=matched - started,
            unit="s",
        ),
        Result(
            benchmark="site",
            figure=f"{size}: packets onto the network in {window_s:g} s",
            value=sent,
            unit="packets",
            note=f"{sent_bytes / 1024:.0f} KiB",
        ),
        Result(
            benchmark="site",
            figure=f"{size}: site node CPU",
            value=100.0 * site_cpu,
            unit="% of a core",
        ),
    ]
    if latencies:
        rows.append(
            Result(
                benchmark="site",
                figure=f"{size}: ERROR to SCADA's OPC UA notification, median",
                value=1000.0 * statistics.median(latencies),
                unit="ms",
                note=f"worst {1000.0 * max(latencies):.0f} ms of {len(latencies)}",
            )
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--window", type=float, default=WINDOW_S)
    options = arguments(__doc__, parser)
    sizes = [2] if options.smoke else options.sizes
    window = SMOKE_WINDOW_S if options.smoke else options.window
    ways = ["server"] if options.smoke else ["server", "default"]
    if (why_not := namespaces_unavailable()) is not None:
        print(f"site: no rows: no network namespaces here: {why_not}", file=sys.stderr)
        report([], options.json)
        return
    rows = [row for count in sizes for way in ways for row in measure(count, way, window)]
    report(rows, options.json)


if __name__ == "__main__":
    main()
