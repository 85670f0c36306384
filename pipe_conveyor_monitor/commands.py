"""The commands' entry points (setup.py's console scripts): SIGINT and SIGTERM are handled
from the first line, before a command's modules are imported (rclpy, numpy and scipy take
most of a second to load, more on a busy machine), so that a signal at any moment from
exec ends the command quietly: exit 0 for a node or ``monitor``/``replay`` (a stop
request), 130 for a tool interrupted by Ctrl-C, or death by SIGTERM; never a traceback.

Standard library only, up to the import of the command's own module.
"""

from __future__ import annotations

import importlib
import sys
from typing import NoReturn

from pipe_conveyor_monitor.stop_signal import StopSignal

__all__ = [
    "calibrate",
    "lateral_force_model",
    "monitor",
    "plant_feed",
    "replay",
    "review",
    "strain_sensor",
    "supervisor",
    "virtual_rig",
]

INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C
NODES = {
    "strain_sensor": "pipe_conveyor_monitor.nodes.strain_sensor",
    "lateral_force_model": "pipe_conveyor_monitor.nodes.lateral_force_model",
    "plant_feed": "pipe_conveyor_monitor.nodes.plant_feed",
    "supervisor": "pipe_conveyor_monitor.nodes.supervisor",
}
TOOLS = {
    "monitor": "pipe_conveyor_monitor.tools.monitor",
    "replay": "pipe_conveyor_monitor.tools.replay",
    "review": "pipe_conveyor_monitor.tools.review",
    "calibrate": "pipe_conveyor_monitor.tools.calibrate",
    "virtual_rig": "pipe_conveyor_monitor.tools.virtual_rig",
}


def _node(program: str) -> NoReturn:
    with StopSignal() as stop:
        command = importlib.import_module(NODES[program]).COMMAND
        process = importlib.import_module("pipe_conveyor_monitor.nodes.process")
        raise SystemExit(process.run_command(command, sys.argv, stop))


def _tool(program: str) -> NoReturn:
    with StopSignal() as stop:
        module = importlib.import_module(TOOLS[program])
    if stop.requested.is_set():  # asked to stop while it loaded: nothing was done
        raise SystemExit(0)
    try:  # the tool installs its own handling where it has something to finish
        raise SystemExit(module.main())
    except KeyboardInterrupt:
        raise SystemExit(INTERRUPTED) from None


def strain_sensor() -> NoReturn:
    """The strain_sensor node."""
    _node("strain_sensor")


def lateral_force_model() -> NoReturn:
    """The lateral_force_model node."""
    _node("lateral_force_model")


def plant_feed() -> NoReturn:
    """The plant_feed node."""
    _node("plant_feed")


def supervisor() -> NoReturn:
    """The supervisor node."""
    _node("supervisor")


def monitor() -> NoReturn:
    """The whole suite in one process (the demo)."""
    _tool("monitor")


def replay() -> NoReturn:
    """Play recordings back with /clock."""
    _tool("replay")


def review() -> NoReturn:
    """The incident report of recordings."""
    _tool("review")


def calibrate() -> NoReturn:
    """The model's calibration from a CSV or recordings."""
    _tool("calibrate")


def virtual_rig() -> NoReturn:
    """The study's DEM experiment on LAMMPS."""
    _tool("virtual_rig")
