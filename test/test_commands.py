"""The set-up installs the package into the venv: its tools and nodes are commands in
.venv/bin, and ``python -m pipe_conveyor_monitor...`` works from any directory.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes import (
    lateral_force_model,
    plant_feed,
    site,
    strain_sensor,
    supervisor,
)
from pipe_conveyor_monitor.nodes.process import NodeCommand

pytestmark = pytest.mark.process

BIN = Path(sys.prefix) / "bin"
TOOLS = ("calibrate", "monitor", "review", "replay", "virtual_rig", "discovery_server")
NODES = ("strain_sensor", "lateral_force_model", "supervisor", "plant_feed", "site")
COMMANDS: dict[str, NodeCommand] = {
    module.COMMAND.program: module.COMMAND
    for module in (strain_sensor, lateral_force_model, supervisor, plant_feed, site)
}


@pytest.mark.parametrize("name", TOOLS)
def test_each_tool_is_a_command_that_explains_itself_from_any_directory(
    name: str, tmp_path: Path
) -> None:
    result = subprocess.run(
        [str(BIN / name), "--help"], cwd=tmp_path, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: {name} ")


@pytest.mark.parametrize("name", NODES)
def test_each_node_command_lists_its_parameters_and_starts_no_node(
    name: str, tmp_path: Path, ros: RosHarness
) -> None:
    """``--help`` prints the declared table and leaves: no node of it ever joins the graph
    (the test's own node watches the domain while it runs), nothing is written.
    """
    watcher = ros.node("watcher")
    process = subprocess.Popen(
        [str(BIN / name), "--help"], cwd=tmp_path, stdout=subprocess.PIPE, text=True
    )
    seen: set[str] = set()

    def finished() -> bool:
        seen.update(watcher.get_node_names())
        return process.poll() is not None

    ros.spin_until(finished, awaiting="the help printed")
    printed, _ = process.communicate(timeout=10)
    assert process.returncode == 0
    assert printed.startswith(f"usage: {name} [--help] [--ros-args ")
    lines = printed.splitlines()
    heading = next(k for k, line in enumerate(lines) if line.startswith("parameters ("))
    assert lines[heading + 1].split()[:3] == ["name", "type", "default"]
    listed = {line.split()[0] for line in lines[heading + 2 :]}
    assert listed == set(COMMANDS[name].parameters)
    assert name not in seen
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", NODES)
def test_an_argument_that_is_neither_ros_nor_the_commands_is_one_line_and_exit_2(
    name: str, tmp_path: Path
) -> None:
    result = subprocess.run(
        [str(BIN / name), "--params", "plant.yaml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert result.stderr == (
        f"{name}: error: unknown argument '--params' (ROS arguments follow --ros-args; "
        "--help lists the parameters)\n"
    )
    assert list(tmp_path.iterdir()) == []


def test_the_modules_run_from_outside_the_checkout(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pipe_conveyor_monitor.tools.calibrate", "--help"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
