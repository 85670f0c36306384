"""The summary as review reads it: the chunk table in columns is the summary mcap's own
reader gives, read again a part at a time (or held whole where its chunks are not listed in
file and time order), a part that changed since named as damage; a large metadata record
left in its file reads as one held.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pipe_conveyor_monitor.review import mcap_reading
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.incidents import INCIDENTS_RECORD
from pipe_conveyor_monitor.review.mcap_reading import (
    ChunkTable,
    ChunkWindows,
    DamagedRecordError,
    FileIndex,
    StoredMetadata,
    read_index,
)
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.report import review

pytestmark = pytest.mark.ros


def mcap_chunk_indexes(path: Path) -> list[tuple[int, int, int, int, int, int]]:
    """Each chunk index as mcap's reader reads it: times, place, lengths, where it is."""
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return sorted(
        (
            c.message_start_time,
            c.message_end_time,
            c.chunk_start_offset,
            c.chunk_length,
            c.message_index_length,
            min(c.message_index_offsets.values(), default=0),
        )
        for c in summary.chunk_indexes
    )


def table_of(path: Path, chunks: ChunkTable) -> list[tuple[int, int, int, int, int, int]]:
    ends = chunks.end_ns(slice(0, len(chunks)))
    rows = []
    for row in range(len(chunks)):
        index_at = chunks.summary_at + int(chunks.index_at[row])
        with path.open("rb") as stream:  # the chunk index record the row says it came from
            stream.seek(index_at)
            assert stream.read(1) == b"\x08"
        offset, length = int(chunks.offset[row]), int(chunks.length[row])
        first_index = offset + length if int(chunks.index_length[row]) else 0
        rows.append(
            (
                int(chunks.start_ns[row]),
                int(ends[row]),
                offset,
                length,
                int(chunks.index_length[row]),
                first_index,
            )
        )
    return rows


def table_rows(path: Path) -> list[tuple[int, int, int, int, int, int]]:
    with path.open("rb") as stream:
        index = read_index(stream, path.stat().st_size)
    assert index is not None
    rows = []
    with path.open("rb") as stream:
        for chunks in index.chunks.tables(stream, path.stat().st_size):
            rows += table_of(path, chunks)
    return sorted(rows)


def index_of(path: Path) -> FileIndex:
    with path.open("rb") as stream:
        index = read_index(stream, path.stat().st_size)
    assert index is not None
    return index


def three_channels(
    path: Path, compression: CompressionType = CompressionType.ZSTD, log_time: int = 1000
) -> Path:
    """600 steps of ``log_time`` ns (a function of the step) on three channels, in chunks of
    one, two or three channels: chunk index records of three lengths.
    """
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=200, compression=compression)
        writer.start()
        schema = writer.register_schema("s", "jsonschema", b"{}")
        channels = [writer.register_channel(f"/t{k}", "json", schema) for k in range(3)]
        for n in range(600):
            for k, channel in enumerate(channels):
                if n % (k + 1) == 0:
                    time = n * log_time + k if log_time else (n % 97) * 1000 + k
                    writer.add_message(channel, time, b"{}" * (n % 7), time)
        writer.finish()  # type: ignore[no-untyped-call]
    return path


@pytest.mark.parametrize(
    "compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE]
)
def test_the_chunk_table_is_the_summary_mcap_reads(
    tmp_path: Path, compression: CompressionType
) -> None:
    path = three_channels(tmp_path / "channels.mcap", compression)
    expected = mcap_chunk_indexes(path)
    assert len({e[4] for e in expected}) > 1
    assert len(expected) > 100
    assert table_rows(path) == expected


def test_a_summary_read_in_many_parts_lists_every_chunk_once_in_file_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = three_channels(tmp_path / "channels.mcap")
    monkeypatch.setattr(mcap_reading, "SECTION_BLOCK_BYTES", 2048)
    listing = index_of(path).chunks
    assert listing.held is None
    assert len(listing.parts) >= 4
    assert len(listing) == len(mcap_chunk_indexes(path))
    assert table_rows(path) == mcap_chunk_indexes(path)
    with path.open("rb") as stream:
        offsets = [int(o) for t in listing.tables(stream, path.stat().st_size) for o in t.offset]
    assert offsets == sorted(set(offsets))


def test_chunks_listed_out_of_time_order_are_held_whole_and_read_in_file_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = three_channels(tmp_path / "stepped_back.mcap", log_time=0)  # time steps back
    monkeypatch.setattr(mcap_reading, "SECTION_BLOCK_BYTES", 2048)
    listing = index_of(path).chunks
    assert listing.held is not None
    assert table_rows(path) == mcap_chunk_indexes(path)
    size = path.stat().st_size
    with path.open("rb") as stream:
        whole = [int(o) for t in listing.tables(stream, size) for o in t.offset]
        window = list(listing.tables(stream, size, 20_000, 40_000))
    assert whole == sorted(whole)
    starts = [int(s) for t in window for s in t.start_ns]
    assert starts == sorted(starts)
    meets = [c for c in mcap_chunk_indexes(path) if c[0] < 40_000 and c[1] >= 20_000]
    assert sum(len(t) for t in window) == len(meets) > 0


