"""The shipped deployment as a test starts it: each node's command is the template unit's
own ``ExecStart`` line with the environment file's variables (the paths substituted), in a
working directory of its own as ``StateDirectory=`` gives it, with a ``NOTIFY_SOCKET`` bound
for it as systemd would.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
from collections.abc import Iterator, Mapping
from pathlib import Path

from loopback import free_port

REPO = Path(__file__).parents[1]
DEPLOY = REPO / "deploy"
TEMPLATE = DEPLOY / "pipe-conveyor-monitor@.service"
TARGET = DEPLOY / "pipe-conveyor-monitor.target"
ENVIRONMENT = DEPLOY / "pipe-conveyor-monitor.env"
DISCOVERY_SERVER = DEPLOY / "pipe-conveyor-discovery-server@.service"
DISCOVERY_ENVIRONMENT = DEPLOY / "discovery-server.env"
INSTALLED = "/opt/pipe_conveyor_monitor"
"""Where the unit expects ``make install``'s venv."""
CONFIGURED = "/etc/pipe_conveyor_monitor"
NODES = ("strain_sensor", "plant_feed", "lateral_force_model", "supervisor")
STATION = (
    "strain_sensor_six_gauges.yaml",
    "plant_feed_station_3.yaml",
    "lateral_force_model_station_3.yaml",
    "supervisor_station_3.yaml",
)
"""The station example's files, concatenated into one plant file as the README says."""


def unit_settings(path: Path = TEMPLATE) -> dict[str, list[str]]:
    """A unit file's settings, every value of each key in order."""
    found: dict[str, list[str]] = {}
    for line in path.read_text("utf-8").splitlines():
        if "=" in line and not line.startswith(("#", "[")):
            key, value = line.split("=", 1)
            found.setdefault(key, []).append(value)
    return found


def environment_file() -> dict[str, str]:
    """The variables of the shipped environment file."""
    return {key: values[-1] for key, values in unit_settings(ENVIRONMENT).items()}


@dataclasses.dataclass(frozen=True)
class StationPorts:
    """Loopback ports of the station's devices: the bridge transmitter the strain_sensor
    polls, the PLC the plant_feed polls, the supervisor's alarm registers.
    """

    transmitter: int = dataclasses.field(default_factory=free_port)
    plc: int = dataclasses.field(default_factory=free_port)
    alarms: int = dataclasses.field(default_factory=free_port)


def station_file(directory: Path, ports: StationPorts) -> Path:
    """The README's concatenation of the station example, one section per node, its
    devices on ``ports``.
    """
    text = "".join((REPO / "config" / name).read_text("utf-8") for name in STATION)
    polled: Iterator[int] = iter((ports.transmitter, ports.plc))  # in the files' order
    text = re.sub(r"port: 502\b", lambda _: f"port: {next(polled)}", text)
    plant = directory / "plant.yaml"
    plant.write_text(text.replace("port: 5020", f"port: {ports.alarms}"), "utf-8")
    return plant


def exec_start(
    instance: str, installed: Path, variables: Mapping[str, str], unit: Path = TEMPLATE
) -> list[str]:
    """The ExecStart of ``unit`` (a template) for ``instance``: the venv at ``installed``,
    ``${NAME}`` (a word or part of one, as systemd substitutes) from ``variables``.
    """
    line = unit_settings(unit)["ExecStart"][0].replace(INSTALLED, str(installed))
    line = line.replace("%i", instance)
    return [
        re.sub(r"\$\{(\w+)\}", lambda m: variables.get(m[1], m[0]), word)
        for word in shlex.split(line)
    ]


def unit_variables(plant: Path) -> dict[str, str]:
    """The environment file's variables with the plant file, in this test run's domain."""
    return environment_file() | {
        "PARAMS_FILE": str(plant),
        "ROS_DOMAIN_ID": os.environ["ROS_DOMAIN_ID"],
    }


class UnitProcess:
    """One node started as its unit starts it, its output in ``output.log`` of its working
    directory (``directory/var/<node>``), its notifications on a socket bound here.
    """

    def __init__(
        self, node: str, directory: Path, installed: Path, variables: Mapping[str, str]
    ) -> None:
        self.node = node
        self.working = directory / "var" / node
        self.working.mkdir(parents=True)
        address = str(directory / f"{node}.notify")
        self.notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.notify.bind(address)
        with (self.working / "output.log").open("w", encoding="utf-8") as log:
            self.process = subprocess.Popen(
                exec_start(node, installed, variables),
                cwd=self.working,
                env=systemd_environment(self.working)
                | dict(variables)
                | {"NOTIFY_SOCKET": address},
                stdout=log,
                stderr=subprocess.STDOUT,
            )

    def notification(self, timeout_s: float = 60.0) -> bytes:
        """The next datagram the node sends systemd."""
        self.notify.settimeout(timeout_s)
        return self.notify.recv(64)

    def output(self) -> str:
        """What it printed so far."""
        return (self.working / "output.log").read_text("utf-8", errors="replace")

    def stop(self, signum: int = signal.SIGTERM, timeout_s: float = 30.0) -> int:
        """Send ``signum`` and wait: its exit status."""
        self.process.send_signal(signum)
        return self.process.wait(timeout=timeout_s)

    def close(self) -> None:
        """Kill it if it still runs; release the socket."""
        self.notify.close()
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)


def runtime_install(directory: Path) -> Path:
    """``make install`` from a clean copy of this checkout (its tracked and new files, as
    a clone would hold them) into ``directory/runtime``: the venv a plant PC gets.
    """
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        check=True,
    ).stdout.decode()
    checkout = directory / "checkout"
    for name in filter(None, listed.split("\0")):
        source = REPO / name
        if source.is_file():  # a tracked file deleted in the work tree is not copied
            (checkout / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, checkout / name)
    prefix = directory / "runtime"
    subprocess.run(
        ["make", "--no-print-directory", "install", f"PREFIX={prefix}"],
        cwd=checkout,
        check=True,
        capture_output=True,
        timeout=600,
    )
    return prefix


def systemd_environment(working: Path) -> dict[str, str]:
    """What systemd gives a service of its own before ``EnvironmentFile=``: no variable of
    the shell that started it (no sourced ROS, no AMENT_PREFIX_PATH).
    """
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": str(working), "LANG": "C.UTF-8"}
