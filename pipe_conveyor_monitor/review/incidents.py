"""A recording's incidents: from the incident records the supervisor writes into each file
it finishes (typed JSON in the ``incidents`` metadata record: every incident of its run so
far), and from the overload events on the topic where a file holds no record (a file cut
by a crash, one written before records were kept) or the events know more (an incident a
later, unfinished file saw close). Each incident is then cross-checked against the force
stream and the feed at its peak.

An incident is one (rule, subject, start); of two accounts of it the closed one wins, and
of two equally final ones the record (typed, the supervisor's own) wins over the event
(its values as text). A record written before records said how an incident closed gives
way to the events where they say it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Collection, Iterable, Mapping
from typing import Any

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.overload import FORCE_RULES, Rule
from pipe_conveyor_monitor.review.recordings import Recordings, UnreadableMessageError
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics

__all__ = [
    "INCIDENTS_RECORD",
    "EventIncidents",
    "RecordedIncident",
    "cross_check",
    "incidents_from_events",
    "incidents_from_records",
    "merged",
    "settled",
]

INCIDENTS_RECORD = "incidents"
"""The metadata record of a finished file that holds its run's incidents, one JSON each."""
FEED_LOOKBACK_S = 10.0
RECEIPT_SLACK_S = 0.05
"""The feed that raised an incident may be logged a little after its start (the recorder
stamps receipt on the same clock, a moment later)."""
STATES = ("open", "cleared", "ended")
CLOSED = "closed"
"""The state of a closed incident an older record gives without saying cleared or ended."""
SETTLED = 2
"""How much a cleared or ended account knows (open 0, an older record's closed 1): the most."""
RULES = frozenset(rule.value for rule in Rule)


@dataclasses.dataclass(slots=True)  # a year holds tens of thousands
class RecordedIncident:
    """An incident as the supervisor recorded it, with what the streams say about it."""

    rule: str
    subject: str
    level: int
    start_s: float
    end_s: float | None
    state: str
    """cleared, ended (detection closed it), or open (still open when the recording ends);
    closed: cleared or ended, an older record that does not say which."""
    peak: float
    limit: float
    measured_force_n: float | None
    predicted_force_n: float | None
    saturated: bool
    description: str
    source: str
    """Where the review found it: ``record`` (a finished file's incident record) or
    ``events`` (the overload events alone)."""
    peak_time_s: float | None = None
    stream_peak_n: float | None = None
    """The largest measured force of the gauge in the incident, from belt/lateral_force."""
    agrees: bool | None = None
    """Whether the announced force at the peak is the stream's (None: not a force rule)."""
    fill_ratio_at_peak: float | None = None
    particle_size_at_peak_m: float | None = None

    @property
    def key(self) -> tuple[str, str, float]:
        """What makes it one incident: rule, subject, start (s, to the microsecond events
        give it).
        """
        return self.rule, self.subject, round(self.start_s, 6)


class UnreadableRecordError(ValueError):
    """An incident record that is not one: not JSON, or a field missing or of its wrong type."""


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def incidents_from_events(events: Iterable[dict[str, str]]) -> list[RecordedIncident]:
    """The incidents the overload events tell: each opening paired with its closing (same
    rule, subject and start), in opening order.
    """
    told = EventIncidents()
    for event in events:
        told.take(event)
    return told.incidents()


