"""Test session set-up: DDS confined to loopback in a domain of this run, before any rclpy
initialisation; and the ``ros`` fixture (context, executor, nodes, clean shutdown).
"""

from __future__ import annotations

import fcntl
import os
import shutil
import sys

from ros_domain import pin_worker_to_its_cores, worker_domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ["ROS_DOMAIN_ID"] = str(worker_domain())
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the ROS packages

from collections.abc import Iterator
from pathlib import Path

import pytest
import rerun_cli
from ros_harness import RosHarness
from scenario_files import FEED_STEPS_SCENARIO

from pipe_conveyor_monitor.tools.monitor import main as monitor

pin_worker_to_its_cores()  # before any test starts a thread or a program

TIERS = ("unit", "ros", "process")
SLOW_TIMEOUT_S = 900
"""A slow test's own bound (the default, 120 s, is for the others)."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test is of exactly one tier; a slow one gets the slow bound.

    Under pytest-xdist (``--dist loadgroup``) the tests run in two lines, one worker each:
    the timed line (nodes at the plant's rates, in this process or as commands) and the CPU
    line (the unit tier, and the slow tests that only compute: LAMMPS, colcon, the
    benchmarks' smoke). Each worker keeps to its own share of the cores
    (:func:`pin_worker_to_its_cores`): side by side with LAMMPS on both cores of a
    two-core machine, a timed test starves (its best-effort forces dropped, its inputs
    gone stale), so no two timed tests ever run at once, nor share a core with the others.
    """
    wrong = [
        item.nodeid
        for item in items
        if sum(item.get_closest_marker(tier) is not None for tier in TIERS) != 1
    ]
    if wrong:
        raise pytest.UsageError(f"tests not of exactly one tier {TIERS}: {wrong}")
    for item in items:
        slow = item.get_closest_marker("slow") is not None
        if slow:
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT_S))
        line = "cpu" if slow or item.get_closest_marker("unit") is not None else "timed"
        item.add_marker(pytest.mark.xdist_group(line))


@pytest.fixture(autouse=True)
def in_a_directory_of_its_own(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test runs in its own directory: what nodes keep relative to it by default
    (recordings, the tare's state) stays apart and never reaches the checkout.
    """
    monkeypatch.chdir(tmp_path)


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """A fresh rclpy context with its own executor (the EventsExecutor, as every process of
    the suite spins); everything is shut down afterwards.
    """
    with RosHarness() as harness:
        yield harness


def _viewers() -> set[int]:
    """Process ids of this environment's rerun viewer binary started from this session (or
    this pytest-xdist worker: a viewer inherits its environment, so a worker never counts
    another's).
    """
    binary = str(Path(rerun_cli.__file__).parent / "rerun")
    worker = os.environ.get("PYTEST_XDIST_WORKER", "").encode()
    found = set()
    for process in Path("/proc").glob("[0-9]*"):
        try:
            arguments = (process / "cmdline").read_bytes().split(b"\0")
            environment = (process / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if arguments[0].decode(errors="replace") != binary:
            continue
        if not worker or b"PYTEST_XDIST_WORKER=" + worker in environment:
            found.add(int(process.name))
    return found


@pytest.fixture(scope="session", autouse=True)
def no_viewer_outlives_the_tests() -> Iterator[None]:
    """Every rerun viewer a test started has ended when the session does."""
    before = _viewers()
    yield
    left = _viewers() - before
    assert not left, f"rerun viewers left running: pids {sorted(left)}"


@pytest.fixture(scope="session")
def feed_steps_recording(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The MCAP files the monitor records on config/scenarios/feed_steps.yaml (34 s), once
    for the whole run: the first pytest-xdist worker to need them records them in the run's
    shared directory, under a lock the others wait on.
    """
    shared = tmp_path_factory.getbasetemp()
    if "PYTEST_XDIST_WORKER" in os.environ:
        shared = shared.parent
    output = shared / "feed_steps"
    with (shared / "feed_steps.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (output / "done").exists():
            shutil.rmtree(output, ignore_errors=True)  # a worker that failed midway
            arguments = ["--scenario", str(FEED_STEPS_SCENARIO), "--output", str(output)]
            assert monitor(arguments) == 0
            (output / "done").touch()
    files = sorted(output.glob("*.mcap"))
    assert files
    return files
