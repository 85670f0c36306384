"""Test session set-up: DDS confined to loopback in a domain of this run, before any rclpy
initialisation; and the ``ros`` and ``suite_ros`` fixtures (context, executor, nodes, clean
shutdown).
"""

from __future__ import annotations

import os
import sys

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the ROS packages

from collections.abc import Iterator
from pathlib import Path

import pytest
import rerun_cli
from ros_harness import RosHarness
from scenario_files import FEED_STEPS_SCENARIO

from pipe_conveyor_monitor.nodes.executors import MonitorExecutor
from pipe_conveyor_monitor.tools.monitor import main as monitor


@pytest.fixture(autouse=True)
def in_a_directory_of_its_own(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test runs in its own directory: what nodes keep relative to it by default
    (recordings, the tare's state) stays apart and never reaches the checkout.
    """
    monkeypatch.chdir(tmp_path)


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """A fresh rclpy context with its own executor; everything is shut down afterwards."""
    with RosHarness() as harness:
        yield harness


@pytest.fixture
def suite_ros() -> Iterator[RosHarness]:
    """As ``ros``, on the monitor's executor: for the whole suite in this process."""
    with RosHarness(executor=MonitorExecutor) as harness:
        yield harness


def _viewers() -> set[int]:
    """Process ids of this environment's rerun viewer binary."""
    binary = str(Path(rerun_cli.__file__).parent / "rerun")
    found = set()
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            arguments = cmdline.read_bytes().split(b"\0")
        except OSError:
            continue
        if arguments and arguments[0].decode(errors="replace") == binary:
            found.add(int(cmdline.parent.name))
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
    """The MCAP files the monitor records on config/scenarios/feed_steps.yaml (34 s, once)."""
    directory = tmp_path_factory.mktemp("feed_steps")
    output = directory / "out"
    assert monitor(["--scenario", str(FEED_STEPS_SCENARIO), "--output", str(output)]) == 0
    files = sorted(output.glob("*.mcap"))
    assert files
    return files
