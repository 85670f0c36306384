"""The incident report of a recording: what it holds, what stopped, what it was set to, and
every incident with the feed at its peak, cross-checked against the force streams.

Two passes over the files, memory growing with the incidents, not the messages: the first
counts every topic (gaps found from a sample of its intervals) and decodes the overload
events as it meets them; the incidents are then the files' incident records, with the
events where a file holds none (:mod:`incidents`); the second pass reads, for each force
incident, only its window of the measured forces and the feed before its peak.
"""

from __future__ import annotations

import dataclasses
import datetime
import textwrap
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from pipe_conveyor_monitor.core.free_memory import release_free_memory
from pipe_conveyor_monitor.core.topics import DIAGNOSTICS, OVERLOAD, SUITE_TOPICS
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.review.cross_checks import IncidentSweep, cross_check_all
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.incidents import (
    INCIDENTS_RECORD,
    EventIncidents,
    RecordedIncident,
    incidents_from_events,
    incidents_from_records,
    merged,
    settled,
)
from pipe_conveyor_monitor.review.mcap_reading import LostChunk
from pipe_conveyor_monitor.review.recordings import (
    FileSummary,
    RecordedMessage,
    Recordings,
    UnreadableMessageError,
)
from pipe_conveyor_monitor.review.setting_changes import (
    PARAMETER_EVENTS,
    SettingChange,
    changes_of,
)
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics
from pipe_conveyor_monitor.review.topic_census import TopicStats, take_census

__all__ = ["Review", "TopicStats", "file_lines", "review"]

TEXT_WIDTH = 100


@dataclasses.dataclass(frozen=True)
class ForeignEvent:
    """An overload event another supervisor published (another run id): its log time (ns),
    run, hardware id and text; never one of this conveyor's incidents.
    """

    time_ns: int
    run: str
    hardware_id: str
    message: str


