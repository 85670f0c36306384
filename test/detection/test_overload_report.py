"""What the supervisor announces for a transition, and its overload status, as text."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.overload import (
    DetectionLimits,
    Incident,
    Rule,
    Transition,
)
from pipe_conveyor_monitor.detection.overload_report import overload_report, transition_report

pytestmark = pytest.mark.unit

LUMP = Incident(
    rule=Rule.EXCEEDS_PREDICTION,
    subject="gauge_0",
    start=12.0,
    limit=1.2,
    peak=1.5,
    measured=75.0,
    predicted=50.0,
)


def test_an_opened_incident_is_announced_at_its_rules_level_with_the_peak_values() -> None:
    announced = transition_report(Transition(12.5, LUMP, opened=True))
    assert announced.part == "exceeds_prediction on gauge_0"
    assert (announced.opened, announced.rule_level, announced.report.level) == (
        True,
        Level.WARN,
        Level.WARN,
    )
    assert announced.report.message == (
        "opened: exceeds_prediction on gauge_0: measured 75.0 N is 1.50 x the predicted "
        "50.0 N (limit 1.20 x)"
    )
    assert announced.report.values == {
        "rule": "exceeds_prediction",
        "subject": "gauge_0",
        "state": "opened",
        "time_s": "12.500000",
        "start_s": "12.000000",
        "end_s": "",
        "peak": "1.5",
        "limit": "1.2",
        "measured_force_n": "75",
        "predicted_force_n": "50",
        "saturated": "false",
        "ratio": "1.5",
    }


def test_a_cleared_incident_is_ok_and_says_how_long_it_lasted() -> None:
    cleared = Incident(
        rule=Rule.ABSOLUTE_LIMIT, subject="gauge_1", start=3.0, limit=150.0, peak=180.0, end=3.25
    )
    announced = transition_report(Transition(3.25, cleared, opened=False))
    assert (announced.report.level, announced.rule_level) == (Level.OK, Level.ERROR)
    assert announced.report.message == (
        "cleared after 0.25 s (peak: absolute_limit on gauge_1: measured 180.0 N above the "
        "limit 150 N)"
    )
    assert announced.report.values["state"] == "cleared"
    assert announced.report.values["end_s"] == "3.250000"
    assert "ratio" not in announced.report.values  # no prediction to compare with


def test_the_overload_status_has_the_level_given_and_every_open_incident_in_words() -> None:
    stale = Incident(rule=Rule.STALE_PREDICTION, subject="prediction", start=1.0, limit=2, peak=3)
    report = overload_report(
        [LUMP, stale],
        level=Level.WARN,
        incident_count=5,
        limits=DetectionLimits(),
        predicted=50.0,
        measured={"gauge_0": 75.0, "gauge_1": 40.25},
        tolerance=0.2,
        interval=None,
    )
    assert report.level is Level.WARN
    assert report.message == f"{LUMP.describe()}; {stale.describe()}"
    assert report.values["stale"] == "prediction"
    assert report.values["open_incidents"] == "2"
    assert report.values["incidents"] == "5"
    assert report.values["measured_force_n.gauge_1"] == "40.25"
    assert (report.values["level.gauge_0"], report.values["level.gauge_1"]) == (
        LUMP.level.name,
        "OK",
    )
    quiet = overload_report(
        [],
        level=Level.OK,
        incident_count=0,
        limits=DetectionLimits(),
        predicted=None,
        measured={},
        tolerance=0.2,
        interval=None,
    )
    assert (quiet.level, quiet.message, quiet.values["predicted_force_n"]) == (
        Level.OK,
        "no overload",
        "none",
    )


@pytest.mark.parametrize(
    ("setting", "tolerance", "interval", "shown"),
    [
        (0.2, 0.2, None, "0.2"),
        (0.2, 0.2, 0.09, "0.2"),
        ("auto", 0.05, None, "auto: 0.05 (the floor: no interval heard)"),
        ("auto", 0.05, 0.0315, "auto: 0.05 (the floor, above the interval 0.0315)"),
        ("auto", 0.0921, 0.0921, "auto: 0.0921 (a measurement's 95 % interval)"),
    ],
)
def test_the_status_says_which_tolerance_the_relative_rule_takes_and_whence(
    setting: float | str, tolerance: float, interval: float | None, shown: str
) -> None:
    report = overload_report(
        [],
        level=Level.OK,
        incident_count=0,
        limits=DetectionLimits(prediction_tolerance=setting),
        predicted=50.0,
        measured={},
        tolerance=tolerance,
        interval=interval,
    )
    assert report.values["prediction_tolerance"] == shown
