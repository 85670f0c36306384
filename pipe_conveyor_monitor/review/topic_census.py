"""The first pass of the incident report: every topic counted (how many, first and last,
rate, gaps), and the few messages the report reads whole (the overload events and the
parameter changes) handed over in log-time order as they are met, never gathered.

Read in columns, in log-time order (:meth:`Recordings.batches`, :mod:`batch_order`); files
whose messages the columns cannot order as :meth:`Recordings.messages` does are read
message by message instead, the same figures from the same code.

A topic's usual interval is the 90th percentile of its intervals: exactly, from all of
them, up to INTERVAL_SAMPLE intervals; beyond that from a histogram of them whose bins are
2^-12 of their value wide, so that the figure is the same whatever order the file is read
in, and its memory bounded.
"""

from __future__ import annotations

import dataclasses
import statistics
from collections.abc import Callable
from typing import Protocol

import numpy as np

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.review.batch_order import OutOfOrderError, in_log_time_order
from pipe_conveyor_monitor.review.recordings import (
    FileBatch,
    RecordedMessage,
    Recordings,
)

__all__ = ["Census", "TopicStats", "WholeMessages", "take_census"]

GAP_FACTOR = 10.0
"""A stream's gap: more than this many times its usual interval (the 90th percentile of its
intervals: streams come in bursts, two feed values at once, a row per gauge)..."""
MIN_GAP_S = 0.05
"""...and longer than this."""
MIN_MESSAGES_FOR_GAPS = 50
INTERVAL_SAMPLE = 2000
MAX_GAPS_KEPT = 1000
HISTOGRAM_SHIFT = 40
"""Bins of the intervals' float64 bit patterns without their low 40 bits: 12 bits of
mantissa, bins 2^-12 of the value wide."""
DENSE_BINS = 1 << 16
"""Intervals whose bins span fewer than this are counted with one bincount."""
BINNED_TOGETHER = 1 << 16
"""Intervals are binned this many at a time (a bincount costs its span whatever it counts)."""


@dataclasses.dataclass
class TopicStats:
    """One topic: its type, how many messages, when the first and last came, its gaps."""

    name: str
    type_name: str
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0
    gaps: list[tuple[int, float]] = dataclasses.field(default_factory=list)
    """(start, ns; length, s) of each gap longer than expected."""
    _intervals: list[float] = dataclasses.field(default_factory=list, repr=False)
    _bins: dict[int, int] = dataclasses.field(default_factory=dict, repr=False)
    _binned: bool = dataclasses.field(default=False, repr=False)
    """Past INTERVAL_SAMPLE intervals: all of them go to the bins."""
    _to_bin: list[np.ndarray] = dataclasses.field(default_factory=list, repr=False)
    """The bin keys not counted yet."""
    _to_bin_count: int = dataclasses.field(default=0, repr=False)
    _candidates: list[tuple[int, float]] = dataclasses.field(default_factory=list, repr=False)

    def rate_hz(self) -> float:
        span = (self.last_ns - self.first_ns) / NS_PER_S
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0

    def take(self, log_times_ns: np.ndarray) -> None:
        """The topic's next messages, logged at ``log_times_ns`` (int64, in order)."""
        if not len(log_times_ns):
            return
        if self.count:
            times = np.concatenate([[self.last_ns], log_times_ns])
        else:
            self.first_ns = int(log_times_ns[0])
            times = log_times_ns
        intervals = np.diff(times) / NS_PER_S
        room = INTERVAL_SAMPLE - len(self._intervals)
        if room > 0 and not self._binned:
            self._intervals.extend(intervals[:room].tolist())
        if len(self._intervals) == INTERVAL_SAMPLE and len(intervals) > room:
            if not self._binned:
                self._binned = True
                self._bin(np.array(self._intervals))
            self._bin(intervals[max(room, 0) :])
        room = MAX_GAPS_KEPT - len(self._candidates)
        if room > 0:
            (long,) = np.nonzero(intervals > MIN_GAP_S)
            for k in long[:room].tolist():
                self._candidates.append((int(times[k]), float(intervals[k])))
        self.count += len(log_times_ns)
        self.last_ns = int(log_times_ns[-1])

    def _bin(self, intervals: np.ndarray) -> None:
        """``intervals`` (s) into the bins, counted once BINNED_TOGETHER wait."""
        self._to_bin.append(
            (intervals.view(np.uint64) >> np.uint64(HISTOGRAM_SHIFT)).astype(np.int32)
        )
        self._to_bin_count += len(intervals)
        if self._to_bin_count >= BINNED_TOGETHER:
            self._count_into_bins()

    def _count_into_bins(self) -> None:
        if not self._to_bin:
            return
        keys = np.concatenate(self._to_bin)
        self._to_bin, self._to_bin_count = [], 0
        low = int(keys.min())
        if int(keys.max()) - low < DENSE_BINS:  # a few octaves of 4096 bins each
            counts = np.bincount(keys - low)
            (present,) = np.nonzero(counts)
            found, counted = present + low, counts[present]
        else:  # intervals of 0 beside intervals of seconds
            found, counted = np.unique(keys, return_counts=True)
        for key, count in zip(found.tolist(), counted.tolist(), strict=True):
            self._bins[key] = self._bins.get(key, 0) + count

    def usual_interval_s(self) -> float:
        """The 90th percentile of the intervals (s): exact up to INTERVAL_SAMPLE of them,
        else the middle of its histogram bin.
        """
        if not self._binned:
            return statistics.quantiles(self._intervals, n=10)[-1]
        self._count_into_bins()
        keys = sorted(self._bins)
        counts = np.cumsum([self._bins[k] for k in keys])
        rank = 0.9 * (int(counts[-1]) + 1)  # the "exclusive" method's position, from 1
        key = keys[min(int(np.searchsorted(counts, rank, "left")), len(keys) - 1)]
        low = np.array([key << HISTOGRAM_SHIFT], np.uint64).view(np.float64)[0]
        high = np.array([(key + 1) << HISTOGRAM_SHIFT], np.uint64).view(np.float64)[0]
        return float((low + high) / 2)

    def settle(self) -> None:
        """Keep the gaps longer than GAP_FACTOR x the usual interval."""
        if self.count < MIN_MESSAGES_FOR_GAPS or len(self._intervals) < 2:
            return
        expected = GAP_FACTOR * self.usual_interval_s()
        self.gaps = [(start, length) for start, length in self._candidates if length > expected]


