"""The files' batches of messages in log-time order, as :meth:`Recordings.messages` gives
their messages one at a time.

Within a file, :func:`mcap_reading.in_log_time_order` lets a message out once one logged
REORDER_NS later has come (ties in file order). Where no message comes after one logged
more than REORDER_NS later, that is the stable sort by log time, done here a batch at a
time: what is older than REORDER_NS before the latest so far is let out, the rest waits for
the next batch. The files then follow one another, as ``heapq.merge`` gives them when no
file begins before the one before it ends. Anything else (a clock stepped back, files that
overlap) is :class:`OutOfOrderError`: the caller reads message by message instead.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterable, Iterator

import numpy as np

from pipe_conveyor_monitor.review.chunk_batches import MessageBatch
from pipe_conveyor_monitor.review.mcap_reading import REORDER_NS
from pipe_conveyor_monitor.review.recordings import FileBatch, RecordedMessage, Recordings

__all__ = ["OutOfOrderError", "in_log_time_order", "messages_in_order"]


class OutOfOrderError(Exception):
    """Messages the columns cannot put in the order :meth:`Recordings.messages` gives."""


def in_log_time_order(batches: Iterable[FileBatch]) -> Iterator[FileBatch]:
    """``batches`` (file by file, each in file order) in log-time order.

    Raises:
        OutOfOrderError: a message that came after one more than REORDER_NS later in its
            file, or a file that begins before the one before it ends.
    """
    file_order = _FileOrder()
    current: int | None = None
    latest = -1  # the last log time let out of the files before this one
    for batch in batches:
        if batch.file != current:
            yield from _after(file_order.rest(), latest)
            latest = max(latest, file_order.finished_ns)
            file_order, current = _FileOrder(), batch.file
        yield from _after(file_order.take(batch), latest)
    yield from _after(file_order.rest(), latest)


def messages_in_order(
    recordings: Recordings, *, start_ns: int | None = None, end_ns: int | None = None
) -> Iterator[RecordedMessage]:
    """What :meth:`Recordings.messages` gives, read through the columns: where they cannot
    order the files, the rest from :meth:`Recordings.messages` (whose messages up to that
    point are the same).
    """
    given = 0
    try:
        for batch in in_log_time_order(recordings.batches(start_ns=start_ns, end_ns=end_ns)):
            for row in range(len(batch.messages)):
                given += 1
                yield recordings.message_of(batch, row)
    except OutOfOrderError:
        messages = recordings.messages(start_ns=start_ns, end_ns=end_ns)
        yield from itertools.islice(messages, given, None)


def _after(batches: Iterable[FileBatch], latest: int) -> Iterator[FileBatch]:
    for batch in batches:
        if int(batch.messages.log_time[0]) < latest:
            raise OutOfOrderError("files that overlap in time")
        yield batch


class _FileOrder:
    """One file's batches, in file order, let out in log-time order."""

    def __init__(self) -> None:
        self._pending: FileBatch | None = None
        self._latest = -1
        self.finished_ns = -1
        """The latest log time let out."""

    def take(self, batch: FileBatch) -> Iterator[FileBatch]:
        """What ``batch`` lets out: the messages logged more than REORDER_NS before the
        latest so far, in order (at the file's end, :meth:`rest`).
        """
        times = batch.messages.log_time
        if not len(times):
            return
        in_order = len(times) == 1 or not bool((times[1:] < times[:-1]).any())
        if int(times[-1] if in_order else times.max()) >= 2**63:
            raise OutOfOrderError("a log time past 2^63 ns")
        times = times.view(np.int64)  # below 2^63, as just checked
        if in_order:
            late = int(times[0]) < self._latest - REORDER_NS
        else:
            before = np.maximum.accumulate(np.concatenate([[self._latest], times]))[:-1]
            late = bool((times < before - REORDER_NS).any())
        if late:
            raise OutOfOrderError("a message after one more than REORDER_NS later")
        self._latest = max(self._latest, int(times[-1] if in_order else times.max()))
        due = self._latest - REORDER_NS
        if in_order and self._follows_all_due(times, due):
            yield from self._in_order(batch, times, due)
            return
        joined = batch if self._pending is None else _joined(self._pending, batch)
        ordered = _rows(joined, np.argsort(joined.messages.log_time, kind="stable"))
        cut = int(np.searchsorted(ordered.messages.log_time, self._latest - REORDER_NS, "left"))
        waiting = _rows(ordered, slice(cut, None))
        self._pending = dataclasses.replace(waiting, messages=waiting.messages.compacted())
        if cut:
            yield self._let_out(_rows(ordered, slice(0, cut)))

    def _follows_all_due(self, times: np.ndarray, due: int) -> bool:
        """Whether the batch (in order) comes after what waits, all of which is due: then
        the order is what waits, then the batch, with no sort and no copy of the batch.
        """
        if self._pending is None or not len(self._pending.messages):
            return True
        last = int(self._pending.messages.log_time[-1])
        return last <= int(times[0]) and last < due

    def _in_order(self, batch: FileBatch, times: np.ndarray, due: int) -> Iterator[FileBatch]:
        if self._pending is not None and len(self._pending.messages):
            yield self._let_out(self._pending)
        cut = int(np.searchsorted(times, due, "left"))
        waiting = _rows(batch, slice(cut, None))
        self._pending = dataclasses.replace(waiting, messages=waiting.messages.compacted())
        if cut:
            yield self._let_out(_rows(batch, slice(0, cut)))

    def rest(self) -> Iterator[FileBatch]:
        """What waits, at the file's end."""
        if self._pending is not None and len(self._pending.messages):
            yield self._let_out(self._pending)
        self._pending = None

    def _let_out(self, batch: FileBatch) -> FileBatch:
        self.finished_ns = int(batch.messages.log_time[-1])
        return batch


def _rows(batch: FileBatch, rows: np.ndarray | slice) -> FileBatch:
    return dataclasses.replace(batch, messages=batch.messages.rows(rows))


def _joined(first: FileBatch, second: FileBatch) -> FileBatch:
    return dataclasses.replace(
        second, messages=MessageBatch.joined([first.messages, second.messages])
    )
