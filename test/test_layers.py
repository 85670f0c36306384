"""The package's layers import only downwards, and only the nodes and tools touch ROS.

Bottom to top: what each layer may use is itself and every layer before it in ``LAYERS``.
A new import that points upwards, or rclpy in a plain-Python layer, fails here by name.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

PACKAGE = Path(__file__).parents[1] / "pipe_conveyor_monitor"
LAYERS = (
    "core",  # units, levels, exit statuses, the CDR field reader, files people write
    "physics",  # the Janssen/fractal model and its calibration
    "acquisition",  # sources and the signal chain
    "detection",  # overloads, input screening, health
    "recording",  # MCAP writing
    "visualisation",  # rerun
    "fieldbus",  # the PLC's alarm registers
    "review",  # reading recordings back
    "calibration",  # the measured points a fit takes
    "virtual_rig",  # the study's DEM
    "nodes",  # the ROS 2 shells
    "tools",  # the commands' programs
    "commands",  # the entry point
)
ROS_FREE = LAYERS[: LAYERS.index("nodes")]
ROS_MODULES = ("rclpy", "rosidl", "builtin_interfaces", "rosgraph_msgs", "rcl_interfaces")


def _layer(path: Path) -> str:
    return path.relative_to(PACKAGE).parts[0].removesuffix(".py")


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every absolute import in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)


def test_every_module_belongs_to_a_layer() -> None:
    assert {_layer(p) for p in MODULES} <= set(LAYERS)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_module_imports_only_its_own_layer_and_those_below(path: Path) -> None:
    own = LAYERS.index(_layer(path))
    upward = [
        f"line {line}: {module}"
        for line, module in _imports(path)
        if module.startswith(f"{PACKAGE.name}.") and LAYERS.index(module.split(".")[1]) > own
    ]
    assert not upward, f"{_layer(path)} imports a layer above it: {upward}"


@pytest.mark.parametrize(
    "path",
    [p for p in MODULES if _layer(p) in ROS_FREE],
    ids=lambda p: str(p.relative_to(PACKAGE)),
)
def test_the_plain_python_layers_never_import_ros(path: Path) -> None:
    ros = [
        f"line {line}: {module}"
        for line, module in _imports(path)
        if module.split(".")[0] in ROS_MODULES or module.split(".")[0].endswith("_msgs")
    ]
    assert not ros, f"{_layer(path)} is plain Python, yet imports {ros}"


TEST_MODULES = sorted(
    p for p in (PACKAGE.parent / "test").rglob("test_*.py") if "node_modules" not in p.parts
)


@pytest.mark.parametrize("path", TEST_MODULES, ids=lambda p: p.name)
def test_a_test_module_shares_nothing_with_another_but_through_a_helper(path: Path) -> None:
    """What two test modules share lives in a helper module (test/*.py without test_):
    importing a test module would collect and run its tests twice.
    """
    imported = [f"line {line}: {m}" for line, m in _imports(path) if m.startswith("test_")]
    assert not imported, imported


@pytest.mark.parametrize("tool", ["review", "calibrate"])
def test_the_tools_that_read_files_start_without_ros(tool: str) -> None:
    """Review and calibrate import no ROS: rclpy would cost them 20 MiB of memory and a
    tenth of a second at every start (what review's memory and its speed on a small file
    are measured with).
    """
    loaded = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import sys, pipe_conveyor_monitor.tools.{tool}; "
            "print(sorted({m.split('.')[0] for m in sys.modules}))",
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    ros = [m for m in ast.literal_eval(loaded) if m in ROS_MODULES or m.endswith("_msgs")]
    assert not ros, f"{tool} imports {ros}"
