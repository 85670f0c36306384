"""The package's executables as processes of their own, for the tests that signal them."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from waiting import wait_until

REPO = Path(__file__).parents[1]
MODULES = {
    "supervisor": "pipe_conveyor_monitor.nodes.supervisor",
    "strain_sensor": "pipe_conveyor_monitor.nodes.strain_sensor",
    "lateral_force_model": "pipe_conveyor_monitor.nodes.lateral_force_model",
    "monitor": "pipe_conveyor_monitor.tools.monitor",
}


def start(executable: str, arguments: Sequence[str], cwd: Path) -> subprocess.Popen[str]:
    """``executable`` from this checkout with ``arguments``, its output piped as text."""
    return subprocess.Popen(
        [sys.executable, "-m", MODULES[executable], *arguments],
        cwd=cwd,
        env=os.environ | {"PYTHONPATH": str(REPO)},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def catches(pid: int, signum: int) -> bool:
    """Whether the process has a handler of its own for ``signum`` (SigCgt in /proc)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text(encoding="ascii")
    except OSError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) >> (signum - 1) & 1)


def wait_for_handler(process: subprocess.Popen[str], signum: int) -> None:
    """Until ``process`` has installed its handler for ``signum`` (the Python program runs)."""
    wait_until(
        lambda: catches(process.pid, signum) or process.poll() is not None,
        awaiting=f"pid {process.pid} to handle signal {signum}",
        timeout_s=60.0,
    )
