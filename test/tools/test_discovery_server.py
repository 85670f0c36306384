"""A site on a plant network that blocks multicast, each PC a network namespace of its own
(test/plant_network.py): default DDS discovery finds nothing across the hosts, and through
the site's Discovery Servers (the ``discovery_server`` command, a primary and a backup)
every host finds the others, also once the primary is gone, and again through the primary
once it is back. The servers start as their unit
(deploy/pipe-conveyor-discovery-server@.service) starts them.

What runs in the namespaces uses DDS's default discovery range there (the namespaces reach
nothing but each other) and UDP only: on one machine, Fast DDS's shared memory would join
the "hosts" outside the plant network.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from deployment import DISCOVERY_SERVER, REPO, exec_start
from plant_network import Host, needs_network_namespaces, plant_network
from ros_domain import worker_domain

pytestmark = [pytest.mark.process, pytest.mark.slow, needs_network_namespaces]

PREFIX = Path(sys.prefix)
PROBE = Path(__file__).parents[1] / "dds_probe.py"
TOPIC = "/plant/probe"
PORT = 11811


def host_environment(**extra: str) -> dict[str, str]:
    """What a host's processes run with: this domain, default discovery, UDP only."""
    inherited = {
        k: v
        for k, v in os.environ.items()
        if k not in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY", "ROS_DISCOVERY_SERVER")
    }
    return inherited | {
        "ROS_DOMAIN_ID": str(worker_domain()),
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
        **extra,
    }


def listened(
    host: Host, environment: dict[str, str], seconds: float, after: float = 0.0
) -> tuple[int, int]:
    """Messages of the talker ``host`` heard in ``seconds``: all, and those after ``after`` s
    (printed, with when the first came).
    """
    result = host.run(
        [sys.executable, str(PROBE), "listen", TOPIC, str(seconds), str(after)],
        environment,
        timeout_s=seconds + 60.0,
    )
    found = re.search(r"received (\d+) after (\d+) first (\S+)", result.stdout)
    assert found, result.stdout + result.stderr
    print(f"{host.name} heard {found[1]} messages in {seconds:g} s, the first after {found[3]} s")
    return int(found[1]), int(found[2])


@pytest.mark.parametrize("blocked", [False, True], ids=["multicast passes", "multicast blocked"])
def test_default_discovery_reaches_another_host_only_where_multicast_passes(
    blocked: bool, tmp_path: Path
) -> None:
    with plant_network(["conveyor_1", "conveyor_2"], block_multicast=blocked) as network:
        environment = host_environment()
        talker = network.hosts["conveyor_1"].start(
            [sys.executable, str(PROBE), "talk", TOPIC], environment, tmp_path / "talker.log"
        )
        heard, _ = listened(network.hosts["conveyor_2"], environment, 10.0)
        talker.terminate()
        carried, escaped = network.bridge_packets(), network.escaped_packets()
        print(f"the plant network carried {carried} packets; {escaped} reached this machine's")
        assert carried > 0
        assert escaped == 0  # nothing of the plant network on this machine's own interfaces
        if blocked:
            print(f"the plant network dropped {network.dropped_multicast()} multicast packets")
            assert heard == 0
            assert network.dropped_multicast() > 0
        else:
            assert heard > 0


def test_the_escape_count_counts_a_packet_of_the_plant_subnet_on_this_machines_interface() -> None:
    """The check above can fail: a packet from and to an address of the plant's subnet on
    this machine's loopback is counted.
    """
    with plant_network(["conveyor_1"], block_multicast=False) as network:
        address = network.subnet.replace(".0/", ".254/").split("/")[0]
        subprocess.run(["ip", "addr", "add", f"{address}/32", "dev", "lo"], check=True)
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
                sender.bind((address, 0))
                sender.sendto(b"plant", (address, 9))
        finally:
            subprocess.run(["ip", "addr", "del", f"{address}/32", "dev", "lo"], check=True)
        assert network.escaped_packets() >= 2  # out on lo, and in again


