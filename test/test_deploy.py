"""The systemd units in deploy/: systemd accepts them, and the command the template runs
for each node, with the environment file's settings, starts that node on the shipped
station example, says READY on the NOTIFY_SOCKET systemd would give it, and stops on the
signal systemd sends (SIGTERM) with status 0.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
from pathlib import Path

import pytest
from loopback import free_port

REPO = Path(__file__).parents[1]
DEPLOY = REPO / "deploy"
TEMPLATE = DEPLOY / "pipe-conveyor-monitor@.service"
TARGET = DEPLOY / "pipe-conveyor-monitor.target"
ENVIRONMENT = DEPLOY / "pipe-conveyor-monitor.env"
INSTALLED = "/opt/pipe_conveyor_monitor"
CONFIGURED = "/etc/pipe_conveyor_monitor"
NODES = ("strain_sensor", "plant_feed", "lateral_force_model", "supervisor")
STATION = (
    "strain_sensor_six_gauges.yaml",
    "plant_feed_station_3.yaml",
    "lateral_force_model_station_3.yaml",
    "supervisor_station_3.yaml",
)


def settings(text: str) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for line in text.splitlines():
        if "=" in line and not line.startswith(("#", "[")):
            key, value = line.split("=", 1)
            found.setdefault(key, []).append(value)
    return found


def environment_file() -> dict[str, str]:
    return {key: values[-1] for key, values in settings(ENVIRONMENT.read_text("utf-8")).items()}


def station_file(directory: Path) -> Path:
    """The README's concatenation of the station example, one section per node; the PLC
    and transmitter on free loopback ports (no device answers there: the nodes report it).
    """
    plant = directory / "plant.yaml"
    text = "".join((REPO / "config" / name).read_text("utf-8") for name in STATION)
    devices = re.sub(r"port: 502\b", lambda _: f"port: {free_port()}", text)
    plant.write_text(devices.replace("port: 5020", f"port: {free_port()}"), "utf-8")
    return plant


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze here")
def test_systemd_accepts_every_nodes_unit_and_the_target(tmp_path: Path) -> None:
    units = [tmp_path / TARGET.name]
    shutil.copy(TARGET, units[0])
    (tmp_path / ENVIRONMENT.name).write_text(ENVIRONMENT.read_text("utf-8"), "utf-8")
    text = (
        TEMPLATE.read_text("utf-8")
        .replace(INSTALLED, str(REPO))
        .replace(f"{CONFIGURED}/{ENVIRONMENT.name}", str(tmp_path / ENVIRONMENT.name))
    )
    for node in NODES:
        unit = tmp_path / f"pipe-conveyor-monitor@{node}.service"
        unit.write_text(text, "utf-8")
        units.append(unit)
    result = subprocess.run(
        ["systemd-analyze", "verify", *map(str, units)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_the_units_run_as_a_dedicated_account_hardened_with_a_watchdog() -> None:
    unit = settings(TEMPLATE.read_text("utf-8"))
    assert unit["Type"] == ["notify"]
    assert unit["WatchdogSec"] == ["30"]
    assert unit["User"] == unit["Group"] == ["pipe-conveyor"]
    assert unit["StateDirectory"] == ["pipe-conveyor-monitor"]
    for hardening in ("ProtectSystem", "ProtectHome", "NoNewPrivileges", "PrivateTmp"):
        assert hardening in unit
    assert unit["RestartPreventExitStatus"] == ["2"]  # a bad parameters file is not retried
    assert environment_file()["ROS_DOMAIN_ID"] != "42"  # not the demo's domain


def test_each_nodes_command_starts_on_the_station_example_ready_and_stops_on_sigterm(
    tmp_path: Path,
) -> None:
    unit = settings(TEMPLATE.read_text("utf-8"))
    assert unit["KillSignal"] == ["SIGTERM"]
    plant = station_file(tmp_path)
    variables = environment_file() | {"PARAMS_FILE": str(plant)}
    variables["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]  # this test run's domain
    processes: dict[str, tuple[subprocess.Popen[str], socket.socket]] = {}
    try:
        for node in NODES:
            line = unit["ExecStart"][0].replace(INSTALLED, str(REPO)).replace("%i", node)
            command = [
                variables.get(arg[2:-1], arg) if arg.startswith("${") else arg
                for arg in shlex.split(line)
            ]
            notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            notify.bind(str(tmp_path / f"{node}.notify"))
            notify.settimeout(60.0)
            working = tmp_path / "var" / node
            working.mkdir(parents=True)
            processes[node] = (
                subprocess.Popen(
                    command,
                    cwd=working,
                    env=os.environ
                    | variables
                    | {"NOTIFY_SOCKET": str(tmp_path / f"{node}.notify")},
                    stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT,
                    text=True,
                ),
                notify,
            )
        for node, (_, notify) in processes.items():
            assert notify.recv(64) == b"READY=1", node
        outputs = {}
        for node, (process, _) in processes.items():
            process.send_signal(signal.SIGTERM)
            outputs[node], _ = process.communicate(timeout=30)
    finally:
        for process, notify in processes.values():
            notify.close()
            if process.poll() is None:
                process.kill()
                process.communicate(timeout=10)
    for node, (process, _) in processes.items():
        assert process.returncode == 0, (node, outputs[node])
        assert "Traceback" not in outputs[node]
    recordings = list((tmp_path / "var" / "supervisor" / "recordings").glob("*.mcap"))
    assert recordings  # under the working directory systemd gives it (StateDirectory)
