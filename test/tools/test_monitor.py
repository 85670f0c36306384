"""The monitor executable (what `make run` runs) on a short scenario, in this process."""

from __future__ import annotations

import itertools
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from malformed_messages import MALFORMED_TOPICS, send_malformed
from mcap_files import counts, read_with_rosbags
from ros_harness import RosHarness
from scenario_files import lump_scenario
from tdms_files import write_recording
from waiting import wait_until

from pipe_conveyor_monitor.core.exit_status import FAILED
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.tools import monitor
from pipe_conveyor_monitor.tools.monitor import DEFAULT_SCENARIO, main

pytestmark = pytest.mark.process


def start_monitor(*arguments: str | Path) -> subprocess.Popen[str]:
    """The monitor command with ``arguments``, its output piped as text."""
    return subprocess.Popen(
        [str(Path(sys.prefix) / "bin" / "monitor"), *map(str, arguments)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def test_it_runs_the_scenario_and_prints_the_incident_with_its_recordings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = lump_scenario(
        tmp_path / "short.yaml", duration=4.0, lump_start=1.5, lump_duration=1.5
    )
    output = tmp_path / "out"
    assert main(["--scenario", str(scenario), "--output", str(output)]) == 0
    printed = capsys.readouterr().out
    assert "incidents (1), times from the start:" in printed, printed
    assert "WARN   exceeds_prediction on gauge_0: measured" in printed
    (recording,) = output.glob("*.mcap")
    (viewer,) = output.glob("monitor_*.rrd")
    assert f"recorded: {recording}, {viewer}" in printed
    assert "lost before the supervisor took them: none" in printed


def test_a_second_run_into_the_same_directory_keeps_the_first_runs_rrd(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = lump_scenario(tmp_path / "s.yaml", duration=1.0, lump_start=0.2, lump_duration=0.3)
    output = tmp_path / "out"
    for _ in range(2):
        assert main(["--scenario", str(scenario), "--output", str(output)]) == 0
    capsys.readouterr()
    assert len(list(output.glob("monitor_*.rrd"))) == 2
    assert len(list(output.glob("*.mcap"))) == 2


def demo_beside(ros: RosHarness, tmp_path: Path, namespace: str, *, late: bool) -> str:
    """The demo's output, and its status 2, beside a supervisor (a node of that name) in
    ``namespace`` of this domain, there before the demo starts or only once it runs.
    """
    if not late:
        ros.node("supervisor", namespace=namespace)
    demo = start_monitor("--output", tmp_path / "out")  # the default scenario: 40 s
    assert demo.stdout is not None
    before = []
    if late:
        for line in demo.stdout:
            before.append(line)
            if line.startswith("monitor: ") and "recording to" in line:  # it runs
                break
        ros.node("supervisor", namespace=namespace)
    ros.spin_until(lambda: demo.poll() is not None, awaiting="the demo to stop", timeout_s=20.0)
    printed = "".join(before) + demo.communicate(timeout=10)[0]
    assert demo.returncode == 2, printed
    return printed


def test_beside_another_supervisor_in_its_domain_the_demo_refuses_to_run(
    ros: RosHarness, tmp_path: Path
) -> None:
    printed = demo_beside(ros, tmp_path, "/plant", late=False)
    assert "monitor: error: another supervisor runs in ROS domain" in printed
    assert "(/plant/supervisor)" in printed


def test_a_supervisor_that_joins_the_domain_later_stops_the_demo(
    ros: RosHarness, tmp_path: Path
) -> None:
    printed = demo_beside(ros, tmp_path, "/late", late=True)
    assert "incidents (" in printed  # what it detected until then
    assert "monitor: error: another supervisor runs in ROS domain" in printed
    assert "(/late/supervisor)" in printed


def test_the_default_scenario_ships_with_the_package() -> None:
    assert DEFAULT_SCENARIO.is_file()


def test_a_bad_scenario_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--scenario", str(tmp_path / "missing.yaml")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("monitor: error: ")
    assert "missing.yaml" in line


def test_with_a_parameters_file_it_runs_the_suite_on_real_inputs_until_ctrl_c(
    tmp_path: Path,
) -> None:
    recording = write_recording(
        tmp_path / "plant.tdms", {"g0": np.full(60_000, -0.3)}, increment_s=0.001
    )
    params = tmp_path / "plant.yaml"
    params.write_text(
        yaml.safe_dump(
            {
                "/**/strain_sensor": {
                    "ros__parameters": {"source": "tdms", "tdms": {"path": str(recording)}}
                },
                "/**/supervisor": {"ros__parameters": {"hardware_id": "conveyor_9"}},
                "/**/plant_feed": {
                    "ros__parameters": {
                        "particle_size": {"source": "parameter", "value": 0.03},
                        "mass_flow": {"source": "parameter", "value": 83.3},
                    }
                },
            }
        ),
        encoding="utf-8",
    )
    output = tmp_path / "out"
    process = start_monitor("--params-file", params, "--output", output)
    try:
        wait_until(lambda: any(output.glob("*.mcap")), awaiting="the recording", timeout_s=30.0)
        (growing,) = output.glob("*.mcap")
        wait_until(lambda: growing.stat().st_size > 20_000, awaiting="measurements recorded")
        process.send_signal(signal.SIGINT)
        printed, _ = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=10)
    assert process.returncode == 0, printed
    assert "monitor: the plant's inputs" in printed
    assert "Traceback" not in printed
    (mcap,) = output.glob("*.mcap")  # finished, and named for the incidents it holds
    forces = [
        r.message.wrench.force.x
        for r in read_with_rosbags([mcap])
        if r.topic == "/belt/lateral_force"
    ]
    assert forces
    assert forces[-1] == pytest.approx(1.0e5 * 4 * 0.3e-3 / (2.0 * (1 - 0.6e-3)), rel=1e-6)
    # the file's plant_feed section started plant_feed: the model predicted from its feed
    recorded = counts(read_with_rosbags([mcap]))
    assert recorded["/feed/mass_flow"] > 0
    assert recorded["/model/lateral_force"] > 0


def short_scenario(tmp_path: Path) -> list[str]:
    scenario = lump_scenario(tmp_path / "s.yaml", duration=6.0, lump_start=1.0, lump_duration=1.0)
    return ["--scenario", str(scenario), "--output", str(tmp_path / "out")]


def test_a_callback_that_raises_ends_the_monitor_with_status_1_never_an_all_clear(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A fault injected into the supervisor's periodic tick: the spinning thread ends, and
    the monitor says so and exits 1 instead of printing a clean run at the scenario's end.
    """
    ticks = itertools.count()
    real_tick = SupervisorNode._tick

    def faulty_tick(node: SupervisorNode) -> None:
        if next(ticks) == 2:
            raise RuntimeError("injected fault")
        real_tick(node)

    monkeypatch.setattr(SupervisorNode, "_tick", faulty_tick)
    assert main(short_scenario(tmp_path)) == FAILED
    printed = capsys.readouterr()
    assert printed.err.strip().endswith(
        "monitor: error: the executor stopped: RuntimeError: injected fault; detection "
        "stopped there"
    )
    assert "incidents (" in printed.out  # what was detected until then


def test_a_callback_that_never_returns_ends_the_monitor_with_status_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The supervisor's tick hangs (here for 3 s, longer than the stall bound of 1 s): its
    callback group turns no more, and the monitor gives up on it.
    """
    ticks = itertools.count()
    real_tick = SupervisorNode._tick

    def hanging_tick(node: SupervisorNode) -> None:
        if next(ticks) == 2:
            threading.Event().wait(3.0)
        real_tick(node)

    monkeypatch.setattr(SupervisorNode, "_tick", hanging_tick)
    monkeypatch.setattr(monitor, "STALL_S", 1.0)
    assert main(short_scenario(tmp_path)) == FAILED
    assert "monitor: error: the executor has not turned for 1." in capsys.readouterr().err


def test_a_scenario_the_supervisor_never_judged_ends_with_status_1_never_an_all_clear(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The supervisor watches a gauge the rig does not have: no measured force is judged, and
    at the scenario's end (plus the stall bound, here 1 s) the monitor says so and exits 1
    instead of printing ``incidents (0)`` as if the rig had been watched.
    """
    params = tmp_path / "params.yaml"
    params.write_text(
        yaml.safe_dump({"supervisor": {"ros__parameters": {"gauges": ["gauge_7"]}}}),
        encoding="utf-8",
    )
    monkeypatch.setattr(monitor, "STALL_S", 1.0)
    scenario = lump_scenario(tmp_path / "s.yaml", duration=1.0, lump_start=0.2, lump_duration=0.5)
    arguments = ["--scenario", str(scenario), "--params-file", str(params)]
    assert main([*arguments, "--output", str(tmp_path / "out")]) == FAILED
    printed = capsys.readouterr()
    assert printed.err.strip().endswith(
        "monitor: error: the supervisor judged no measured force of the 1 s scenario within "
        "2 s; detection stopped there"
    )
    assert "incidents (" in printed.out  # what was detected until then, said to be partial


def test_malformed_bytes_during_a_run_leave_the_monitor_running_and_its_report_true(
    tmp_path: Path, ros: RosHarness
) -> None:
    """Another process sends bytes that are no message on every topic the suite decodes,
    before and during a lump: the monitor goes on, warns of the lump, exits 0; the recording
    holds the bytes as they came, and review reads it.
    """
    scenario = lump_scenario(tmp_path / "s.yaml", duration=8.0, lump_start=4.0, lump_duration=2.0)
    output = tmp_path / "out"
    process = start_monitor("--scenario", scenario, "--output", output)
    try:
        send_malformed(ros, MALFORMED_TOPICS, timeout_s=30.0, rounds=10)
        printed, _ = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate(timeout=10)
    assert process.returncode == 0, printed
    assert "Traceback" not in printed
    assert "incidents (1), times from the start:" in printed, printed
    assert "WARN   exceeds_prediction on gauge_0" in printed
    assert "refused /belt/lateral_force: " in printed  # the supervisor's account of the bytes
    files = sorted(output.glob("*.mcap"))
    reviewed = subprocess.run(
        [str(Path(sys.prefix) / "bin" / "review"), *map(str, files)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert reviewed.returncode == 0, reviewed.stderr
    assert "exceeds_prediction" in reviewed.stdout


def test_twenty_runs_in_one_process_refuse_no_stamp_of_the_rig(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The rig's stamps are in order, and so is what detection takes of them: each topic's
    messages reach it in their delivery order on the monitor's many threads (a stamp that
    really goes back is still refused: test/detection/test_input_screen.py).
    """
    scenario = lump_scenario(tmp_path / "s.yaml", duration=1.1, lump_start=0.3, lump_duration=0.7)
    for run in range(20):
        assert main(["--scenario", str(scenario), "--output", str(tmp_path / f"out_{run}")]) == 0
    printed = capfd.readouterr()
    log = printed.out + printed.err
    assert log.count("incidents (1), times from the start:") == 20
    assert "refused gauge_0" not in log
