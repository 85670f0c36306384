"""Every incident cross-checked against the streams in one pass over the chunks their
windows meet: what :func:`incidents.cross_check` finds for each one (its largest measured
force, whether the announced peak is one of the measurements and when, the feed at the
peak), read in columns.

Per incident, the measured forces logged in [start - 1 s, end + 1 s) (end: an hour after
the start while open) whose gauge is the incident's subject and whose stamp lies in
[start, end]; then the fill ratio and particle size last logged before the peak
(+ RECEIPT_SLACK_S), from the last second, else from the last FEED_LOOKBACK_S. The feed is
kept from FEED_LOOKBACK_S before the earliest incident not yet settled, so memory follows
the longest incident, not the file. A message whose bytes are not of the layout read here
goes through :class:`RecordedMessage` (decoded, or counted unreadable) as it does there.
Files the columns cannot put in order are cross-checked one incident at a time instead.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.overload import FORCE_RULES
from pipe_conveyor_monitor.review.batch_order import OutOfOrderError, in_log_time_order
from pipe_conveyor_monitor.review.incidents import (
    FEED_LOOKBACK_S,
    RECEIPT_SLACK_S,
    RecordedIncident,
    cross_check,
)
from pipe_conveyor_monitor.review.recordings import FileBatch, Recordings, UnreadableMessageError
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics

__all__ = ["IncidentSweep", "cross_check_all"]

FORCE_RULE_NAMES = frozenset(rule.value for rule in FORCE_RULES)
OPEN_INCIDENT_S = 3600.0
CDR_LE_WORD = 0x0100
"""Little-endian CDR's encapsulation, 00 01, read as a little-endian uint16."""
WRENCH = "geometry_msgs/msg/WrenchStamped"
WRENCH_BODY_BYTES = 48
FRAME_KEY_BYTES = 32
"""Frame ids up to this long are told apart in columns; longer ones one at a time."""
FLOAT64_BYTES = 12
"""A std_msgs/Float64 in CDR: the encapsulation, then the value."""
STAMPED_LEAD_BYTES = 16
"""A stamped message's CDR up to its frame id: the encapsulation, the stamp's sec and
nanosec, the frame id's length."""


def cross_check_all(
    recordings: Recordings, suite: SuiteTopics, incidents: list[RecordedIncident]
) -> None:
    """Cross-check ``incidents`` against the streams of ``recordings``."""
    if not incidents:
        return
    sweep = IncidentSweep(recordings, suite, incidents)
    try:
        for batch in in_log_time_order(recordings.batches(windows=sweep.windows())):
            sweep.take(batch)
        sweep.finish()
    except OutOfOrderError:
        for incident in incidents:
            cross_check(recordings, suite, incident)


@dataclasses.dataclass(slots=True)  # one for each of a year's incidents
class _Check:
    """One incident while the sweep passes it."""

    incident: RecordedIncident
    force_window: tuple[int, int] | None
    """The log times (ns) of the forces read for it; None: not a force incident."""
    end_s: float
    settle_ns: int
    """Once the sweep is past this log time (ns), all it needs has been read."""
    largest: float | None = None
    agrees: bool = False
    peak_s: float | None = None


@dataclasses.dataclass
class _FeedTopic:
    """One feed topic as kept: log times (ns, in order), values, whether each value was
    read (False: not a Float64), and where each row came in the feed as met (both topics
    counted: the unreadable are looked at in that order).
    """

    log_time: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    value: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    readable: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, bool))
    met: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    all_read: bool = True
    """Whether every row ever added was read (then a lookup needs no unreadable row)."""

    def add(self, log_time: np.ndarray, value: np.ndarray, readable: np.ndarray, met: int) -> None:
        """Rows logged at ``log_time`` (after those kept), the first met ``met``-th."""
        self.all_read = self.all_read and bool(readable.all())
        self.log_time = np.concatenate([self.log_time, log_time])
        self.value = np.concatenate([self.value, value])
        self.readable = np.concatenate([self.readable, readable])
        self.met = np.concatenate([self.met, np.arange(met, met + len(log_time))])

    def drop_before(self, log_time_ns: int) -> None:
        """Forget the rows logged before ``log_time_ns``."""
        cut = int(np.searchsorted(self.log_time, log_time_ns, "left"))
        if cut:
            self.log_time, self.value = self.log_time[cut:], self.value[cut:]
            self.readable, self.met = self.readable[cut:], self.met[cut:]

    def last_read(self, rows: slice) -> float | None:
        """The value of the last of ``rows`` that was read (None: none was)."""
        if self.all_read:
            return float(self.value[rows.stop - 1]) if rows.stop > rows.start else None
        (readable,) = np.nonzero(self.readable[rows])
        return float(self.value[rows][readable[-1]]) if len(readable) else None

    def between(self, start_ns: int, end_ns: int) -> slice:
        """The rows logged in [start_ns, end_ns)."""
        return slice(*np.searchsorted(self.log_time, [start_ns, end_ns], "left").tolist())


