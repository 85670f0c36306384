"""review on a recording of the monitor (feed steps, a 1 s acquisition dropout, a lump): the
report names the span, every topic with its gaps, the recorded settings and the incident,
cross-checked against the force stream; its JSON follows msg_schemas/review.schema.json.
"""

from __future__ import annotations

import datetime
import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from mcap_files import counts, read_with_rosbags
from scenario_files import (
    DROPOUT_S,
    DROPOUT_START_S,
    STEPS_LUMP_S,
    STEPS_LUMP_START_S,
)

from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.tools.review import main as review

pytestmark = pytest.mark.ros

SCHEMA = Path(__file__).parents[2] / "msg_schemas" / "review.schema.json"


@pytest.fixture(scope="module")
def report(
    feed_steps_recording: list[Path], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Any]:
    path = tmp_path_factory.mktemp("review") / "report.json"
    assert review([*map(str, feed_steps_recording), "--json", str(path)]) == 0
    loaded = json.loads(path.read_text(encoding="utf-8"))
    assert isinstance(loaded, dict)
    return loaded


def epoch_s(iso: str) -> float:
    return datetime.datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()


def seconds(report: dict[str, Any], iso: str) -> float:
    """An ISO time of the report as seconds from the recording's start."""
    return epoch_s(iso) - epoch_s(report["start"])


def test_the_json_report_follows_its_schema(report: dict[str, Any]) -> None:
    jsonschema.validate(report, json.loads(SCHEMA.read_text(encoding="utf-8")))


def test_every_topic_is_counted_as_rosbags_counts_it(
    report: dict[str, Any], feed_steps_recording: list[Path]
) -> None:
    assert {t["name"]: t["count"] for t in report["topics"]} == counts(
        read_with_rosbags(feed_steps_recording)
    )
    types = {t["name"]: t["type"] for t in report["topics"]}
    assert types["/belt/lateral_force"] == "geometry_msgs/msg/WrenchStamped"
    assert types["/supervisor/overload"] == "diagnostic_msgs/msg/DiagnosticStatus"


def test_the_acquisition_dropout_shows_as_a_gap_of_the_force_stream(
    report: dict[str, Any],
) -> None:
    (force,) = [t for t in report["topics"] if t["name"] == "/belt/lateral_force"]
    long_gaps = [g for g in force["gaps"] if g["length_s"] > DROPOUT_S / 2]
    (gap,) = long_gaps
    assert gap["length_s"] == pytest.approx(DROPOUT_S, abs=0.15)
    assert seconds(report, gap["start"]) == pytest.approx(DROPOUT_START_S, abs=0.3)
    (feed,) = [t for t in report["topics"] if t["name"] == "/feed/particle_size"]
    assert all(g["length_s"] < DROPOUT_S / 2 for g in feed["gaps"])  # the feed went on


def test_the_recorded_settings_are_reported(report: dict[str, Any]) -> None:
    settings = report["settings"]
    assert settings["software"]["package"] == "pipe_conveyor_monitor"
    assert settings["conveyor"]["namespace"] == "/"
    assert settings["parameters /supervisor"]["prediction_tolerance"] == "0.2"
    shipped = str(ModelParameters().fractal_dimension)
    assert settings["parameters /lateral_force_model"]["fractal_dimension"] == shipped
    assert settings["parameters /strain_sensor"]["cutoff_frequency"] == "20.0"


def test_the_lump_is_the_one_incident_and_the_force_stream_confirms_its_peak(
    report: dict[str, Any],
) -> None:
    (incident,) = report["incidents"]
    assert (incident["rule"], incident["subject"], incident["state"]) == (
        "exceeds_prediction",
        "gauge_0",
        "cleared",
    )
    start = incident["start_s"] - epoch_s(report["start"])
    assert start == pytest.approx(STEPS_LUMP_START_S, abs=0.2)
    assert incident["end_s"] - incident["start_s"] == pytest.approx(STEPS_LUMP_S, abs=0.2)
    assert incident["agrees"] is True  # the force at the peak ratio is a measured one
    assert incident["stream_peak_n"] >= incident["measured_force_n"] > 40.0
    assert incident["start_s"] <= incident["peak_time_s"] <= incident["end_s"]
    assert incident["particle_size_at_peak_m"] == pytest.approx(0.03)
    assert 0.0 < incident["fill_ratio_at_peak"] < 0.75
    assert incident["saturated"] is False


def test_the_text_report_says_the_same(
    feed_steps_recording: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert review(list(map(str, feed_steps_recording))) == 0
    text = capsys.readouterr().out
    assert "incidents (1):" in text
    assert "cleared  exceeds_prediction on gauge_0: measured" in text
    assert "(agrees with the event)" in text
    assert "particle size 30 mm" in text
    assert "parameters /supervisor: absolute_limit=150.0" in text


def test_a_window_holds_only_what_lies_in_it(
    feed_steps_recording: list[Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "early.json"
    assert review([*map(str, feed_steps_recording), "--end", "10", "--json", str(path)]) == 0
    early = json.loads(path.read_text(encoding="utf-8"))
    assert early["incidents"] == []
    assert early["duration_s"] == pytest.approx(10.0, abs=0.1)
