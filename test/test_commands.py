"""The set-up installs the package into the venv: its tools and nodes are commands in
.venv/bin, and ``python -m pipe_conveyor_monitor...`` works from any directory.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.prefix) / "bin"
TOOLS = ("calibrate", "monitor", "review", "replay", "virtual_rig")
NODES = ("strain_sensor", "lateral_force_model", "supervisor", "plant_feed")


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
def test_each_node_is_a_command(name: str) -> None:
    assert os.access(BIN / name, os.X_OK)


def test_the_modules_run_from_outside_the_checkout(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pipe_conveyor_monitor.tools.calibrate", "--help"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