class IncidentSweep:
    """The cross-checks of some incidents, taking the files' batches in log-time order
    (:meth:`take`, then :meth:`finish`): those of its windows (:meth:`windows`), or all.
    """

    def __init__(
        self, recordings: Recordings, suite: SuiteTopics, incidents: list[RecordedIncident]
    ) -> None:
        self.recordings = recordings
        self.suite = suite
        self.incidents = incidents
        self.checks = [_check(i) for i in sorted(incidents, key=lambda i: i.start_s)]
        self.feed = (_FeedTopic(), _FeedTopic())  # fill ratio, particle size
        self.feed_met = 0
        self.unreadable_feed: dict[int, tuple[FileBatch, int]] = {}
        """The feed rows that were not Float64, by when met: counted if a lookup reads them."""
        self.next_settled = 0
        self.force_lows = np.array(
            [int((c.incident.start_s - 1.0) * NS_PER_S) for c in self.checks], np.int64
        )

    def windows(self) -> list[tuple[int, int]]:
        """The log times (ns, [start, end)) the cross-checks read."""
        return [
            (int((c.incident.start_s - FEED_LOOKBACK_S) * NS_PER_S) - 1, c.settle_ns)
            for c in self.checks
        ]

    def take(self, batch: FileBatch) -> None:
        """The next batch, in log-time order."""
        self._take(batch)
        self._settle(int(batch.messages.log_time[-1]))

    def finish(self) -> None:
        """Every incident settled: the files have no more."""
        self._settle(2**63)
        for check in self.checks:
            incident = check.incident
            if check.force_window is not None:
                incident.stream_peak_n = check.largest
                incident.agrees = check.agrees

    def _take(self, batch: FileBatch) -> None:
        topics = (self.suite.fill_ratio, self.suite.particle_size, self.suite.measured)
        found: dict[str, list[int]] = {topic: [] for topic in topics}
        for c in batch.channel_rows:
            if batch.channels[c].topic in found:
                found[batch.channels[c].topic].append(c)
        rows = {topic: batch.rows_on(wanted) for topic, wanted in found.items() if wanted}
        for k, topic in enumerate(topics[:2]):
            if topic in rows:
                self._keep_feed(batch, rows[topic], k)
        if self.suite.measured in rows:
            self._forces(batch, rows[self.suite.measured])

    def _keep_feed(self, batch: FileBatch, rows: np.ndarray, topic: int) -> None:
        messages = batch.messages
        start, end = messages.data_start[rows], messages.data_end[rows]
        lead = _leading(messages.buffer, start, FLOAT64_BYTES)
        laid_out = (end - start >= FLOAT64_BYTES) & (_field(lead, "<u2", 0) == CDR_LE_WORD)
        value = np.where(laid_out, _field(lead, "<f8", 4), math.nan)
        readable = laid_out.copy()
        for k in np.flatnonzero(~laid_out).tolist():
            message = self.recordings.message_of(batch, int(rows[k]))
            try:
                value[k], readable[k] = message.float_value(), True
            except UnreadableMessageError:
                self.unreadable_feed[self.feed_met + k] = (batch, int(rows[k]))
        self.feed[topic].add(messages.log_time[rows].view(np.int64), value, readable, self.feed_met)
        self.feed_met += len(rows)

    def _forces(self, batch: FileBatch, rows: np.ndarray) -> None:
        messages = batch.messages
        times = messages.log_time[rows].view(np.int64)  # in order: below 2^63
        begun = int(np.searchsorted(self.force_lows, int(times[-1]), "right"))
        active = [
            c
            for c in self.checks[self.next_settled : begun]
            if c.force_window is not None and c.force_window[1] > int(times[0])
        ]
        if not active:
            return
        spans = [np.searchsorted(times, _window(check), "left").tolist() for check in active]
        held = _union(spans)  # only what a window holds
        if not len(held):
            return
        rows = rows[held]
        forces = _stamped(batch, rows)
        for check, (first, last) in zip(active, spans, strict=True):
            if first < last:
                window = slice(*np.searchsorted(held, [first, last], "left").tolist())
                self._force_rows(check, batch, rows, window, forces)

    def _force_rows(
        self,
        check: _Check,
        batch: FileBatch,
        rows: np.ndarray,
        window: slice,
        forces: _Forces,
    ) -> None:
        """The forces of ``window`` (rows of ``rows``) read for ``check``."""
        incident = check.incident
        stamps = forces.stamps[window]
        inside = forces.of_frame(incident.subject)[window]
        inside = inside & (stamps >= incident.start_s) & (stamps <= check.end_s)
        if forces.all_laid_out:
            self._found(check, stamps[inside], forces.values[window][inside])
            return
        matching = np.flatnonzero(inside) + window.start
        others = (np.flatnonzero(~forces.laid_out[window]) + window.start).tolist()
        found = [(k, float(forces.stamps[k]), float(forces.values[k])) for k in matching.tolist()]
        for k in others:
            message = self.recordings.message_of(batch, int(rows[k]))
            try:
                stamp_ns, frame_id, value = message.stamped_value()
            except UnreadableMessageError as error:
                self.recordings.skip_unreadable(message, error)
                continue
            sec, nanosec = divmod(stamp_ns, NS_PER_S)
            stamp = sec + nanosec / NS_PER_S
            if frame_id == incident.subject and incident.start_s <= stamp <= check.end_s:
                found.append((k, stamp, value))
        found.sort()
        self._found(
            check, np.array([f[1] for f in found], float), np.array([f[2] for f in found], float)
        )

    @staticmethod
    def _found(check: _Check, stamps: np.ndarray, values: np.ndarray) -> None:
        """The incident's next forces (in order): the largest, as ``max`` one at a time
        finds it, and the stamp of the last one that is the announced peak.
        """
        if not len(values):
            return
        if check.largest is None:
            check.largest, rest = float(values[0]), values[1:]
        else:
            rest = values
        if len(rest) and not math.isnan(check.largest) and not np.isnan(rest).all():
            check.largest = max(check.largest, float(np.nanmax(rest)))
        announced = check.incident.measured_force_n
        if announced is None:
            return
        agree = np.abs(values - announced) <= 1e-5 * np.maximum(1.0, np.abs(values))
        if agree.any():
            check.agrees, check.peak_s = True, float(stamps[np.flatnonzero(agree)[-1]])

    def _settle(self, passed_ns: int) -> None:
        """Settle the incidents whose windows end before ``passed_ns``; drop the feed no
        incident still to settle can need.
        """
        while self.next_settled < len(self.checks):
            check = self.checks[self.next_settled]
            if check.settle_ns > passed_ns:
                break
            incident = check.incident
            peak = check.peak_s if check.peak_s is not None else incident.start_s
            incident.peak_time_s = peak
            incident.fill_ratio_at_peak, incident.particle_size_at_peak_m = self._feed_at(peak)
            self.next_settled += 1
        if self.next_settled < len(self.checks):
            earliest = self.checks[self.next_settled].incident.start_s
            for topic in self.feed:
                topic.drop_before(int((earliest - FEED_LOOKBACK_S) * NS_PER_S) - 1)

    def _feed_at(self, at_s: float) -> tuple[float | None, float | None]:
        end = int((at_s + RECEIPT_SLACK_S) * NS_PER_S) + 1
        found: list[float | None] = [None, None]
        for lookback in (1.0, FEED_LOOKBACK_S):
            start = int((at_s - lookback) * NS_PER_S)
            inside = [topic.between(start, end) for topic in self.feed]
            if not all(topic.all_read for topic in self.feed):
                self._count_unreadable(inside)
            for k, (topic, rows) in enumerate(zip(self.feed, inside, strict=True)):
                value = topic.last_read(rows)
                if value is not None:
                    found[k] = value
            if found[0] is not None and found[1] is not None:
                break
        return found[0], found[1]

    def _count_unreadable(self, inside: list[slice]) -> None:
        """Count the unreadable feed rows of ``inside`` (rows of each topic), in the order
        they were met.
        """
        unread = [
            topic.met[rows][~topic.readable[rows]]
            for topic, rows in zip(self.feed, inside, strict=True)
        ]
        for met in sorted(np.concatenate(unread).tolist()):
            batch, row = self.unreadable_feed[met]
            message = self.recordings.message_of(batch, row)
            try:
                message.float_value()
            except UnreadableMessageError as error:
                self.recordings.skip_unreadable(message, error)


