"""Batches of one file let out in log-time order: whatever the split into batches, the
messages come out as the stable sort by log time, whether the file is in order (no sort
needed) or messages come up to REORDER_NS late; one later than that is refused.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pipe_conveyor_monitor.review.batch_order import OutOfOrderError, in_log_time_order
from pipe_conveyor_monitor.review.chunk_batches import MessageBatch
from pipe_conveyor_monitor.review.mcap_reading import REORDER_NS
from pipe_conveyor_monitor.review.recordings import FileBatch

pytestmark = pytest.mark.unit


def file_batches(log_times: np.ndarray, cuts: np.ndarray) -> list[FileBatch]:
    """One file's messages in batches cut at ``cuts``; each message's bytes its row."""
    rows = np.arange(len(log_times))
    buffer = rows.astype("<u8").tobytes()
    messages = MessageBatch(
        buffer,
        (rows % 3).astype(np.uint16),
        log_times.astype(np.uint64),
        rows * 8,
        rows * 8 + 8,
    )
    bounds = [0, *sorted(set(cuts.tolist())), len(rows)]
    return [
        FileBatch(0, messages.rows(slice(a, b)), {}, {})
        for a, b in itertools.pairwise(bounds)
        if b > a
    ]


def let_out_rows(batches: list[FileBatch]) -> list[int]:
    """The rows of the messages let out, in the order they come."""
    return [
        int.from_bytes(batch.messages.data(k), "little")
        for batch in in_log_time_order(batches)
        for k in range(len(batch.messages))
    ]


@pytest.mark.parametrize("late_ns", [0, REORDER_NS // 2, REORDER_NS])
@pytest.mark.parametrize("seed", range(10))
def test_messages_come_out_as_the_stable_sort_by_log_time(late_ns: int, seed: int) -> None:
    generator = np.random.default_rng(seed)
    count = 2000
    due = np.cumsum(generator.integers(0, 20_000_000, count))  # ties included
    log_times = due + generator.integers(0, late_ns + 1, count) * (generator.random(count) < 0.1)
    cuts = generator.integers(0, count, generator.integers(1, 400))
    rows = let_out_rows(file_batches(log_times, cuts))
    assert rows == np.argsort(log_times, kind="stable").tolist()


def test_a_message_later_than_the_reorder_window_is_refused() -> None:
    log_times = np.array([0, REORDER_NS + 2, 1, 2 * REORDER_NS])
    with pytest.raises(OutOfOrderError, match="REORDER_NS"):
        let_out_rows(file_batches(log_times, np.array([2])))
