"""The monitor executable (what `make run` runs) on a short scenario, in this process."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pipe_conveyor_monitor.tools.monitor import DEFAULT_SCENARIO, main


def test_it_runs_the_scenario_and_prints_the_incident_with_its_recordings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = tmp_path / "short.yaml"
    scenario.write_text(
        yaml.safe_dump(
            {
                "duration": 4.0,
                "feed": [{"time": 0.0, "particle_size": 0.03, "mass_flow": 83.3}],
                "events": [{"kind": "lump", "start": 1.5, "duration": 1.5, "force": 40.0}],
            }
        ),
        encoding="utf-8",
    )
    output = tmp_path / "out"
    assert main(["--scenario", str(scenario), "--output", str(output)]) == 0
    printed = capsys.readouterr().out
    assert "incidents (1), times from the start:" in printed
    assert "WARN   exceeds_prediction on gauge_0: measured" in printed
    (recording,) = output.glob("*.mcap")
    assert f"recorded: {recording}, {output / 'monitor.rrd'}" in printed
    assert (output / "monitor.rrd").is_file()


def test_the_default_scenario_ships_with_the_package() -> None:
    assert DEFAULT_SCENARIO.is_file()


def test_a_bad_scenario_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--scenario", str(tmp_path / "missing.yaml")])
    assert exit_info.value.code == 1
    assert capsys.readouterr().err.startswith("monitor: error: ")