@dataclasses.dataclass
class Review:
    """Everything the report says."""

    files: list[FileSummary]
    namespace: str
    first_ns: int
    last_ns: int
    topics: list[TopicStats]
    settings: dict[str, Mapping[str, str]]
    incidents: list[RecordedIncident]
    unreadable: dict[str, tuple[int, str]] = dataclasses.field(default_factory=dict)
    """Per topic, messages skipped as not of their type: how many, the first's reason."""
    unreadable_records: dict[str, tuple[int, str]] = dataclasses.field(default_factory=dict)
    """Per metadata record, its entries that could not be read: how many, the first's
    reason."""
    foreign_events: list[ForeignEvent] = dataclasses.field(default_factory=list)
    setting_changes: list[SettingChange] = dataclasses.field(default_factory=list)
    """The parameter changes of the suite's nodes after the start, in time order."""

    def as_json(self) -> dict[str, Any]:
        """The report as plain JSON values (msg_schemas/review.schema.json)."""
        return {
            "files": [
                {
                    "path": str(f.path),
                    "messages": f.messages,
                    "finished": f.finished,
                    "stopped": f.stopped,
                    "lost_chunks": [
                        {
                            "offset": c.offset,
                            "start": _iso(c.start_ns) if c.start_ns else None,
                            "end": _iso(c.end_ns) if c.end_ns else None,
                            "messages": c.messages,
                            "reason": c.reason,
                        }
                        for c in f.lost
                    ],
                    "summary_damage": f.summary_damage,
                }
                for f in self.files
            ],
            "namespace": self.namespace,
            "start": _iso(self.first_ns),
            "end": _iso(self.last_ns),
            "duration_s": (self.last_ns - self.first_ns) / NS_PER_S,
            "topics": [
                {
                    "name": t.name,
                    "type": t.type_name,
                    "count": t.count,
                    "rate_hz": t.rate_hz(),
                    "gaps": [{"start": _iso(s), "length_s": length} for s, length in t.gaps],
                }
                for t in self.topics
            ],
            "settings": {name: dict(record.items()) for name, record in self.settings.items()},
            "incidents": [dataclasses.asdict(i) for i in self.incidents],
            "setting_changes": [
                dataclasses.asdict(c) | {"time": _iso(c.time_ns)} for c in self.setting_changes
            ],
            "foreign_events": [
                dataclasses.asdict(e) | {"time": _iso(e.time_ns)} for e in self.foreign_events
            ],
            "unreadable": {
                topic: {"count": count, "first": first}
                for topic, (count, first) in sorted(self.unreadable.items())
            },
            "unreadable_records": {
                name: {"count": count, "first": first}
                for name, (count, first) in sorted(self.unreadable_records.items())
            },
        }

    def as_text(self) -> str:
        """The report for a person."""
        return "\n".join(self.text_lines())

    def text_lines(self) -> Iterator[str]:
        """The report for a person, a line at a time (a year's incidents never held as
        one text).
        """
        local = datetime.datetime.fromtimestamp(self.first_ns / NS_PER_S).astimezone()
        duration = (self.last_ns - self.first_ns) / NS_PER_S
        yield (
            f"recording of {self.namespace or '/'}: {_iso(self.first_ns)} to "
            f"{_iso(self.last_ns)} ({duration:.1f} s; local start {local:%Y-%m-%d %H:%M:%S %Z})"
        )
        for f in self.files:
            yield from file_lines(f, self.first_ns)
        yield from self._unreadable_lines()
        yield "topics:"
        for t in self.topics:
            yield f"  {t.name:40} {t.type_name:38} {t.count:9d}  {t.rate_hz():8.2f} Hz"
            for start, length in t.gaps[:5]:
                yield f"      gap of {length:.3f} s from {_iso(start)}"
            if len(t.gaps) > 5:
                yield f"      and {len(t.gaps) - 5} more gaps"
        yield "settings:"
        for name, record in sorted(self.settings.items()):
            if name == "incidents":
                continue
            shown = ", ".join(f"{k}={v}" for k, v in sorted(record.items()))
            yield textwrap.fill(
                shown,
                width=TEXT_WIDTH,
                initial_indent=f"  {name}: ",
                subsequent_indent="      ",
                break_on_hyphens=False,
            )
        yield from self._change_lines()
        yield f"incidents ({len(self.incidents)}):"
        origin = self.first_ns / NS_PER_S
        for i in self.incidents:
            end = "open" if i.end_s is None else f"{i.end_s - origin:8.2f} s"
            lasted = "" if i.end_s is None else f"{i.end_s - i.start_s:6.2f} s"
            yield (
                f"  {i.start_s - origin:8.2f} s .. {end} {lasted:>8}  {i.state:7}  " + i.description
            )
            extras = []
            if i.fill_ratio_at_peak is not None:
                extras.append(f"fill ratio {i.fill_ratio_at_peak:.3f}")
            if i.particle_size_at_peak_m is not None:
                extras.append(f"particle size {i.particle_size_at_peak_m * 1e3:.0f} mm")
            if i.stream_peak_n is not None:
                check = "agrees" if i.agrees else "DISAGREES"
                extras.append(f"largest measured {i.stream_peak_n:.1f} N ({check} with the event)")
            if extras:
                yield "             " + "; ".join(extras)
        yield from self._foreign_lines()

    def _unreadable_lines(self) -> list[str]:
        return [
            f"  UNREADABLE: {count} messages on {topic} skipped; the first: {first}"
            for topic, (count, first) in sorted(self.unreadable.items())
        ] + [
            f"  UNREADABLE: {count} entries of the {name} record skipped; the first: {first}"
            for name, (count, first) in sorted(self.unreadable_records.items())
        ]

    def _change_lines(self) -> list[str]:
        if not self.setting_changes:
            return []
        lines = [f"setting changes ({len(self.setting_changes)}), times from the start:"]
        for c in self.setting_changes:
            lines.append(
                f"  {(c.time_ns - self.first_ns) / NS_PER_S:8.2f} s  {c.node} {c.name} = {c.value}"
            )
        return lines

    def _foreign_lines(self) -> list[str]:
        if not self.foreign_events:
            return []
        lines = [
            f"events of another supervisor ({len(self.foreign_events)}), not this conveyor's "
            "incidents:"
        ]
        for e in self.foreign_events:
            lines.append(
                f"  {(e.time_ns - self.first_ns) / NS_PER_S:8.2f} s  run {e.run or '?'} of "
                f"{e.hardware_id or '?'}: {e.message}"
            )
        return lines


def file_lines(f: FileSummary, origin_ns: int) -> list[str]:
    """What was read of a file, and what of it was damaged."""
    if f.stopped is not None and f.stopped.startswith("damage"):
        state = f"read until {f.stopped}"
    elif f.finished:
        state = "finished"
    else:
        state = f"unfinished: read until {f.stopped}"
    lines = [f"  {f.path.name}: {f.messages} messages, {state}"]
    if f.summary_damage:
        lines.append(f"    DAMAGED summary, read linearly: {f.summary_damage}")
    return lines + _lost_lines(f.lost, origin_ns)


