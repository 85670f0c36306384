"""Finding LAMMPS and running one case as its own process group.

LAMMPS comes from the ``lammps`` wheel (its ``lmp`` binary inside the package directory)
and MPI from the ``mpich`` wheel (``mpirun`` and ``libmpi.so.12`` in the environment's
prefix). The package is located, never imported: LAMMPS is GPL-2.0 and stays a separate
program. MPI stays on this machine: one host, the fork launcher, the loopback interface.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import os
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from pipe_conveyor_monitor.virtual_rig.errors import EngineMissingError, SimulationFailedError

__all__ = [
    "Engine",
    "FinishedLog",
    "RunningProcesses",
    "find_engine",
    "finished_log",
    "run_case",
]

_THERMO = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\d+)\s+(\S+)\s*$")
ENGINE_PINS = ("lammps==2025.7.22.4.0", "mpich==5.0.2")
"""The engine's wheels, as requirements/virtual_rig.txt pins them (a test holds the two
together)."""
INSTALL_HINT = f"install them with: pip install {' '.join(ENGINE_PINS)}"


@dataclasses.dataclass(frozen=True)
class Engine:
    """The LAMMPS binary, the MPI launcher and the library directory MPI needs."""

    lmp: Path
    mpirun: Path
    library_directory: Path


@dataclasses.dataclass(frozen=True)
class FinishedLog:
    """What the log of a run that ended normally says: the version LAMMPS announced (its
    first line, e.g. ``LAMMPS (22 Jul 2025 - Update 4)``), its total wall time (s, to the
    second, as LAMMPS prints it) and the time its run commands took (s, the sum of its
    "Loop time" lines: the stepping alone).
    """

    version: str
    wall_time: float
    loop_time: float


_WALL_TIME = re.compile(r"^Total wall time: (\d+):(\d\d):(\d\d)\s*$", re.MULTILINE)
_LOOP_TIME = re.compile(r"^Loop time of (\S+) on", re.MULTILINE)


def finished_log(path: Path) -> FinishedLog | None:
    """The log at ``path`` if its run ended normally (LAMMPS writes its total wall time
    last), else None.
    """
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return None
    ended = _WALL_TIME.findall(text)
    if not ended:
        return None
    hours, minutes, seconds = map(int, ended[-1])
    version = next((line for line in text.splitlines() if line.startswith("LAMMPS (")), "LAMMPS")
    return FinishedLog(
        version=version.strip(),
        wall_time=3600.0 * hours + 60.0 * minutes + seconds,
        loop_time=sum(float(seconds) for seconds in _LOOP_TIME.findall(text)),
    )


class RunningProcesses:
    """The LAMMPS process groups running now, so that a signal can end them all."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._processes: set[subprocess.Popen[str]] = set()
        self.stopping = False

    def add(self, process: subprocess.Popen[str]) -> None:
        with self._lock:
            self._processes.add(process)
            if self.stopping:
                _terminate(process)

    def remove(self, process: subprocess.Popen[str]) -> None:
        with self._lock:
            self._processes.discard(process)

    def terminate_all(self) -> None:
        """SIGTERM to every group now running and every one started from now on."""
        with self._lock:
            self.stopping = True
            for process in self._processes:
                _terminate(process)


def _terminate(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGTERM)


def find_engine(prefix: Path | None = None) -> Engine:
    """LAMMPS and mpich of this environment (``prefix``: sys.prefix by default).

    Raises:
        EngineMissingError: either is not installed; the message says how to install them.
    """
    prefix = Path(sys.prefix) if prefix is None else prefix
    spec = importlib.util.find_spec("lammps")
    locations = [] if spec is None else list(spec.submodule_search_locations or [])
    lmp = next((Path(p) / "lmp" for p in locations if (Path(p) / "lmp").is_file()), None)
    mpirun = prefix / "bin" / "mpirun"
    library = prefix / "lib"
    missing = [
        name
        for name, present in (
            ("LAMMPS (the lammps wheel's lmp)", lmp is not None),
            (f"MPI ({mpirun})", mpirun.is_file()),
            (f"libmpi.so.12 ({library})", (library / "libmpi.so.12").exists()),
        )
        if not present
    ]
    if missing:
        raise EngineMissingError(f"the DEM engine is missing: {', '.join(missing)}; {INSTALL_HINT}")
    assert lmp is not None
    return Engine(lmp=lmp, mpirun=mpirun, library_directory=library)


def run_case(
    engine: Engine,
    directory: Path,
    script: Path,
    *,
    ranks: int,
    on_progress: Callable[[int, int], None],
    expected_spheres: int,
    running: RunningProcesses,
) -> None:
    """Run ``script`` in ``directory`` on ``ranks`` MPI ranks; ``on_progress(step, spheres)``
    for each thermo line. The run is its own process group, ended with this one's
    SIGTERM through ``running`` or an exception.

    Raises:
        SimulationFailedError: LAMMPS exited with an error (its last ERROR line is quoted),
            or spheres left the box (an unstable run).
    """
    environment = dict(os.environ)
    environment["LD_LIBRARY_PATH"] = ":".join(
        [str(engine.library_directory), *filter(None, [environment.get("LD_LIBRARY_PATH")])]
    )
    environment["OMP_NUM_THREADS"] = "1"
    command = [
        str(engine.mpirun),
        "-launcher",
        "fork",
        "-hosts",
        "localhost",
        "-iface",
        "lo",
        "-np",
        str(ranks),
        str(engine.lmp),
        "-in",
        script.name,
        "-log",
        "log.lammps",
        "-nocite",
    ]
    process = subprocess.Popen(
        command,
        cwd=directory,
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    running.add(process)
    spheres = expected_spheres
    errors: list[str] = []
    try:
        assert process.stdout is not None
        for line in process.stdout:
            if line.startswith("ERROR"):
                errors.append(line.strip())
            match = _THERMO.match(line)
            if match:
                spheres = int(match[3])
                on_progress(int(match[1]), spheres)
        code = process.wait()
    finally:
        _terminate(process)
        process.wait()
        if process.stdout is not None:
            process.stdout.close()
        running.remove(process)
    if running.stopping:
        raise SimulationFailedError(f"stopped by a signal in {directory}")
    if code != 0 or errors:
        reason = errors[-1] if errors else f"exit status {code}"
        raise SimulationFailedError(f"LAMMPS failed in {directory}: {reason}")
    if spheres < expected_spheres:
        raise SimulationFailedError(
            f"{expected_spheres - spheres} of {expected_spheres} spheres left the box in "
            f"{directory}: the run was unstable (a shorter step or a softer material)"
        )