class EventIncidents:
    """:func:`incidents_from_events` an event at a time, as a recording is read: what it
    holds is the incidents, not the events, and of those not the ones already ``settled``
    (the keys of incidents the records tell as cleared or ended: :func:`merged` keeps the
    record's account of those whatever the events say).
    """

    def __init__(self, settled: Collection[tuple[str, str, float]] = frozenset()) -> None:
        self._found: dict[tuple[str, str, str], RecordedIncident] = {}
        self._settled = settled

    def take(self, event: dict[str, str]) -> None:
        """The next overload event (its values, message and level, as text)."""
        key = (event.get("rule", ""), event.get("subject", ""), event.get("start_s", ""))
        start = _number(event.get("start_s", ""))
        if start is None:
            return
        if event.get("state") == "opened":
            if (key[0], key[1], round(start, 6)) in self._settled:
                return
            self._found[key] = RecordedIncident(
                rule=key[0],
                subject=key[1],
                level=int(event.get("level", "0") or 0),
                start_s=start,
                end_s=None,
                state="open",
                peak=_number(event.get("peak", "")) or 0.0,
                limit=_number(event.get("limit", "")) or 0.0,
                measured_force_n=_number(event.get("measured_force_n", "")),
                predicted_force_n=_number(event.get("predicted_force_n", "")),
                saturated=event.get("saturated") == "true",
                description=event["message"].removeprefix("opened: "),
                source="events",
            )
        elif key in self._found:
            incident = self._found[key]
            incident.end_s = _number(event.get("end_s", ""))
            incident.state = event.get("state", "cleared")
            incident.peak = _number(event.get("peak", "")) or incident.peak
            incident.measured_force_n = _number(event.get("measured_force_n", ""))
            incident.predicted_force_n = _number(event.get("predicted_force_n", ""))
            incident.saturated = event.get("saturated") == "true"
            text = event["message"]
            incident.description = (
                text[text.find("(peak: ") + 7 : -1] if "(peak: " in text else text
            )

    def incidents(self) -> list[RecordedIncident]:
        """The incidents told so far, in opening order."""
        return sorted(self._found.values(), key=lambda i: i.start_s)


def _field(record: Mapping[str, Any], name: str, kind: type | tuple[type, ...]) -> Any:  # noqa: ANN401
    value = record.get(name)
    if isinstance(value, bool) and kind is not bool:
        raise UnreadableRecordError(f"{name} is {value!r}")
    if not isinstance(value, kind):
        raise UnreadableRecordError(f"{name} is {value!r}" if name in record else f"no {name}")
    if isinstance(value, float) and not math.isfinite(value):
        raise UnreadableRecordError(f"{name} is {value!r}")
    return value


def _optional(record: Mapping[str, Any], name: str) -> float | None:
    if record.get(name) is None:
        return None
    return float(_field(record, name, (int, float)))


def incident_from_record(text: str) -> RecordedIncident:
    """One incident of an incident record (``incident_record``'s JSON).

    Raises:
        UnreadableRecordError: not JSON, or a field missing or of its wrong type.
    """
    try:
        record = json.loads(text)
    except ValueError as error:
        raise UnreadableRecordError(f"not JSON: {error}") from None
    if not isinstance(record, dict):
        raise UnreadableRecordError(f"a JSON {type(record).__name__}, not an object")
    rule, level = _field(record, "rule", str), _field(record, "level", str)
    end = _optional(record, "end_s")
    state = _field(record, "state", str) if "state" in record else "open" if end is None else CLOSED
    if rule not in RULES or state not in (*STATES, CLOSED) or level not in Level.__members__:
        raise UnreadableRecordError(f"rule {rule!r}, state {state!r}, level {level!r}")
    if (end is None) != (state == "open"):
        raise UnreadableRecordError(f"state {state} with end_s {end}")
    return RecordedIncident(
        rule=sys.intern(rule),  # one string for each of the few rules, subjects and states
        subject=sys.intern(_field(record, "subject", str)),
        level=Level[level].value,
        start_s=float(_field(record, "start_s", (int, float))),
        end_s=end,
        state=sys.intern(state),
        peak=float(_field(record, "peak", (int, float))),
        limit=float(_field(record, "limit", (int, float))),
        measured_force_n=_optional(record, "measured_force_n"),
        predicted_force_n=_optional(record, "predicted_force_n"),
        saturated=_field(record, "saturated", bool),
        description=_field(record, "description", str),
        source="record",
    )


@dataclasses.dataclass(frozen=True)
class RecordsRead:
    """The incidents of the files' records, and the records that were not readable: how
    many, and why the first was not.
    """

    incidents: list[RecordedIncident]
    unreadable: int = 0
    first_reason: str = ""