def _lost_lines(lost: list[LostChunk], origin_ns: int) -> list[str]:
    """A line per skipped chunk, and what they held in all."""
    lines = []
    for chunk in lost:
        span = (
            f"{(chunk.start_ns - origin_ns) / NS_PER_S:.2f} s to "
            f"{(chunk.end_ns - origin_ns) / NS_PER_S:.2f} s"
            if chunk.start_ns
            else "its span unknown"
        )
        held = "messages unknown" if chunk.messages is None else f"{chunk.messages} messages"
        lines.append(
            f"    DAMAGED chunk at byte {chunk.offset} skipped ({span}, {held}): {chunk.reason}"
        )
    if lost:
        known = sum(c.messages or 0 for c in lost)
        unknown = any(c.messages is None for c in lost)
        lines.append(
            f"    lost: {'at least ' if unknown else ''}{known} messages in "
            f"{len(lost)} damaged chunks; the chunks after them were read"
        )
    return lines


def _iso(ns: int) -> str:
    when = datetime.datetime.fromtimestamp(ns / NS_PER_S, tz=datetime.UTC)
    return when.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def review(
    recordings: Recordings,
    *,
    start_ns: int | None = None,
    end_ns: int | None = None,
    progress: Callable[[int], None] = lambda _: None,
) -> Review:
    """The report of ``recordings`` within [``start_ns``, ``end_ns``).

    Raises:
        ReviewError: nothing of this suite in the window.
    """
    records = incidents_from_records(summary.metadata for summary in _indexed(recordings))
    sweep = _early_sweep(recordings, records.incidents, start_ns, end_ns)
    finished = all(f.finished for f in recordings.files)
    whole = _WholeMessages(
        recordings, _own_run(_settings(recordings)), finished, settled(records.incidents)
    )
    release_free_memory()  # what reading the summaries and records took and let go
    census = take_census(
        recordings,
        lambda topic: topic.endswith(OVERLOAD.under("/")) or topic == PARAMETER_EVENTS,
        whole,
        start_ns=start_ns,
        end_ns=end_ns,
        progress=progress,
        also=sweep.take if sweep is not None else lambda _: None,
    )
    topics = census.topics
    counted = [f.messages for f in recordings.files]  # the window passes below count again
    if not topics:
        raise ReviewError(
            f"{', '.join(map(str, recordings.paths))}: no messages in the recording"
            + (" window" if start_ns or end_ns else "")
            + recordings.damage_note()
        )
    suite = SuiteTopics.of(topics)
    for stats in topics.values():
        stats.settle()
        expected = _expected_type(stats.name)
        if expected is not None and stats.type_name != expected:
            recordings.mistyped(
                stats.name, stats.count, f"recorded as {stats.type_name}, not {expected}"
            )
    settings = _settings(recordings)
    foreign, announced = whole.foreign_and_announced(_own_run(settings))
    incidents = [
        incident
        for incident in merged(records.incidents, announced)
        if _began_within(incident, start_ns, end_ns)
    ]
    unchecked = incidents
    if sweep is not None and census.in_columns and sweep.suite == suite:
        sweep.finish()
        checked = {id(c) for c in sweep.incidents}
        unchecked = [i for i in incidents if id(i) not in checked]
    cross_check_all(recordings, suite, unchecked)
    for summary, count in zip(recordings.files, counted, strict=True):
        summary.messages = count
    return Review(
        files=recordings.files,
        namespace=suite.namespace,
        first_ns=min(t.first_ns for t in topics.values()),
        last_ns=max(t.last_ns for t in topics.values()),
        topics=sorted(topics.values(), key=lambda t: t.name),
        settings=settings,
        incidents=incidents,
        unreadable=recordings.unreadable,
        unreadable_records=(
            {INCIDENTS_RECORD: (records.unreadable, records.first_reason)}
            if records.unreadable
            else {}
        ),
        setting_changes=[c for c in whole.changes if c.node in _suite_nodes(suite)],
        foreign_events=[
            ForeignEvent(
                time_ns=int(e["log_time_ns"]),
                run=e.get("run", ""),
                hardware_id=e.get("hardware_id", ""),
                message=e["message"],
            )
            for e in foreign
        ],
    )


EXPECTED_TYPES = {
    **{t.under("/"): t.type_name for t in SUITE_TOPICS if t is not DIAGNOSTICS},
    PARAMETER_EVENTS: "rcl_interfaces/msg/ParameterEvent",
}
"""The types the review reads the suite's topics as (by the end of their names)."""


SUITE_NODES = ("supervisor", "strain_sensor", "lateral_force_model", "plant_feed")


def _suite_nodes(suite: SuiteTopics) -> tuple[str, ...]:
    return tuple(suite.topic(node) for node in SUITE_NODES)


