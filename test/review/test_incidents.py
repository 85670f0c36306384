"""A recording's incidents come from the supervisor's typed incident records, and from the
overload events where no record says as much: whichever account knows more of an incident
wins, a record that cannot be read is counted and named, and none is made up.
"""

from __future__ import annotations

import json

import pytest

from pipe_conveyor_monitor.detection.overload import (
    DetectionLimits,
    OverloadDetector,
    Transition,
)
from pipe_conveyor_monitor.detection.overload_report import incident_record, transition_report
from pipe_conveyor_monitor.review.incidents import (
    INCIDENTS_RECORD,
    EventIncidents,
    incidents_from_events,
    incidents_from_records,
    merged,
    settled,
)

pytestmark = pytest.mark.unit

T0 = 1_797_000_000.0
LIMITS = DetectionLimits(absolute_limit=150.0, debounce=0.5)


def event(transition: Transition) -> dict[str, str]:
    """The overload event of ``transition`` as review decodes it from its DiagnosticStatus."""
    report = transition_report(transition).report
    return report.values | {"message": report.message, "level": str(report.level.value)}


def lump_then_restart() -> tuple[OverloadDetector, list[Transition]]:
    """An overload that clears, one that opens, and the clock going back, which ends it."""
    detector = OverloadDetector(LIMITS, start_time=T0)
    detector.predict(50.0, arrival=T0)
    transitions: list[Transition] = []
    forces = [20.0, 300.0, 320.0, 20.0, 20.0, 400.0]
    for k, force in enumerate(forces):
        t = T0 + 0.1 * (k + 1)
        transitions += detector.measure("gauge_0", force, stamp=t, arrival=t).transitions
    transitions += detector.tick(T0 - 3600.0).transitions
    return detector, transitions


def records(detector: OverloadDetector) -> dict[str, dict[str, str]]:
    """The metadata a finished file of ``detector``'s supervisor holds."""
    rows = [json.dumps(incident_record(i)) for i in detector.incidents]
    return {INCIDENTS_RECORD: {f"{k:04d}": row for k, row in enumerate(rows)}}


def test_records_and_events_of_one_run_tell_the_same_incidents() -> None:
    detector, transitions = lump_then_restart()
    from_records = incidents_from_records([records(detector)])
    from_events = incidents_from_events(event(t) for t in transitions)
    assert from_records.unreadable == 0
    told = [
        (i.rule, i.subject, i.start_s, i.end_s, i.state, i.peak, i.description)
        for i in from_records.incidents
    ]
    assert told == [
        (i.rule, i.subject, i.start_s, i.end_s, i.state, i.peak, i.description) for i in from_events
    ]
    assert [i.state for i in from_records.incidents] == ["cleared", "ended"]
    assert {i.source for i in merged(from_records.incidents, from_events)} == {"record"}


def test_incidents_whose_events_are_gone_are_reported_from_the_record() -> None:
    detector, _ = lump_then_restart()
    (cleared, ended) = merged(incidents_from_records([records(detector)]).incidents, [])
    assert (cleared.peak, cleared.measured_force_n, cleared.source) == (320.0, 320.0, "record")
    assert ended.state == "ended"
    assert cleared.description == detector.incidents[0].describe()


def test_a_record_taken_while_open_gives_way_to_the_events_that_saw_it_close() -> None:
    detector = OverloadDetector(LIMITS, start_time=T0)
    opening = detector.measure("gauge_0", 300.0, stamp=T0 + 0.1, arrival=T0 + 0.1).transitions
    written_at_split = records(detector)  # the file split while the overload was open
    closing = detector.measure("gauge_0", 20.0, stamp=T0 + 0.2, arrival=T0 + 0.2).transitions
    (incident,) = merged(
        incidents_from_records([written_at_split]).incidents,
        incidents_from_events(event(t) for t in opening + closing),
    )
    assert (incident.state, incident.end_s, incident.source) == ("cleared", T0 + 0.2, "events")


def test_a_later_files_record_replaces_an_earlier_ones_account() -> None:
    detector = OverloadDetector(LIMITS, start_time=T0)
    detector.measure("gauge_0", 300.0, stamp=T0 + 0.1, arrival=T0 + 0.1)
    first = records(detector)
    detector.measure("gauge_0", 20.0, stamp=T0 + 0.2, arrival=T0 + 0.2)
    (incident,) = incidents_from_records([first, records(detector)]).incidents
    assert incident.state == "cleared"


def test_an_older_record_that_does_not_say_how_it_closed_is_closed_unless_the_events_say() -> None:
    detector, transitions = lump_then_restart()
    older = {
        INCIDENTS_RECORD: {
            key: json.dumps(
                {k: v for k, v in json.loads(row).items() if k not in ("state", "cause")}
            )
            for key, row in records(detector)[INCIDENTS_RECORD].items()
        }
    }
    alone = incidents_from_records([older]).incidents
    assert [i.state for i in alone] == ["closed", "closed"]
    told = merged(alone, incidents_from_events(event(t) for t in transitions))
    assert [(i.state, i.source) for i in told] == [("cleared", "events"), ("ended", "events")]


@pytest.mark.parametrize(
    ("row", "reason"),
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "a JSON list, not an object"),
        ('{"rule": "overheat"}', "no level"),
        ("PEAK_NAN", "peak is nan"),
        ("PEAK_TEXT", "peak is '432.5'"),
        ("OPEN_WITH_END", "state open with end_s"),
    ],
)
def test_a_record_that_is_not_one_is_counted_and_named_and_the_others_are_read(
    row: str, reason: str
) -> None:
    detector, _ = lump_then_restart()
    good = incident_record(detector.incidents[0])
    bad = {
        "PEAK_NAN": json.dumps(good | {"peak": float("nan")}),
        "PEAK_TEXT": json.dumps(good | {"peak": "432.5"}),
        "OPEN_WITH_END": json.dumps(good | {"state": "open"}),
    }.get(row, row)
    read = incidents_from_records(
        [
            {
                INCIDENTS_RECORD: {
                    "0000": bad,
                    "0001": json.dumps(incident_record(detector.incidents[1])),
                }
            }
        ]
    )
    assert read.unreadable == 1
    assert read.first_reason.startswith(f"incidents[0000]: {reason}")
    assert [i.start_s for i in read.incidents] == [detector.incidents[1].start]


def test_the_events_of_incidents_the_records_settle_are_not_kept() -> None:
    detector, transitions = lump_then_restart()
    from_records = incidents_from_records([records(detector)]).incidents
    told = EventIncidents(settled(from_records))
    for t in transitions:
        told.take(event(t))
    assert told.incidents() == []  # both closed in the records: the events add nothing
    assert merged(from_records, told.incidents()) == merged(
        from_records, incidents_from_events(event(t) for t in transitions)
    )