def test_a_chunk_is_read_for_the_windows_it_meets_and_no_other(tmp_path: Path) -> None:
    path = three_channels(tmp_path / "channels.mcap")
    chosen = random.Random(20261225)
    windows = [(a, a + chosen.randrange(0, 3000)) for a in chosen.sample(range(-5000, 620_000), 40)]
    listing = index_of(path).chunks
    with path.open("rb") as stream:
        tables = list(listing.tables(stream, path.stat().st_size, windows=ChunkWindows(windows)))
    read = [
        (int(t.start_ns[k]), int(t.end_ns(slice(k, k + 1))[0]))
        for t in tables
        for k in range(len(t))
    ]
    every = [(c[0], c[1]) for c in mcap_chunk_indexes(path)]
    assert read == [c for c in every if any(c[0] < b and c[1] >= max(a, 0) for a, b in windows)]
    assert 0 < len(read) < len(every)


def test_a_summary_that_changed_since_it_was_read_is_named_as_damage(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    changed = tmp_path / "changed.mcap"
    changed.write_bytes(feed_steps_recording[0].read_bytes())
    recordings = Recordings([changed])
    assert recordings.span_ns() is not None  # the summary read: the parts' places kept
    listing = index_of(changed).chunks
    (part, *_) = listing.parts
    data = bytearray(changed.read_bytes())
    data[part.at + 20] ^= 0xFF  # inside the first chunk index record's first log time
    changed.write_bytes(bytes(data))
    with changed.open("rb") as stream, pytest.raises(DamagedRecordError) as caught:
        next(listing.tables(stream, len(data)))
    assert caught.value.offset == part.at
    assert "the summary section changed since it was read" in caught.value.reason
    with pytest.raises(ReviewError) as refused:  # its one part: no chunk left to read
        review(recordings)
    assert str(refused.value).endswith(
        f"skipped: changed.mcap: damage at byte {part.at}: "
        "the summary section changed since it was read"
    )


def test_a_metadata_record_left_in_its_file_reads_as_one_held(
    feed_steps_recording: list[Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    held = review(Recordings(feed_steps_recording))
    with monkeypatch.context() as patch:
        patch.setattr(mcap_reading, "HELD_METADATA_BYTES", 0)
        recordings = Recordings(feed_steps_recording)
        stored = review(recordings)
        finished = [f for f in recordings.files if INCIDENTS_RECORD in f.metadata]
        assert finished
        assert all(isinstance(f.metadata[INCIDENTS_RECORD], StoredMetadata) for f in finished)
    assert "incidents (0)" not in held.as_text()
    assert stored.as_text() == held.as_text()
    assert json.dumps(stored.as_json()) == json.dumps(held.as_json())


def test_a_stored_record_gives_what_mcap_reads(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "metadata.mcap"
    entries = {f"{k:05d}": json.dumps({"n": k, "text": "é" * (k % 5)}) for k in range(2000)}
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        writer.add_metadata("big", entries)
        writer.add_metadata("small", {"a": "1"})
        writer.finish()  # type: ignore[no-untyped-call]
    monkeypatch.setattr(mcap_reading, "HELD_METADATA_BYTES", 1000)
    with path.open("rb") as stream:
        index = read_index(stream, path.stat().st_size, path)
    assert index is not None
    metadata = index.metadata
    assert isinstance(metadata["big"], StoredMetadata)
    assert metadata["small"] == {"a": "1"}
    assert list(metadata["big"].items()) == list(entries.items())
    assert metadata["big"]["00017"] == entries["00017"]
    assert len(metadata["big"]) == 2000


def test_a_damaged_large_record_is_named_as_mcap_names_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "metadata.mcap"
    entries = {f"{k:05d}": "x" * 40 for k in range(100)}
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        writer.add_metadata("big", entries)
        writer.finish()  # type: ignore[no-untyped-call]
    data = bytearray(path.read_bytes())
    at = data.index(b"00042") - 4  # the key's length: past the record's end
    data[at : at + 4] = (10**6).to_bytes(4, "little")
    path.write_bytes(bytes(data))

    def damage() -> str:
        with path.open("rb") as stream, pytest.raises(mcap_reading.DamagedRecordError) as caught:
            read_index(stream, path.stat().st_size, path)
        return str(caught.value)

    held = damage()
    monkeypatch.setattr(mcap_reading, "HELD_METADATA_BYTES", 1000)
    assert damage() == held
    assert "metadata record unreadable" in held
