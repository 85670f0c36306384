"""A file read in columns holds at most two blocks of chunks however long it is: the one
whose batch the caller holds and the next; a read the caller abandons ends its reader.
"""

from __future__ import annotations

import threading
from collections.abc import Generator, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from pipe_conveyor_monitor.review import chunk_batches
from pipe_conveyor_monitor.review.chunk_batches import (
    BLOCKS_IN_FLIGHT,
    MessageBatch,
    indexed_batches,
)
from pipe_conveyor_monitor.review.mcap_reading import DamageLog, read_index

pytestmark = pytest.mark.ros

SMALL_BLOCK_BYTES = 16 * 1024


def started_blocks(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Blocks of SMALL_BLOCK_BYTES from now on; the list grows by one as each is started."""
    started: list[int] = []
    decompressed = chunk_batches._decompressed_block

    def counted(*arguments: Any) -> Any:
        started.append(len(started))
        return decompressed(*arguments)

    monkeypatch.setattr(chunk_batches, "BLOCK_BYTES", SMALL_BLOCK_BYTES)
    monkeypatch.setattr(chunk_batches, "_decompressed_block", counted)
    return started


@contextmanager
def batches_of(recording: Path) -> Iterator[Generator[MessageBatch, None, None]]:
    """The finished ``recording``'s batches, read in columns while the context is open."""
    with recording.open("rb") as stream:
        size = recording.stat().st_size
        index = read_index(stream, size)
        assert index is not None
        yield indexed_batches(stream, size, index, DamageLog())


def test_while_the_caller_holds_a_batch_the_reader_starts_at_most_one_more_block(
    feed_steps_recording: list[Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    (recording,) = feed_steps_recording
    started = started_blocks(monkeypatch)
    held = 0
    with batches_of(recording) as batches:
        for batch in batches:
            assert len(batch)
            held += 1
            assert len(started) <= held + BLOCKS_IN_FLIGHT - 1
    assert held > 4 * BLOCKS_IN_FLIGHT  # the file is many blocks long
    assert len(started) >= held


def test_a_read_abandoned_after_its_first_batch_ends_its_reader(
    feed_steps_recording: list[Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    (recording,) = feed_steps_recording
    started = started_blocks(monkeypatch)
    with batches_of(recording) as batches:
        next(batches)
        batches.close()
    assert not [t for t in threading.enumerate() if t.name == "mcap-blocks"]
    assert len(started) <= BLOCKS_IN_FLIGHT