def _union(spans: list[list[int]]) -> np.ndarray:
    """The indices in any of ``spans`` ([first, last) each), in order."""
    merged: list[list[int]] = []
    for first, last in sorted(spans):
        if merged and first <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], last)
        elif first < last:
            merged.append([first, last])
    if not merged:
        return np.zeros(0, np.int64)
    return np.concatenate([np.arange(first, last) for first, last in merged])


def _window(check: _Check) -> list[int]:
    """The force window of a force incident's check."""
    assert check.force_window is not None
    return list(check.force_window)


def _check(incident: RecordedIncident) -> _Check:
    start = incident.start_s
    end = incident.end_s if incident.end_s is not None else start + OPEN_INCIDENT_S
    feed_end = int((end + RECEIPT_SLACK_S) * NS_PER_S) + 2
    if incident.rule in FORCE_RULE_NAMES:
        window = (int((start - 1.0) * NS_PER_S), int((end + 1.0) * NS_PER_S))
        return _Check(incident, window, end, max(window[1], feed_end))
    return _Check(incident, None, end, int((start + RECEIPT_SLACK_S) * NS_PER_S) + 2)


def _leading(buffer: bytes, start: np.ndarray, width: int) -> np.ndarray:
    """The first ``width`` bytes of each message starting at ``start`` in ``buffer``, as
    one value each (read its fields with :func:`_field`): one gather, where a gather per
    field would cost as much each and the messages lie apart in the block. A message
    that starts within ``width`` bytes of the buffer's end gets the buffer's last
    ``width`` bytes: the callers read only messages at least ``width`` long.
    """
    count = len(buffer) - width + 1
    if count <= 0:
        return np.zeros(len(start), f"V{width}")
    at = start if int(start.max(initial=0)) < count else np.minimum(start, count - 1)
    lead: np.ndarray = np.ndarray((count,), f"V{width}", buffer, 0, (1,))[at]
    return lead