class WholeMessages(Protocol):
    """What takes the messages the census reads whole, in log-time order."""

    def take(self, message: RecordedMessage) -> None:
        """The next message read whole."""

    def start_over(self) -> None:
        """Forget every message taken: the files are read again from their start."""


@dataclasses.dataclass
class Census:
    """Every topic's figures (by topic, in the order first met)."""

    topics: dict[str, TopicStats]
    in_columns: bool
    """Whether the files were read in columns (each batch handed on), or by message."""


def take_census(
    recordings: Recordings,
    whole: Callable[[str], bool],
    read: WholeMessages,
    *,
    start_ns: int | None = None,
    end_ns: int | None = None,
    progress: Callable[[int], None] = lambda _: None,
    also: Callable[[FileBatch], None] = lambda _: None,
) -> Census:
    """Every topic of ``recordings`` counted in [``start_ns``, ``end_ns``), and the
    messages of the topics ``whole`` names handed to ``read``, in log-time order; each
    batch handed to ``also`` too, in log-time order, when the files are read in columns.
    """
    try:
        return _census_of_columns(recordings, whole, read, start_ns, end_ns, progress, also)
    except OutOfOrderError:
        read.start_over()
        return _census_of_messages(recordings, whole, read, start_ns, end_ns, progress)


def _census_of_messages(  # noqa: PLR0917 (take_census's arguments)
    recordings: Recordings,
    whole: Callable[[str], bool],
    read: WholeMessages,
    start_ns: int | None,
    end_ns: int | None,
    progress: Callable[[int], None],
) -> Census:
    topics: dict[str, TopicStats] = {}
    pending: dict[str, list[int]] = {}
    for k, message in enumerate(recordings.messages(start_ns=start_ns, end_ns=end_ns)):
        if message.topic not in topics:
            topics[message.topic] = TopicStats(message.topic, message.type_name)
            pending[message.topic] = []
        pending[message.topic].append(message.log_time_ns)
        if whole(message.topic):
            read.take(message)
        if k % 100_000 == 0:
            progress(k)
    for topic, times in pending.items():
        topics[topic].take(np.array(times, dtype=np.int64))
    return Census(topics, in_columns=False)


def _census_of_columns(  # noqa: PLR0917 (take_census's arguments)
    recordings: Recordings,
    whole: Callable[[str], bool],
    read: WholeMessages,
    start_ns: int | None,
    end_ns: int | None,
    progress: Callable[[int], None],
    also: Callable[[FileBatch], None],
) -> Census:
    topics: dict[str, TopicStats] = {}
    seen = 0
    for batch in in_log_time_order(recordings.batches(start_ns=start_ns, end_ns=end_ns)):
        _count(recordings, batch, topics, whole, read)
        also(batch)
        seen += len(batch.messages)
        progress(seen)
    return Census(topics, in_columns=True)


def _count(
    recordings: Recordings,
    batch: FileBatch,
    topics: dict[str, TopicStats],
    whole: Callable[[str], bool],
    read: WholeMessages,
) -> None:
    """One batch in log-time order: each topic's times counted, whole messages handed on."""
    times = batch.messages.log_time.view(np.int64)  # in log-time order: below 2^63
    wanted = []
    for channel_id, rows in batch.channel_rows.items():
        channel = batch.channels[channel_id]
        stats = topics.get(channel.topic)
        if stats is None:
            schema = batch.schemas.get(channel.schema_id)
            stats = topics[channel.topic] = TopicStats(channel.topic, schema.name if schema else "")
        stats.take(times[rows])
        if whole(channel.topic):
            wanted.append(channel_id)
    if wanted:
        for row in batch.rows_on(wanted).tolist():
            read.take(recordings.message_of(batch, row))
