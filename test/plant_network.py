"""A plant network on this machine: a network namespace per host (a conveyor's PC, the site
PC), each joined by a veth pair to one bridge, with an address of its own on 10.x.y.0/24 and
no route out, so that what runs in them can reach each other and nothing else. Multicast can
be blocked on the bridge (an nftables bridge table), as many plant networks do.

Everything is removed on leaving the context, also when a test fails: the processes in each
namespace first, then the namespaces, the bridge and any host-side veth end left over.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import re
import shutil
import signal
import subprocess
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import pytest
from waiting import wait_until

__all__ = ["Host", "PlantNetwork", "needs_network_namespaces", "plant_network"]

PREFIX = 24


def _run(*command: str) -> str:
    result = subprocess.run(command, capture_output=True, text=True, check=False, timeout=30)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)}: {result.stderr.strip() or result.returncode}")
    return result.stdout


def namespaces_unavailable() -> str | None:
    """Why this machine cannot make network namespaces for a test (None: it can)."""
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add); run the tests as root"
    for tool, package in (("ip", "iproute2"), ("nft", "nftables")):
        if shutil.which(tool) is None:
            return f"{tool} is not installed (Debian: apt-get install {package}; make test does)"
    probe = f"pcmprobe{os.getpid()}"
    try:
        _run("ip", "netns", "add", probe)
    except RuntimeError as error:
        return f"ip netns add fails here: {error}"
    _run("ip", "netns", "delete", probe)
    return None


_WHY_NOT = namespaces_unavailable()
needs_network_namespaces = pytest.mark.skipif(
    _WHY_NOT is not None, reason=f"no network namespaces: {_WHY_NOT}"
)


@dataclasses.dataclass(frozen=True)
class Host:
    """One host of the plant network: its namespace, its interface and address there, and
    the bridge port (the host-side veth end) it hangs on.
    """

    name: str
    namespace: str
    interface: str
    address: str
    port: str
    started: list[subprocess.Popen[bytes]] = dataclasses.field(default_factory=list)
    """What :meth:`start` started here, reaped when the network goes."""

    def command(self, *command: str) -> list[str]:
        """``command`` as run inside this host."""
        return ["ip", "netns", "exec", self.namespace, *command]

    def start(
        self,
        command: Sequence[str],
        environment: Mapping[str, str],
        log: Path,
        cwd: Path | None = None,
    ) -> subprocess.Popen[bytes]:
        """``command`` running inside this host with exactly ``environment`` (in ``cwd``),
        its output to ``log``.
        """
        with log.open("wb") as output:
            process = subprocess.Popen(
                self.command(*command),
                env=dict(environment),
                cwd=cwd,
                stdout=output,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.started.append(process)
        return process

    def run(
        self, command: Sequence[str], environment: Mapping[str, str], timeout_s: float = 60.0
    ) -> subprocess.CompletedProcess[str]:
        """``command`` inside this host with exactly ``environment``, to its end."""
        return subprocess.run(
            self.command(*command),
            env=dict(environment),
            capture_output=True,
            text=True,
            check=False,
            timeout=timeout_s,
        )

    def link(self, up: bool) -> None:
        """Plug this host's cable in (``up``) or pull it: its bridge port up or down."""
        _run("ip", "link", "set", self.port, "up" if up else "down")


@dataclasses.dataclass
class PlantNetwork:
    """The bridge and the hosts on it."""

    bridge: str
    subnet: str
    hosts: dict[str, Host]
    multicast_blocked: bool

    def dropped_multicast(self) -> int:
        """Multicast packets the bridge has dropped so far."""
        if not self.multicast_blocked:
            return 0
        shown = _run("nft", "list", "table", "bridge", self.bridge)
        return sum(int(n) for n in re.findall(r"counter packets (\d+)", shown))

    def escaped_packets(self) -> int:
        """Packets of the plant network's subnet that reached this machine's own interfaces
        (anything but the bridge and its ports, in either direction): nftables counters in
        the machine's namespace, at the first and last hooks every IP packet passes.
        """
        shown = _run("nft", "list", "table", "inet", self.bridge)
        return sum(int(n) for n in re.findall(r"counter packets (\d+)", shown))

    def bridge_packets(self, counter: str = "rx_packets") -> int:
        """Packets the hosts have sent onto the plant network so far (their ports' receive
        counters: what reached the bridge, dropped multicast included); bytes with
        ``counter="rx_bytes"``.
        """
        return sum(
            int(Path(f"/sys/class/net/{host.port}/statistics/{counter}").read_text())
            for host in self.hosts.values()
        )


