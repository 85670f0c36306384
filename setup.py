"""ament_python build of pipe_conveyor_monitor (colcon build, or pip for the venvs)."""

import shlex
import subprocess
import sys
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "pipe_conveyor_monitor"
COMMANDS = (
    "strain_sensor",
    "lateral_force_model",
    "plant_feed",
    "supervisor",
    "monitor",
    "calibrate",
    "review",
    "replay",
    "virtual_rig",
    "discovery_server",
    "site",
)
SCRIPT = """#!/bin/sh
# {package}'s {name}, on the interpreter it was installed with.
{hold}exec {launcher}{python} -P -m {package}.commands {name} "$@"
"""
HOLD = """# SIGINT and SIGTERM stay blocked (pending, not lost) until the command's own handling
# is in place: a signal at any moment from exec is a clean stop, never a traceback from
# CPython's start-up.
"""
NO_HOLD = """# This env(1) cannot block signals: CPython handles one during its start-up.
"""


def holds_signals() -> bool:
    """Whether env(1) can start a program with signals blocked (GNU coreutils >= 8.31)."""
    try:
        probe = ["env", "--block-signal=INT", "--block-signal=TERM", "true"]
        return subprocess.run(probe, capture_output=True, check=False).returncode == 0
    except OSError:
        return False


def command_scripts() -> list[str]:
    """The commands as shell scripts in build/commands, for this interpreter (pip's console
    scripts start the interpreter straight away, with no way to block signals before it).
    """
    directory = Path("build") / "commands"
    directory.mkdir(parents=True, exist_ok=True)
    hold = holds_signals()
    launcher = "env --block-signal=INT --block-signal=TERM " if hold else ""
    scripts = []
    for name in COMMANDS:
        path = directory / name
        path.write_text(
            SCRIPT.format(
                package=PACKAGE,
                name=name,
                hold=HOLD if hold else NO_HOLD,
                launcher=launcher,
                python=shlex.quote(sys.executable),
            ),
            encoding="utf-8",
        )
        path.chmod(0o755)
        scripts.append(str(path))
    return scripts


def files(pattern: str) -> list[str]:
    """Repository files matching ``pattern``, for data_files."""
    return sorted(str(path) for path in Path().glob(pattern))


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed", "virtual_rig/*.schema.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", files("config/*.yaml")),
        (f"share/{PACKAGE}/config/calibration", files("config/calibration/*.csv")),
        (f"share/{PACKAGE}/config/scenarios", files("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/msg_schemas", files("msg_schemas/*")),
    ],
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "PyYAML",
        "pymodbus",
        "npTDMS",
        "mcap",
        "zstandard",
        "zlib-ng",
        "mcap-ros2-support",
        "matplotlib",
        "jsonschema",
        "asyncua",
    ],
    # the supervisor's rerun view and review --rrd; the nodes run and record without it
    extras_require={"viewer": ["rerun-sdk"]},
    zip_safe=True,
    maintainer="pipe_conveyor_monitor maintainers",
    maintainer_email="maintainers@pipe-conveyor-monitor.invalid",
    description="Lateral-force monitor for the vertical section of a pipe belt conveyor.",
    license="Apache-2.0",
    python_requires=">=3.11",
    scripts=command_scripts(),
)
