"""Every command stops cleanly on SIGINT and SIGTERM whenever it comes, from the moment of
exec on: while the interpreter starts, while the node is built, while it spins, while it
stops. Exit 0 with every MCAP file finished, or death by that signal before the command
opened any file; never a traceback.

The commands run as installed (the scripts in the venv's bin), all trials at once so that
start-up is slow and the signals meet every phase of it. The delays are drawn uniformly
from a seeded generator: the seed is printed, and a failure can be rerun.
"""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from loopback import free_port
from mcap.reader import make_reader
from processes import start, wait_for_handler
from rig_configs import tiny_rig, write_rig
from scenario_files import lump_scenario
from waiting import wait_until

from pipe_conveyor_monitor.nodes.process import CLEANUP_S

pytestmark = pytest.mark.process

BIN = Path(sys.prefix) / "bin"
REPO = Path(__file__).parents[1]
MAX_DELAY_S = 3.0
"""Signals come uniformly from 0 to this long after exec."""
SEED = int(os.environ.get("SIGNAL_TRIALS_SEED", "20261218"))
"""The same moments every run (CI reproducible); set SIGNAL_TRIALS_SEED for others."""
NODES = ("strain_sensor", "plant_feed", "lateral_force_model", "supervisor")


def arguments(command: str, trial: str, directory: Path, recording: Path) -> list[str]:
    """What each command is given: a node in a namespace of its own, a tool real work."""
    if command == "monitor":
        scenario = lump_scenario(
            directory / "s.yaml", duration=30.0, lump_start=1.0, lump_duration=1.0
        )
        return ["--scenario", str(scenario), "--output", str(directory / "recordings")]
    if command == "virtual_rig":
        rig = write_rig(
            directory.parent / f"rig_{trial}.yaml",
            tiny_rig(sizes={"diameters": [0.008], "spread": 0.05}),
        )
        return [str(rig), "--output", str(directory / "out")]
    ros = ["--ros-args", "-r", f"__ns:=/signal_{trial}"]
    return {
        "supervisor": supervisor_arguments(trial),
        "plant_feed": [
            *ros,
            "-p",
            "particle_size.source:=parameter",
            "-p",
            "particle_size.value:=0.03",
        ],
        "replay": [str(recording), *ros],
        "review": [str(recording), "--json", str(directory / "report.json")],
        "calibrate": ["--mcap", str(recording), "--output", str(directory / "calibration.yaml")],
    }.get(command, ros)


def supervisor_arguments(trial: str) -> list[str]:
    """A supervisor in a namespace of its own, recording into ./recordings."""
    return ["--ros-args", "-r", f"__ns:=/signal_{trial}", "-p", "diagnostic_period:=0.1"]


def files_in(directory: Path) -> list[Path]:
    return sorted(path for path in directory.rglob("*") if path.is_file())


def finished_recordings(directory: Path) -> Iterator[tuple[Path, bool]]:
    for path in sorted(directory.rglob("*.mcap")):
        with path.open("rb") as stream:
            yield path, make_reader(stream).get_summary() is not None


COMMANDS = (*NODES, "monitor", "replay", "review", "calibrate", "virtual_rig")


def test_a_signal_at_any_moment_from_exec_is_a_clean_stop_for_every_command(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    rng = random.Random(SEED)
    print(f"signal trials: seed {SEED}")
    trials = []
    for command in COMMANDS:
        for signum in (signal.SIGINT, signal.SIGTERM):
            trial = f"{command}_{signum.name}"
            directory = tmp_path / trial
            directory.mkdir()
            command_line = [str(BIN / command)]
            command_line += arguments(command, trial, directory, feed_steps_recording[0])
            trials.append((trial, signum, rng.uniform(0.0, MAX_DELAY_S), directory, command_line))
    processes = {}
    try:
        started = time.monotonic()
        for trial, _, _, directory, command_line in trials:
            processes[trial] = subprocess.Popen(
                command_line,
                cwd=directory,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
        for trial, signum, delay, _, _ in sorted(trials, key=lambda t: t[2]):
            time.sleep(max(0.0, started + delay - time.monotonic()))  # the moment is the test
            processes[trial].send_signal(signum)
        outputs = {
            trial: process.communicate(timeout=60)[0] for trial, process in processes.items()
        }
    finally:
        for process in processes.values():
            if process.poll() is None:
                process.kill()
                process.communicate(timeout=10)
    for trial, signum, delay, directory, _ in trials:
        status, output = processes[trial].returncode, outputs[trial]
        where = f"{trial} after {delay:.3f} s (seed {SEED}): exit {status}\n{output}"
        assert "Traceback" not in output, where
        assert "Fatal Python error" not in output, where
        assert status in (0, -signum), where
        if status == -signum:
            assert files_in(directory) == [], where  # killed before it opened any file
        for path, finished in finished_recordings(directory):
            assert finished, f"{where}: {path.name} has no summary"


def hanging_node(directory: Path, **environment: str) -> subprocess.Popen[str]:
    """test/hanging_node.py in ``directory`` (its files there say where it hangs), with
    ``environment`` added to this one, its output piped as text.
    """
    return subprocess.Popen(
        [sys.executable, str(REPO / "test" / "hanging_node.py")],
        cwd=directory,
        env=os.environ | {"PYTHONPATH": str(REPO)} | environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def test_a_second_signal_while_stopping_ends_the_process_at_once(tmp_path: Path) -> None:
    """The first SIGTERM starts the clean-up, which here never returns (as rclpy's
    destroy_when_not_in_use can); the second, sent once the node has said STOPPING=1, ends
    the process with 128 + SIGTERM, not at the clean-up's bound with the run's status 0.
    """
    (tmp_path / "hang_at_exit").touch()
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as listening:
        listening.bind(str(tmp_path / "notify"))
        listening.settimeout(60.0)
        node = hanging_node(tmp_path, NOTIFY_SOCKET=str(tmp_path / "notify"))
        try:
            assert listening.recv(256) == b"READY=1"
            node.send_signal(signal.SIGTERM)
            assert listening.recv(256) == b"STOPPING=1"
            node.send_signal(signal.SIGTERM)
            output, _ = node.communicate(timeout=60)
        finally:
            if node.poll() is None:
                node.kill()
                node.communicate(timeout=10)
    assert node.returncode == 128 + signal.SIGTERM, output
    assert "did not finish" not in output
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
            *supervisor_arguments("viewer"),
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


def test_a_clean_up_that_never_returns_still_ends_the_process_with_its_status(
    tmp_path: Path,
) -> None:
    (tmp_path / "hang_at_exit").touch()  # its destroy_node will never return
    node = hanging_node(tmp_path)
    try:
        wait_for_handler(node, signal.SIGTERM)
        node.send_signal(signal.SIGTERM)
        output, _ = node.communicate(timeout=60)
    finally:
        if node.poll() is None:
            node.kill()
            node.communicate(timeout=10)
    assert node.returncode == 0, output
    assert f"hanging: its clean-up did not finish within {CLEANUP_S:g} s; exiting" in output
