"""The report read in columns, a block of chunks at a time, is byte for byte the report read
one message at a time (text and JSON), on a whole recording, its split parts, a file cut
short, a chunk whose bytes or CRC are damaged; a topic's usual interval, from a histogram
past 2000 intervals, is the exact one to the histogram's width.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_files import chunk_offsets, flipped_chunk, split_at

from pipe_conveyor_monitor.review import chunk_batches
from pipe_conveyor_monitor.review.batch_order import OutOfOrderError, messages_in_order
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.report import review
from pipe_conveyor_monitor.review.topic_census import TopicStats

pytestmark = pytest.mark.ros


def reports(files: list[Path], monkeypatch: pytest.MonkeyPatch) -> tuple[str, str]:
    """The report of ``files`` as text and JSON, read in columns and message by message."""
    columns = review(Recordings(files))
    with monkeypatch.context() as patch:

        def no_columns(*_: object, **__: object) -> None:
            raise OutOfOrderError("read message by message")

        patch.setattr(Recordings, "batches", no_columns)
        messages = review(Recordings(files))
    return (
        columns.as_text() + json.dumps(columns.as_json()),
        messages.as_text() + json.dumps(messages.as_json()),
    )


def test_a_whole_recording_reads_the_same_in_columns(
    feed_steps_recording: list[Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    in_columns, by_message = reports(feed_steps_recording, monkeypatch)
    assert "incidents (0)" not in in_columns
    assert in_columns == by_message


def test_split_parts_read_the_same_in_columns(
    feed_steps_recording: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (recording,) = feed_steps_recording
    summary = Recordings([recording]).span_ns()
    parts = split_at(recording, (summary[0] + summary[1]) // 2, tmp_path)
    in_columns, by_message = reports(parts, monkeypatch)
    assert "_part1.mcap" in in_columns
    assert in_columns == by_message


def test_a_file_cut_short_reads_the_same_in_columns(
    feed_steps_recording: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (recording,) = feed_steps_recording
    cut = tmp_path / "killed.mcap"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) * 6 // 10])
    in_columns, by_message = reports([cut], monkeypatch)
    assert "unfinished: read until the last record is cut short" in in_columns
    assert in_columns == by_message


def test_a_chunk_with_flipped_bytes_reads_the_same_in_columns(
    feed_steps_recording: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (recording,) = feed_steps_recording
    damaged, _, offset, _ = flipped_chunk(recording, tmp_path)
    in_columns, by_message = reports([damaged], monkeypatch)
    assert f"DAMAGED chunk at byte {offset} skipped" in in_columns
    assert in_columns == by_message


def test_a_chunk_whose_crc_does_not_match_is_named_by_its_offset(
    feed_steps_recording: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (recording,) = feed_steps_recording
    offset = chunk_offsets(recording)[3]
    data = bytearray(recording.read_bytes())
    crc_at = offset + 9 + 8 * 3  # record head, start, end, uncompressed size
    (crc,) = struct.unpack_from("<I", data, crc_at)
    struct.pack_into("<I", data, crc_at, crc ^ 1)
    damaged = tmp_path / "crc.mcap"
    damaged.write_bytes(bytes(data))
    in_columns, by_message = reports([damaged], monkeypatch)
    assert f"DAMAGED chunk at byte {offset} skipped (" in in_columns
    assert "the chunk's CRC does not match" in in_columns
    assert in_columns == by_message


def index_entries_at(recording: Path, chunk: int) -> tuple[int, int]:
    """Where the first two entries' offsets lie in the first message index record after
    the ``chunk``-th chunk (the CRCs cover chunks, not their indexes).
    """
    with recording.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    index = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[chunk]
    record = min(index.message_index_offsets.values())
    first = record + 9 + 2 + 4 + 8  # record head, channel id, entries' length, log time
    return first, first + 16


@pytest.mark.parametrize(
    ("how", "named"),
    [
        ("the byte after a record's start", lambda first, second: second + 1),
        ("a place past its chunk's end", lambda first, second: second + 2**40),
        ("an offset past 2^63", lambda first, second: second + 2**63),
        ("one record twice", lambda first, second: first),
    ],
)
def test_a_message_index_that_misleads_is_not_believed(
    feed_steps_recording: list[Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    how: str,
    named: Callable[[int, int], int],
) -> None:
    (recording,) = feed_steps_recording
    monkeypatch.setattr(chunk_batches, "BLOCK_BYTES", 1)  # a chunk a block: the first holds
    data = bytearray(recording.read_bytes())  # the channels, the one misled only messages
    first_at, second_at = index_entries_at(recording, 3)
    (first,), (second,) = (
        struct.unpack_from("<Q", data, first_at),
        struct.unpack_from("<Q", data, second_at),
    )
    struct.pack_into("<Q", data, second_at, named(first, second) % 2**64)
    misled = tmp_path / "misled.mcap"
    misled.write_bytes(bytes(data))
    in_columns = [
        (m.topic, m.log_time_ns, bytes(m.data)) for m in messages_in_order(Recordings([misled]))
    ]
    assert in_columns == messages_read_one_by_one(misled), how
    assert in_columns == messages_read_one_by_one(recording), how


def messages_read_one_by_one(recording: Path) -> list[tuple[str, int, bytes]]:
    """Every message of ``recording`` (topic, log time, bytes) as the reader that takes
    them one at a time from each chunk's records gives them.
    """
    return [(m.topic, m.log_time_ns, bytes(m.data)) for m in Recordings([recording]).messages()]


@pytest.mark.parametrize("count", [1500, 50_000])
def test_the_usual_interval_is_the_90th_percentile_of_all_intervals(count: int) -> None:
    rng = np.random.default_rng(7)
    times = np.cumsum(rng.integers(1_000_000, 30_000_000, count)).astype(np.int64)
    stats = TopicStats("/belt/lateral_force", "geometry_msgs/msg/WrenchStamped")
    for part in np.array_split(times, 7):
        stats.take(part)
    intervals = np.sort(np.diff(times) / 1e9)
    exact = float(np.quantile(intervals, 0.9, method="weibull"))  # statistics' "exclusive"
    assert stats.count == count
    assert (stats.first_ns, stats.last_ns) == (int(times[0]), int(times[-1]))
    assert stats.usual_interval_s() == pytest.approx(exact, rel=2**-11)
