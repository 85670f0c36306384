"""The systemd unit in deploy/: systemd accepts it, and the command it runs starts the suite
on a parameters file and stops on the signal it sends (SIGTERM) with status 0.
"""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
from pathlib import Path

import pytest
import yaml
from processes import wait_for_handler
from waiting import wait_until

REPO = Path(__file__).parents[1]
UNIT = REPO / "deploy" / "pipe-conveyor-monitor.service"
INSTALLED = "/opt/pipe_conveyor_monitor"


def unit_here(directory: Path) -> Path:
    """The unit with this checkout where it says the checkout is."""
    here = directory / UNIT.name
    here.write_text(UNIT.read_text(encoding="utf-8").replace(INSTALLED, str(REPO)), "utf-8")
    return here


def settings(unit: Path) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for line in unit.read_text(encoding="utf-8").splitlines():
        if "=" in line and not line.startswith(("#", "[")):
            key, value = line.split("=", 1)
            found.setdefault(key, []).append(value)
    return found


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze here")
def test_systemd_accepts_the_unit(tmp_path: Path) -> None:
    result = subprocess.run(
        ["systemd-analyze", "verify", str(unit_here(tmp_path))],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_the_units_command_runs_the_suite_and_stops_on_its_kill_signal(tmp_path: Path) -> None:
    unit = settings(unit_here(tmp_path))
    assert unit["KillSignal"] == ["SIGTERM"]
    assert unit["RestartPreventExitStatus"] == ["2"]  # a bad parameters file is not retried
    plant = tmp_path / "plant.yaml"
    plant.write_text(
        yaml.safe_dump({"/**/supervisor": {"ros__parameters": {"hardware_id": "conveyor_1"}}}),
        "utf-8",
    )
    command = shlex.split(unit["ExecStart"][0])
    command = [
        str(plant) if arg == "/etc/pipe_conveyor_monitor/plant.yaml" else arg for arg in command
    ]
    command[command.index("--output") + 1] = str(tmp_path / "recordings")
    environment = dict(value.split("=", 1) for value in unit["Environment"])
    environment["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"]  # this test run's domain
    process = subprocess.Popen(
        command,
        cwd=unit["WorkingDirectory"][0],
        env=os.environ | environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        wait_for_handler(process, signal.SIGTERM)
        wait_until(lambda: any((tmp_path / "recordings").glob("*.mcap")), awaiting="the recording")
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=10)
    assert process.returncode == 0, output
    assert "monitor: the plant's inputs" in output
    assert "incidents (" in output
