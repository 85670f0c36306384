"""Every executable stops cleanly on SIGINT and SIGTERM whenever it comes: while the node is
built, while it spins, while it stops; exit 0, no traceback, every MCAP file finished.

A process can only handle a signal once its Python program has installed the handler, so
each trial waits for that (SigCgt in /proc) and then signals after a random delay. The
delays are drawn from a seeded generator: the seed is printed, and a failure can be rerun.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from loopback import free_port
from mcap.reader import make_reader
from processes import start, wait_for_handler
from scenario_files import lump_scenario
from waiting import wait_until

TRIALS = 4
"""Per executable: signals alternate SIGINT and SIGTERM; delays up to MAX_DELAY_S."""
MAX_DELAY_S = 2.0
SEED = int(os.environ.get("SIGNAL_TRIALS_SEED", str(int(time.time()))))


def arguments(executable: str, trial: int, directory: Path) -> list[str]:
    namespace = f"/signal_trial_{trial}"
    if executable == "monitor":
        scenario = lump_scenario(
            directory / "s.yaml", duration=30.0, lump_start=1.0, lump_duration=1.0
        )
        return ["--scenario", str(scenario), "--output", str(directory / "recordings")]
    ros = ["--ros-args", "-r", f"__ns:={namespace}"]
    if executable == "supervisor":
        ros += [
            "-p",
            f"recording.directory:={directory / 'recordings'}",
            "-p",
            "diagnostic_period:=0.1",
        ]
    return ros


def finished_recordings(directory: Path) -> Iterator[tuple[Path, bool]]:
    for path in sorted((directory / "recordings").glob("*.mcap")):
        with path.open("rb") as stream:
            yield path, make_reader(stream).get_summary() is not None


@pytest.mark.parametrize(
    "executable", ["supervisor", "strain_sensor", "lateral_force_model", "monitor"]
)
def test_a_signal_at_any_moment_is_a_clean_stop(executable: str, tmp_path: Path) -> None:
    rng = random.Random(f"{SEED}-{executable}")
    print(f"signal trials of {executable}: seed {SEED}")
    for trial in range(TRIALS):
        directory = tmp_path / f"trial_{trial}"
        directory.mkdir()
        signum = (signal.SIGINT, signal.SIGTERM)[trial % 2]
        process = start(executable, arguments(executable, trial, directory), directory)
        try:
            wait_for_handler(process, signal.SIGTERM)
            delay = rng.uniform(0.0, MAX_DELAY_S)
            time.sleep(delay)  # the moment of the signal is the point of the test
            process.send_signal(signum)
            output, _ = process.communicate(timeout=30)
        finally:
            if process.poll() is None:
                process.kill()
                process.communicate(timeout=10)
        where = f"{executable}, trial {trial}, {signal.Signals(signum).name} after {delay:.3f} s"
        assert process.returncode == 0, f"{where}: exit {process.returncode}\n{output}"
        assert "Traceback" not in output, f"{where}\n{output}"
        for path, finished in finished_recordings(directory):
            assert finished, f"{where}: {path.name} has no summary"


def test_a_second_signal_while_stopping_ends_the_process_at_once(tmp_path: Path) -> None:
    process = start("supervisor", arguments("supervisor", 99, tmp_path), tmp_path)
    try:
        wait_for_handler(process, signal.SIGTERM)
        wait_until(  # running and recording: there is something to stop
            lambda: any((tmp_path / "recordings").glob("*.mcap")) or process.poll() is not None,
            awaiting="the supervisor's first recording",
            timeout_s=60.0,
        )
        process.send_signal(signal.SIGTERM)
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        raise
    assert process.returncode in (0, 128 + signal.SIGTERM), output
    assert "Traceback" not in output


def children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid``."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text(encoding="ascii").rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def test_the_viewer_a_supervisor_serves_dies_with_it_even_on_sigkill(tmp_path: Path) -> None:
    grpc_port, web_port = free_port(), free_port()
    process = start(
        "supervisor",
        [
            *arguments("supervisor", 98, tmp_path),
            "-p",
            "rerun.mode:=serve",
            "-p",
            f"rerun.grpc_port:={grpc_port}",
            "-p",
            f"rerun.web_port:={web_port}",
        ],
        tmp_path,
    )
    try:
        wait_for_handler(process, signal.SIGTERM)
        wait_until(lambda: bool(children(process.pid)), awaiting="the viewer started")
        (viewer,) = children(process.pid)
        process.kill()
        process.communicate(timeout=10)
        wait_until(lambda: not Path(f"/proc/{viewer}").exists(), awaiting="the viewer gone")
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=10)
