"""The commands' entry point. Each installed command is a small script (setup.py writes
it) that execs ``python -m pipe_conveyor_monitor.commands PROGRAM ...`` with SIGINT and
SIGTERM blocked: a signal that comes while the interpreter starts stays pending, never a
traceback from CPython's own start-up. Here the handling is put in place first and the
signals unblocked (:class:`StopSignal`), before a command's modules are imported (rclpy,
numpy and scipy take most of a second to load, more on a busy machine), so a signal at any
moment from exec ends the command quietly: exit 0 for a node or ``monitor``/``replay`` (a
stop request), death by SIGINT for a tool interrupted by Ctrl-C (status 130 in a shell);
never a traceback.

Standard library only, up to the import of the command's own module.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from typing import NoReturn

from pipe_conveyor_monitor.core.exit_status import INTERRUPTED, UNUSABLE
from pipe_conveyor_monitor.core.stop_signal import StopSignal

__all__ = ["NODES", "TOOLS", "main", "run"]

NODES = {
    "strain_sensor": "pipe_conveyor_monitor.nodes.strain_sensor",
    "lateral_force_model": "pipe_conveyor_monitor.nodes.lateral_force_model",
    "plant_feed": "pipe_conveyor_monitor.nodes.plant_feed",
    "supervisor": "pipe_conveyor_monitor.nodes.supervisor",
    "site": "pipe_conveyor_monitor.nodes.site",
}
TOOLS = {
    "monitor": "pipe_conveyor_monitor.tools.monitor",
    "replay": "pipe_conveyor_monitor.tools.replay",
    "review": "pipe_conveyor_monitor.tools.review",
    "calibrate": "pipe_conveyor_monitor.tools.calibrate",
    "virtual_rig": "pipe_conveyor_monitor.tools.virtual_rig",
    "discovery_server": "pipe_conveyor_monitor.tools.discovery_server",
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
    except KeyboardInterrupt:  # ends as interrupted, as a shell expects (status 130 there)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
        raise SystemExit(INTERRUPTED) from None  # not reached


def run(program: str) -> NoReturn:
    """The command ``program`` with the arguments after ``sys.argv[0]``."""
    (_node if program in NODES else _tool)(program)


def main() -> NoReturn:
    """``python -m pipe_conveyor_monitor.commands PROGRAM [ARGUMENT ...]``: what each
    installed command runs (setup.py writes the scripts), ``PROGRAM`` as its name.
    """
    if len(sys.argv) < 2 or sys.argv[1] not in NODES | TOOLS:
        print(
            f"usage: python -m {__spec__.name} {{{','.join(NODES | TOOLS)}}} ...", file=sys.stderr
        )
        raise SystemExit(UNUSABLE)
    sys.argv = sys.argv[1:]
    run(sys.argv[0])


if __name__ == "__main__":
    main()