def incidents_from_records(metadata: Iterable[Mapping[str, Mapping[str, str]]]) -> RecordsRead:
    """The incidents of each file's incident record (``metadata``: each file's records by
    name, in file order): a later file's account of an incident replaces an earlier one's.
    """
    found: dict[tuple[str, str, float], RecordedIncident] = {}
    unreadable, first_reason = 0, ""
    for records in metadata:
        read: list[tuple[str, RecordedIncident]] = []
        failed: list[tuple[str, str]] = []
        for number, text in records.get(INCIDENTS_RECORD, {}).items():  # each text let go
            try:
                read.append((number, incident_from_record(text)))
            except UnreadableRecordError as error:
                failed.append((number, f"{INCIDENTS_RECORD}[{number}]: {error}"))
        read.sort(key=lambda numbered: numbered[0])
        for _, incident in read:
            found[incident.key] = incident
        unreadable += len(failed)
        first_reason = first_reason or min(failed, default=("", ""))[1]
    return RecordsRead(sorted(found.values(), key=lambda i: i.start_s), unreadable, first_reason)


def merged(
    recorded: Iterable[RecordedIncident], announced: Iterable[RecordedIncident]
) -> list[RecordedIncident]:
    """One account of each incident, ``recorded`` (from records) and ``announced`` (from
    events) together: the one that knows most (closed over open, cleared or ended over an
    older record's closed), else the record; in start order.
    """
    chosen: dict[tuple[str, str, float], RecordedIncident] = {}
    for incident in [*recorded, *announced]:
        held = chosen.get(incident.key)
        if held is None or _knowledge(incident) > _knowledge(held):
            chosen[incident.key] = incident
    return sorted(chosen.values(), key=lambda i: i.start_s)


def settled(incidents: Iterable[RecordedIncident]) -> frozenset[tuple[str, str, float]]:
    """The keys of those of ``incidents`` that say how they closed (cleared or ended): an
    account from the events can tell nothing more of them.
    """
    return frozenset(i.key for i in incidents if _knowledge(i) == SETTLED)


def _knowledge(incident: RecordedIncident) -> int:
    """How much an account says of how the incident went: open, closed, cleared or ended."""
    return {"open": 0, CLOSED: 1}.get(incident.state, SETTLED)


def _last_values(
    recordings: Recordings, topics: tuple[str, ...], at_s: float
) -> list[float | None]:
    """The latest value of each Float64 topic at ``at_s``: from the last second, else from
    the last FEED_LOOKBACK_S.
    """
    end = int((at_s + RECEIPT_SLACK_S) * NS_PER_S) + 1
    values: dict[str, float] = {}
    for lookback in (1.0, FEED_LOOKBACK_S):
        start = int((at_s - lookback) * NS_PER_S)
        for message in recordings.messages(start_ns=start, end_ns=end):
            if message.topic in topics:
                try:
                    values[message.topic] = message.float_value()
                except UnreadableMessageError as error:
                    recordings.skip_unreadable(message, error)
        if len(values) == len(topics):
            break
    return [values.get(topic) for topic in topics]


def cross_check(recordings: Recordings, suite: SuiteTopics, incident: RecordedIncident) -> None:
    """The force stream over the incident: its largest force, and whether the force the event
    gives for the peak is one of its measurements (and when); the feed at the peak.
    """
    peak_time = incident.start_s
    if incident.rule in {rule.value for rule in FORCE_RULES}:
        end = incident.end_s if incident.end_s is not None else incident.start_s + 3600.0
        announced = incident.measured_force_n
        window = recordings.messages(
            start_ns=int((incident.start_s - 1.0) * NS_PER_S), end_ns=int((end + 1.0) * NS_PER_S)
        )
        largest: float | None = None
        incident.agrees = False
        for message in window:
            if message.topic != suite.measured:
                continue
            try:
                stamp_ns, frame_id, value = message.stamped_value()
            except UnreadableMessageError as error:
                recordings.skip_unreadable(message, error)
                continue
            sec, nanosec = divmod(stamp_ns, NS_PER_S)
            stamp = sec + nanosec / NS_PER_S
            if frame_id != incident.subject or not incident.start_s <= stamp <= end:
                continue
            largest = value if largest is None else max(largest, value)
            if announced is not None and abs(value - announced) <= 1e-5 * max(1.0, abs(value)):
                incident.agrees, peak_time = True, stamp
        incident.stream_peak_n = largest
    incident.peak_time_s = peak_time
    incident.fill_ratio_at_peak, incident.particle_size_at_peak_m = _last_values(
        recordings, (suite.fill_ratio, suite.particle_size), peak_time
    )
