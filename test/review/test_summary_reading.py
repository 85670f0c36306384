"""The summary as review reads it: the chunk table in columns is the summary mcap's own
reader gives, and a large metadata record left in its file reads as one held.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pipe_conveyor_monitor.review import mcap_reading
from pipe_conveyor_monitor.review.incidents import INCIDENTS_RECORD
from pipe_conveyor_monitor.review.mcap_reading import StoredMetadata, read_index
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


def table_rows(path: Path) -> list[tuple[int, int, int, int, int, int]]:
    with path.open("rb") as stream:
        index = read_index(stream, path.stat().st_size)
    assert index is not None
    chunks = index.chunks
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
    return sorted(rows)


@pytest.mark.parametrize(
    "compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE]
)
def test_the_chunk_table_is_the_summary_mcap_reads(
    tmp_path: Path, compression: CompressionType
) -> None:
    path = tmp_path / "channels.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=200, compression=compression)
        writer.start()
        schema = writer.register_schema("s", "jsonschema", b"{}")
        channels = [writer.register_channel(f"/t{k}", "json", schema) for k in range(3)]
        for n in range(600):  # chunks of one, two or three channels: index records of three lengths
            for k, channel in enumerate(channels):
                if n % (k + 1) == 0:
                    writer.add_message(channel, n * 1000 + k, b"{}" * (n % 7), n * 1000 + k)
        writer.finish()  # type: ignore[no-untyped-call]
    expected = mcap_chunk_indexes(path)
    assert len({e[4] for e in expected}) > 1
    assert len(expected) > 100
    assert table_rows(path) == expected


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
