"""What-if detection on a recording: with the recorded settings it raises exactly the
recorded incidents; a looser setting raises fewer, a tighter one more; a setting it does
not know is one clear line.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap_files import small_recording

from pipe_conveyor_monitor.detection.overload import Incident
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.prediction_interval import FitUncertainty
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.redetect import detection_settings, redetect
from pipe_conveyor_monitor.review.report import review
from pipe_conveyor_monitor.review.streams import samples
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics
from pipe_conveyor_monitor.tools.review import main as review_main

pytestmark = pytest.mark.ros


def redetected(files: list[Path], **overrides: str) -> tuple[list[Incident], Recordings]:
    recordings = Recordings(files)
    report = review(recordings)
    supervisor = report.settings["parameters /supervisor"]
    settings = detection_settings(supervisor, overrides)
    found = redetect(samples(recordings, SuiteTopics("")), settings, ("gauge_0",))
    return found, recordings


def test_the_recorded_settings_raise_exactly_the_recorded_incidents(
    feed_steps_recording: list[Path],
) -> None:
    found, recordings = redetected(feed_steps_recording)
    recorded = review(recordings).incidents
    assert [(i.rule.value, i.subject) for i in found] == [(r.rule, r.subject) for r in recorded]
    for again, raised in zip(found, recorded, strict=True):
        # the stamps of the same measurements, to the precision of the event (1 us, 6 digits)
        assert again.start == pytest.approx(raised.start_s, abs=1e-6)
        assert again.end == pytest.approx(raised.end_s, abs=1e-6)
        assert f"{again.peak:.6g}" == f"{raised.peak:.6g}"
        assert f"{again.measured:.6g}" == f"{raised.measured_force_n:.6g}"


def test_a_looser_tolerance_raises_fewer_and_a_tighter_limit_more(
    feed_steps_recording: list[Path],
) -> None:
    recorded, _ = redetected(feed_steps_recording)
    looser, _ = redetected(feed_steps_recording, prediction_tolerance="4.5")  # lump: 4.2 x
    tighter, _ = redetected(feed_steps_recording, absolute_limit="17.0")  # 50 mm: 18.6 N
    assert len(looser) < len(recorded) == 1
    assert len(tighter) > len(recorded)
    assert {i.rule.value for i in tighter} == {"exceeds_prediction", "absolute_limit"}


def test_the_command_lists_each_incident_beside_the_recorded_ones(
    feed_steps_recording: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    files = list(map(str, feed_steps_recording))
    assert review_main([*files, "--redetect"]) == 0
    out = capsys.readouterr().out
    assert "redetected with the recorded settings: 1 incidents (1 recorded)" in out
    assert "as recorded  exceeds_prediction on gauge_0" in out
    assert review_main([*files, "--redetect", "--set", "prediction_tolerance=4.5"]) == 0
    out = capsys.readouterr().out
    assert (
        "redetected with the recorded settings and prediction_tolerance=4.5: "
        "0 incidents (1 recorded)"
    ) in out
    assert "GONE         exceeds_prediction on gauge_0" in out


def test_auto_raises_the_recorded_lump_from_the_recorded_intervals(
    feed_steps_recording: list[Path],
) -> None:
    recorded, _ = redetected(feed_steps_recording)
    automatic, _ = redetected(feed_steps_recording, prediction_tolerance="auto")
    assert [(i.rule, i.subject) for i in automatic] == [(i.rule, i.subject) for i in recorded]
    (lump,) = automatic
    assert lump.start == pytest.approx(recorded[0].start, abs=0.05)
    # the lump at 30 mm: its limit 1 + a measurement's interval the model published there
    interval = FitUncertainty().measurement_half_width(0.03, ModelParameters().inner_diameter)
    assert lump.limit == pytest.approx(1.0 + float(interval), rel=1e-9)
    assert lump.limit < recorded[0].limit == 1.2
    floor, _ = redetected(  # a floor above the lump's 4.2 x: none
        feed_steps_recording, prediction_tolerance="auto", prediction_tolerance_floor="4.5"
    )
    assert floor == []


@pytest.mark.parametrize(
    ("setting", "said"),
    [
        ("lump_force=3", "--set lump_force: not a detection setting; one of"),
        ("debounce=soon", "--set debounce='soon': not a number"),
        ("prediction_tolerance=soon", "--set prediction_tolerance='soon': not a number or auto"),
        ("debounce", "--set 'debounce': expected NAME=VALUE"),
    ],
)
def test_a_setting_it_cannot_use_is_one_line_and_exit_2(
    feed_steps_recording: list[Path],
    capsys: pytest.CaptureFixture[str],
    setting: str,
    said: str,
) -> None:
    files = list(map(str, feed_steps_recording))
    assert review_main([*files, "--redetect", "--set", setting]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("review: error: ")
    assert said in line


def test_a_bad_setting_is_refused_before_any_report_is_printed(
    feed_steps_recording: list[Path], capsys: pytest.CaptureFixture[str]
) -> None:
    files = list(map(str, feed_steps_recording))
    assert review_main([*files, "--redetect", "--set", "absolute_limit=lots"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.strip() == ("review: error: --set absolute_limit='lots': not a number")


def test_an_unfinished_file_shows_the_settings_written_at_its_start_and_redetects_with_them(
    feed_steps_recording: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A power cut: no summary, so no metadata index; a linear read finds the records."""
    (recording,) = feed_steps_recording
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 9 // 10])
    assert review_main([str(cut), "--redetect"]) == 0
    out = capsys.readouterr().out
    assert "cut.mcap: " in out
    assert "unfinished" in out
    assert "  parameters /supervisor: absolute_limit=150.0, " in out
    assert "redetected with the recorded settings: 1 incidents (1 recorded)" in out
    assert "GONE" not in out


def test_without_recorded_settings_redetection_refuses_unless_told_the_gauges(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = small_recording(tmp_path / "bare.mcap")
    assert review_main([str(path), "--redetect"]) == 2
    err = capsys.readouterr().err
    assert "no settings of /supervisor recorded; --redetect runs on the defaults only when" in err
    assert review_main([str(path), "--redetect", "--set", "gauges=gauge_0"]) == 0
    assert "redetected with the default settings and gauges=gauge_0: " in capsys.readouterr().out
