"""calibrate --stations: a station's normal band learned from the supervisor's recordings
of the simulated station (on simulated time), its report (the fit per roller, the windows
used, the share held out), the parameters file it writes, which the supervisor starts with,
and one clear line (exit 2) for what it cannot use.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from ros_harness import RosHarness
from station_recordings import NAMESPACE, STATION_CONFIG, Feed, station_recording

from pipe_conveyor_monitor.core.config_files import flattened
from pipe_conveyor_monitor.core.settings import settings_from
from pipe_conveyor_monitor.detection.roller_band import RollerBand
from pipe_conveyor_monitor.detection.station_monitor import StationSettings
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.tools.calibrate import main

pytestmark = pytest.mark.ros

FEEDS = [(0.03, 50.0, 2.0), (0.03, 83.3, 2.0), (0.03, 110.0, 2.0), (0.03, 83.3, 1.6),
         (0.03, 83.3, 2.4), (0.03, 60.0, 1.8)]  # fmt: skip
"""Particle size (m), mass flow (kg/s), belt speed (m/s), 100 s each."""
FILL_RATIOS = [0.424, 0.707, 0.934, 0.884, 0.589, 0.566]
"""Their fill ratios on the study rig's tube."""
SECONDS = 600.0


def schedule(order: list[int]) -> list[Feed]:
    return [(100.0 * k, *FEEDS[j]) for k, j in enumerate(order)]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A learning and a held-out recording of normal running (other seed, other order)."""
    directory = tmp_path_factory.mktemp("station")
    learning = station_recording(
        directory / "learning.mcap", schedule([0, 1, 2, 3, 4, 5]), SECONDS, seed=1
    )
    held_out = station_recording(
        directory / "held_out.mcap", schedule([5, 3, 1, 4, 2, 0]), SECONDS, seed=2
    )
    return learning, held_out


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main([*argv, "--json"]) == 0
    report: dict[str, Any] = json.loads(capsys.readouterr().out)
    return report


def refusal(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert main(list(argv)) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.splitlines()
    assert line.startswith("calibrate: error: ")
    return line


def test_the_band_is_learned_per_roller_from_the_steady_windows_and_held_out(
    capsys: pytest.CaptureFixture[str], recordings: tuple[Path, Path]
) -> None:
    learning, held_out = recordings
    report = run_json(
        capsys, "--mcap", str(learning), "--stations", "--steady-for", "20",
        "--held-out", str(held_out),
    )  # fmt: skip
    assert report["station"] == "station_3"
    assert report["terms"] == ["constant", "fill_ratio", "belt_speed"]
    windows = report["windows"]
    assert [round(w["fill_ratio"], 3) for w in windows] == FILL_RATIOS
    # 100 s windows less the 1 s settling, the station's 2 s window and the 0.2 s margin
    assert all(192 <= w["samples"] <= 194 for w in windows)
    assert report["samples"] == sum(w["samples"] for w in windows)
    rollers = {r["gauge"]: r for r in report["rollers"]}
    assert len(rollers) == 6
    overlap = rollers["station_3_roller_1"]["coefficients"]
    centre = overlap["constant"] + 0.7 * overlap["fill_ratio"] + 2.0 * overlap["belt_speed"]
    assert centre == pytest.approx(1.05, abs=0.005)  # the overlap's 5 % on its roller
    for roller in rollers.values():
        assert roller["inside_learning"] >= 0.95  # the band holds its share, and more
        assert roller["inside_held_out"] >= 0.9  # 10 minutes: the hour's figure is the rig test's
    assert report["held_out_samples"] == sum(w["samples"] for w in windows)


def test_the_written_file_is_the_station_file_with_its_band_and_the_supervisor_starts_with_it(
    capsys: pytest.CaptureFixture[str],
    recordings: tuple[Path, Path],
    tmp_path: Path,
    ros: RosHarness,
) -> None:
    output = tmp_path / "station_with_band.yaml"
    report = run_json(
        capsys, "--mcap", str(recordings[0]), "--stations", "--steady-for", "20",
        "--params-file", str(STATION_CONFIG), "--output", str(output),
    )  # fmt: skip
    assert report["output"] == str(output)
    shipped = yaml.safe_load(STATION_CONFIG.read_text(encoding="utf-8"))
    written = yaml.safe_load(output.read_text(encoding="utf-8"))
    assert written["/**/strain_sensor"] == shipped["/**/strain_sensor"]  # every section kept
    parameters = flattened(written["/**/supervisor"]["ros__parameters"])
    band = RollerBand.from_settings(settings_from(StationSettings, parameters, "station.").band, 6)
    assert band is not None
    assert list(band.terms) == report["terms"]
    node = ros.add(
        SupervisorNode(
            context=ros.context,
            cli_args=[
                "--ros-args",
                "--params-file",
                str(output),
                "-p",
                "recording.enabled:=false",
            ],
        )
    )
    held = node.get_parameter("station.band.coefficients").value
    assert list(held) == pytest.approx(parameters["station.band.coefficients"])


def test_what_it_cannot_use_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str],
    recordings: tuple[Path, Path],
    feed_steps_recording: list[Path],
    tmp_path: Path,
) -> None:
    learning = str(recordings[0])
    assert "--held-out goes with --stations" in refusal(
        capsys, "--mcap", learning, "--held-out", learning
    )
    assert "--confidence must lie in [0.5, 1)" in refusal(
        capsys, "--mcap", learning, "--stations", "--confidence", "1.5"
    )
    bare = station_recording(
        tmp_path / "bare.mcap", schedule([0]), 30.0, seed=3, with_parameters=False
    )
    assert f"no parameters of {NAMESPACE}/supervisor in the recording" in refusal(
        capsys, "--mcap", str(bare), "--stations"
    )
    # the monitor's recording of the default suite: a supervisor with no station
    assert "the supervisor names no station (station.name)" in refusal(
        capsys, "--mcap", *map(str, feed_steps_recording), "--stations"
    )
    assert "no pattern in a steady window" in refusal(
        capsys, "--mcap", learning, "--stations", "--steady-for", "200"
    ) or "no steady window" in refusal(
        capsys, "--mcap", learning, "--stations", "--steady-for", "200"
    )