def _block_multicast(bridge: str, ports: list[str]) -> None:
    """A bridge-family nftables table named after ``bridge`` that drops every IPv4
    multicast frame coming in on one of its ``ports``, counting them.
    """
    _run("nft", "add", "table", "bridge", bridge)
    _run(
        "nft", "add", "chain", "bridge", bridge, "forward",
        "{ type filter hook forward priority 0 ; }",
    )  # fmt: skip
    _run(
        "nft", "add", "rule", "bridge", bridge, "forward",
        "iifname", "{ " + ", ".join(ports) + " }", "ip", "daddr", "224.0.0.0/4",
        "counter", "drop",
    )  # fmt: skip


def _count_escapes(bridge: str, ports: list[str], subnet: str) -> None:
    """An inet-family nftables table named after ``bridge`` that counts, in this machine's
    own namespace, every packet from or to ``subnet`` coming in or going out on any
    interface but the bridge and its ``ports``.
    """
    plant = "{ " + ", ".join([bridge, *ports]) + " }"
    _run("nft", "add", "table", "inet", bridge)
    for chain, hook, interface in (
        ("inbound", "prerouting", "iifname"),
        ("outbound", "postrouting", "oifname"),
    ):
        _run(
            "nft", "add", "chain", "inet", bridge, chain,
            f"{{ type filter hook {hook} priority -400 ; }}",
        )  # fmt: skip
        for direction in ("saddr", "daddr"):
            _run(
                "nft", "add", "rule", "inet", bridge, chain,
                interface, "!=", plant, "ip", direction, subnet, "counter",
            )  # fmt: skip


def _pids(namespace: str) -> list[str]:
    """The processes running in ``namespace``."""
    listed = subprocess.run(
        ["ip", "netns", "pids", namespace], capture_output=True, text=True, check=False
    )
    return listed.stdout.split()


def _empty(namespace: str) -> bool:
    return not _pids(namespace)


def _remove(
    bridge: str, namespaces: list[str], interfaces: list[str], hosts: Sequence[Host]
) -> None:
    for namespace in namespaces:
        for pid in _pids(namespace):
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pid), signal.SIGKILL)
        with contextlib.suppress(TimeoutError):  # deleted all the same: the best we can do
            wait_until(functools.partial(_empty, namespace), awaiting=f"{namespace} to empty")
        subprocess.run(["ip", "netns", "delete", namespace], capture_output=True, check=False)
    for process in (p for host in hosts for p in host.started):
        if process.poll() is None:
            process.kill()
        process.wait(timeout=10)
    for interface in interfaces:
        subprocess.run(["ip", "link", "delete", interface], capture_output=True, check=False)
    for family in ("bridge", "inet"):
        subprocess.run(["nft", "delete", "table", family, bridge], capture_output=True, check=False)


@contextlib.contextmanager
def plant_network(
    host_names: Sequence[str], *, block_multicast: bool, subnet_index: int = 0
) -> Iterator[PlantNetwork]:
    """Namespaces ``host_names`` on one bridge, each at 10.<a>.<b>.<k + 1>/24 (a and b from
    this process and ``subnet_index``, so that tests in parallel never share a subnet),
    loopback up, a route for multicast on the plant interface and none out; multicast
    dropped at every bridge port with ``block_multicast``.
    """
    tag = f"{os.getpid() % 10000}{subnet_index}"
    bridge = f"pcm{tag}br"
    third = os.getpid() % 250
    second = 100 + subnet_index
    subnet = f"10.{second}.{third}.0/{PREFIX}"
    namespaces: list[str] = []
    interfaces = [bridge]
    hosts: dict[str, Host] = {}
    try:
        _run("ip", "link", "add", bridge, "type", "bridge")
        _run("ip", "link", "set", bridge, "up")
        for k, name in enumerate(host_names):
            namespace = f"pcm{tag}_{name}"
            port, inside = f"pcm{tag}h{k}", f"pcm{tag}n{k}"
            address = f"10.{second}.{third}.{k + 1}"
            _run("ip", "netns", "add", namespace)
            namespaces.append(namespace)
            _run("ip", "link", "add", port, "type", "veth", "peer", "name", inside)
            interfaces.append(port)
            _run("ip", "link", "set", inside, "netns", namespace)
            _run("ip", "link", "set", port, "master", bridge)
            _run("ip", "link", "set", port, "up")
            exec_in = ["ip", "netns", "exec", namespace]
            _run(*exec_in, "ip", "link", "set", "lo", "up")
            _run(*exec_in, "ip", "addr", "add", f"{address}/{PREFIX}", "dev", inside)
            _run(*exec_in, "ip", "link", "set", inside, "up")
            _run(*exec_in, "ip", "route", "add", "224.0.0.0/4", "dev", inside)
            hosts[name] = Host(name, namespace, inside, address, port)
        ports = [host.port for host in hosts.values()]
        _count_escapes(bridge, ports, subnet)
        if block_multicast:
            _block_multicast(bridge, ports)
        yield PlantNetwork(bridge, subnet, hosts, block_multicast)
    finally:
        _remove(bridge, namespaces, interfaces, list(hosts.values()))
