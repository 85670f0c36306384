"""Which nodes of the suite still report: silent ones are missing, a clock jump is none."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.suite_liveness import MAX_WATCHED, SuiteLiveness

pytestmark = pytest.mark.unit


def test_an_expected_node_never_heard_is_missing_after_the_timeout() -> None:
    watch = SuiteLiveness(["strain_sensor"], timeout=5.0, start=100.0)
    assert watch.missing(104.0) == []
    assert watch.reports(104.0)["strain_sensor"].message == "not heard yet"
    assert watch.missing(105.5) == ["strain_sensor"]
    report = watch.reports(105.5)["strain_sensor"]
    assert report.level is Level.STALE
    assert report.message.startswith("never heard on /diagnostics in 5.5 s")


def test_a_node_heard_then_silent_is_missing_and_back_when_it_reports() -> None:
    watch = SuiteLiveness([], timeout=5.0, start=100.0)
    watch.heard("plant_feed", 101.0)
    assert watch.reports(105.0)["plant_feed"].level is Level.OK
    assert watch.missing(106.5) == ["plant_feed"]
    assert watch.reports(106.5)["plant_feed"].message.startswith("silent on /diagnostics for 5.5")
    watch.heard("plant_feed", 107.0)
    assert watch.missing(107.0) == []


def test_a_clock_jump_is_no_silence() -> None:
    """A replay starting hours later: every node counts as heard at the new time."""
    watch = SuiteLiveness(["supervisor_peer"], timeout=5.0, start=100.0)
    watch.heard("strain_sensor", 101.0)
    watch.restart(7300.0)
    assert watch.missing(7301.0) == []


def test_a_publisher_inventing_node_names_cannot_grow_the_table() -> None:
    watch = SuiteLiveness([], timeout=5.0, start=0.0)
    for k in range(10 * MAX_WATCHED):
        watch.heard(f"bogus_{k}", 1.0)
    assert len(watch.reports(1.0)) == MAX_WATCHED