def _expected_type(topic: str) -> str | None:
    return next((t for end, t in EXPECTED_TYPES.items() if topic.endswith(end)), None)


def _indexed(recordings: Recordings) -> list[FileSummary]:
    """The files' summaries with their metadata records: a finished file's from its
    summary, an unfinished one's as a linear read meets them.
    """
    recordings.channels()  # reads each file's summary (or the file, without one)
    return recordings.files


def _early_sweep(
    recordings: Recordings,
    recorded: list[RecordedIncident],
    start_ns: int | None,
    end_ns: int | None,
) -> IncidentSweep | None:
    """The cross-checks of the incidents the files' records hold, to take in the pass that
    counts the topics (one pass over the files, not two) when the whole of every file is
    read and every file is finished (its records and its topics known before its messages).
    """
    if start_ns is not None or end_ns is not None or not recorded:
        return None
    if not all(f.finished for f in recordings.files):
        return None
    try:
        suite = SuiteTopics.of(recordings.channels())
    except ReviewError:
        return None
    return IncidentSweep(recordings, suite, recorded)


def _settings(recordings: Recordings) -> dict[str, Mapping[str, str]]:
    """The files' metadata records by name, a later file's over an earlier one's."""
    settings: dict[str, Mapping[str, str]] = {}
    for summary in recordings.files:
        settings |= summary.metadata
    return settings


def _own_run(settings: Mapping[str, Mapping[str, str]]) -> str | None:
    """The run id of the conveyor's supervisor, as its settings record gives it."""
    return settings.get("conveyor", {}).get("run")


def _is_foreign(event: dict[str, str], own_run: str | None) -> bool:
    """Whether ``event`` is another supervisor's (another run id than ``own_run``)."""
    return own_run is not None and event.get("run", own_run) != own_run


class _WholeMessages:
    """The messages the report reads whole, taken in log-time order as the first pass meets
    them: the parameter changes, and the overload events. With the own run known before
    the pass, an event is kept only as the incident it tells or, another run's, as itself:
    a year of events is never held. Without it, the events are kept and sorted after.
    """

    def __init__(
        self,
        recordings: Recordings,
        own_run: str | None,
        known: bool,
        recorded: frozenset[tuple[str, str, float]],
    ) -> None:
        """``own_run``, if ``known`` before the pass (every file finished: an unfinished
        one's records are met as it is read); ``recorded``: the keys of the incidents the
        records settle (their events are not kept).
        """
        self._recordings, self._own_run, self._known = recordings, own_run, known
        self._recorded = recorded
        self.start_over()

    def start_over(self) -> None:
        """Forget what was taken (the files are read again)."""
        self.changes: list[SettingChange] = []
        self._events: list[dict[str, str]] = []
        self._foreign: list[dict[str, str]] = []
        self._told = EventIncidents(self._recorded)

    def take(self, message: RecordedMessage) -> None:
        """One overload event or parameter event."""
        try:
            if message.topic == PARAMETER_EVENTS:
                self.changes.extend(changes_of(message))
                return
            event = _event(message)
        except UnreadableMessageError as error:
            self._recordings.skip_unreadable(message, error)
            return
        if not self._known:
            self._events.append(event)
        elif _is_foreign(event, self._own_run):
            self._foreign.append(event)
        else:
            self._told.take(event)

    def foreign_and_announced(
        self, own_run: str | None
    ) -> tuple[list[dict[str, str]], list[RecordedIncident]]:
        """The other runs' events, and the incidents this run's tell (``own_run``: as the
        files' settings give it after the pass).
        """
        if self._known:
            return self._foreign, self._told.incidents()
        foreign = [e for e in self._events if _is_foreign(e, own_run)]
        own = (e for e in self._events if not _is_foreign(e, own_run))
        return foreign, incidents_from_events(own)


def _event(message: RecordedMessage) -> dict[str, str]:
    """An overload event's values, message and level.

    Raises:
        UnreadableMessageError: the message is no diagnostic status.
    """
    status = message.status_fields()
    return dict(status.values) | {
        "message": status.message,
        "hardware_id": status.hardware_id,
        "log_time_ns": str(message.log_time_ns),
        "level": str(status.level),
    }


def _began_within(incident: RecordedIncident, start_ns: int | None, end_ns: int | None) -> bool:
    """Whether ``incident`` began in the window [``start_ns``, ``end_ns``) (None: open)."""
    start = incident.start_s * NS_PER_S
    return (start_ns is None or start >= start_ns) and (end_ns is None or start < end_ns)
