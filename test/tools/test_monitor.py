"""The monitor executable (what `make run` runs) on a short scenario, in this process."""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap_files import counts, read_with_rosbags
from scenario_files import lump_scenario
from tdms_files import write_recording
from waiting import wait_until

from pipe_conveyor_monitor.tools.monitor import DEFAULT_SCENARIO, main


def test_it_runs_the_scenario_and_prints_the_incident_with_its_recordings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = lump_scenario(
        tmp_path / "short.yaml", duration=4.0, lump_start=1.5, lump_duration=1.5
    )
    output = tmp_path / "out"
    assert main(["--scenario", str(scenario), "--output", str(output)]) == 0
    printed = capsys.readouterr().out
    assert "incidents (1), times from the start:" in printed
    assert "WARN   exceeds_prediction on gauge_0: measured" in printed
    (recording,) = output.glob("*.mcap")
    assert f"recorded: {recording}, {output / 'monitor.rrd'}" in printed
    assert (output / "monitor.rrd").is_file()
    assert "lost before the supervisor took them: none" in printed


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
    process = subprocess.Popen(
        [
            str(Path(sys.prefix) / "bin" / "monitor"),
            "--params-file",
            str(params),
            "--output",
            str(output),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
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