def _field(lead: np.ndarray, dtype: str, at: int) -> np.ndarray:
    """The ``dtype`` value ``at`` bytes into each of ``lead`` (from :func:`_leading`)."""
    if not len(lead):
        return np.zeros(0, dtype)
    return np.ndarray((len(lead),), dtype, lead, at, (lead.itemsize,))


def _float64_at(buffer: bytes, at: np.ndarray) -> np.ndarray:
    view = np.ndarray((max(len(buffer) - 7, 0),), "<f8", buffer, 0, (1,))
    return view[at] if len(at) else np.zeros(0)


@dataclasses.dataclass(frozen=True)
class _Forces:
    """Per row of a WrenchStamped topic: stamp (s, as the header's sec + nanosec / 1e9),
    ``force.x``, its frame id's length (the NUL counted) and bytes (8 a word, little-endian,
    zero past its end: the words up to the longest frame id's), and whether the row is of
    the layout read here (the rest are read one at a time: another encapsulation, a frame
    id over FRAME_KEY_BYTES or not ASCII, ...).
    """

    stamps: np.ndarray
    values: np.ndarray
    frame_length: np.ndarray
    frame_words: list[np.ndarray]
    laid_out: np.ndarray
    frames: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    """Per frame id asked for, which rows are laid out and have it (:meth:`of_frame`)."""

    @functools.cached_property
    def all_laid_out(self) -> bool:
        """Whether every row is of the layout read here (none is read one at a time)."""
        return bool(self.laid_out.all())

    def of_frame(self, frame_id: str) -> np.ndarray:
        """Which rows are laid out and have ``frame_id`` as theirs (kept: not to be
        changed).
        """
        if frame_id not in self.frames:
            self.frames[frame_id] = self._frame_is(frame_id) & self.laid_out
        return self.frames[frame_id]

    def _frame_is(self, frame_id: str) -> np.ndarray:
        wanted = frame_id.encode("utf-8")
        words = -(-len(wanted) // 8)
        if len(wanted) >= FRAME_KEY_BYTES or words > len(self.frame_words):
            return np.zeros(len(self.laid_out), dtype=bool)  # no frame id here is that long
        match = self.frame_length == len(wanted) + 1
        padded = wanted.ljust(FRAME_KEY_BYTES, b"\0")
        for word in range(words):
            expected = int.from_bytes(padded[8 * word : 8 * word + 8], "little")
            match &= self.frame_words[word] == np.uint64(expected)
        return np.asarray(match, dtype=bool)


WORD_MASKS = np.array([(1 << (8 * n)) - 1 for n in range(9)], np.uint64)
NOT_ASCII = np.uint64(0x8080808080808080)


def _u64_at(buffer: bytes, at: np.ndarray) -> np.ndarray:
    view = np.ndarray((max(len(buffer) - 7, 0),), "<u8", buffer, 0, (1,))
    return np.asarray(view[np.minimum(at, max(len(view) - 1, 0))], dtype=np.uint64)


def _stamped(batch: FileBatch, rows: np.ndarray) -> _Forces:
    """The forces of ``rows`` of ``batch``."""
    messages = batch.messages
    buffer = messages.buffer
    data = np.frombuffer(buffer, np.uint8)
    start, end = messages.data_start[rows], messages.data_end[rows]
    channel = batch.channels[int(messages.channel[rows[0]])]
    schema = batch.schemas.get(channel.schema_id)
    lead = _leading(buffer, start, STAMPED_LEAD_BYTES)
    laid_out = end - start >= STAMPED_LEAD_BYTES + 1 + WRENCH_BODY_BYTES
    laid_out &= _field(lead, "<u2", 0) == CDR_LE_WORD
    laid_out &= schema is not None and schema.name == WRENCH
    sec = _field(lead, "<i4", 4).astype(np.int64)
    nanosec = _field(lead, "<u4", 8).astype(np.int64)
    frame_length = _field(lead, "<u4", 12).astype(np.int64)
    frame_end = start + STAMPED_LEAD_BYTES + frame_length
    laid_out &= (frame_length >= 1) & (frame_length <= FRAME_KEY_BYTES) & (frame_end <= end)
    laid_out &= data[np.where(laid_out, frame_end - 1, 0)] == 0
    longest = int(np.where(laid_out, frame_length, 0).max(initial=0))
    frame_words = []
    for word in range(-(-(longest - 1) // 8)):  # the words the longest frame id covers
        length = np.clip(frame_length - 1 - 8 * word, 0, 8)
        words = _u64_at(buffer, start + STAMPED_LEAD_BYTES + 8 * word) & WORD_MASKS[length]
        laid_out &= (words & NOT_ASCII) == 0
        frame_words.append(words)
    body = start + 4 + ((frame_end - start - 4 + 7) & ~7)
    laid_out &= body + WRENCH_BODY_BYTES <= end
    if (nanosec < NS_PER_S).all():  # as a stamp should be: sec and nanosec are the parts
        stamps = sec.astype(np.float64) + nanosec / NS_PER_S
    else:
        whole, part = np.divmod(sec * NS_PER_S + nanosec, NS_PER_S)
        stamps = whole.astype(np.float64) + part / NS_PER_S
    if laid_out.all():
        values = _float64_at(buffer, body)
    else:
        values = np.full(len(rows), math.nan)
        values[laid_out] = _float64_at(buffer, body[laid_out])
    return _Forces(stamps, values, frame_length, frame_words, laid_out)