def test_the_shipped_xml_profile_makes_a_node_a_client_of_the_site_servers(
    tmp_path: Path,
) -> None:
    """deploy/fastdds-discovery-client.xml with the servers' addresses in place of its
    examples, read through FASTDDS_DEFAULT_PROFILES_FILE, with no ROS_DISCOVERY_SERVER.
    """
    hosts = ["site", "site_backup", "conveyor_1", "conveyor_2"]
    with plant_network(hosts, block_multicast=True) as network:
        site, backup = network.hosts["site"], network.hosts["site_backup"]
        for k, host in enumerate((site, backup)):
            host.start(
                exec_start(str(k), PREFIX, {"DISCOVERY_ADDRESS": host.address}, DISCOVERY_SERVER),
                host_environment(),
                tmp_path / f"server_{k}.log",
            )
        shipped = (REPO / "deploy" / "fastdds-discovery-client.xml").read_text("utf-8")
        assert shipped.count("<address>10.20.0.1</address>") == 1
        profile = tmp_path / "fastdds-discovery-client.xml"
        profile.write_text(
            shipped.replace("10.20.0.1", site.address).replace("10.20.0.2", backup.address),
            "utf-8",
        )
        clients = host_environment(FASTDDS_DEFAULT_PROFILES_FILE=str(profile))
        talker = network.hosts["conveyor_1"].start(
            [sys.executable, str(PROBE), "talk", TOPIC], clients, tmp_path / "talker.log"
        )
        heard, _ = listened(network.hosts["conveyor_2"], clients, 10.0)
        talker.terminate()
        assert heard > 0


def test_through_the_site_servers_every_host_finds_the_others_also_with_a_server_gone(
    tmp_path: Path,
) -> None:
    hosts = ["site", "site_backup", "conveyor_1", "conveyor_2"]
    with plant_network(hosts, block_multicast=True) as network:
        site, backup = network.hosts["site"], network.hosts["site_backup"]
        servers = [  # as their units start them
            host.start(
                exec_start(str(k), PREFIX, {"DISCOVERY_ADDRESS": host.address}, DISCOVERY_SERVER),
                host_environment(),
                tmp_path / f"server_{k}.log",
            )
            for k, host in enumerate((site, backup))
        ]
        clients = host_environment(
            ROS_DISCOVERY_SERVER=f"{site.address}:{PORT};{backup.address}:{PORT}"
        )
        conveyor_1, conveyor_2 = network.hosts["conveyor_1"], network.hosts["conveyor_2"]
        talker = conveyor_1.start(
            [sys.executable, str(PROBE), "talk", TOPIC], clients, tmp_path / "talker.log"
        )
        heard, _ = listened(conveyor_2, clients, 10.0)
        assert heard > 0
        # a listener matched through both servers hears on after the primary is lost
        running = conveyor_2.start(
            [sys.executable, str(PROBE), "listen", TOPIC, "16", "10"],
            clients,
            tmp_path / "running.log",
        )
        listened(conveyor_2, clients, 4.0)  # the running listener matches meanwhile
        servers[0].send_signal(signal.SIGTERM)
        assert servers[0].wait(timeout=30) == 0
        # a node started once the primary is gone joins through the backup
        joined, _ = listened(conveyor_2, clients, 10.0)
        assert running.wait(timeout=60) == 0
        late = re.search(r"after (\d+)", (tmp_path / "running.log").read_text())
        assert late, (tmp_path / "running.log").read_text()
        assert int(late[1]) > 0
        assert joined > 0
        # both servers gone, then the primary back: a node that knows only the primary finds
        # the talker, which registered with the restarted primary again on its own
        servers[1].send_signal(signal.SIGTERM)
        assert servers[1].wait(timeout=30) == 0
        restarted = site.start(
            exec_start("0", PREFIX, {"DISCOVERY_ADDRESS": site.address}, DISCOVERY_SERVER),
            host_environment(),
            tmp_path / "server_0_restarted.log",
        )
        primary_only = host_environment(ROS_DISCOVERY_SERVER=f"{site.address}:{PORT}")
        rejoined, _ = listened(conveyor_2, primary_only, 15.0)
        assert rejoined > 0
        talker.terminate()
        restarted.send_signal(signal.SIGTERM)
        assert restarted.wait(timeout=30) == 0
