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
from mcap.reader import make_reader
from processes import start, wait_for_handler
from scenario_files import lump_scenario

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
        time.sleep(1.0)
        process.send_signal(signal.SIGTERM)
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        raise
    assert process.returncode in (0, 128 + signal.SIGTERM), output
    assert "Traceback" not in output
