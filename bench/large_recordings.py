"""A recording repeated to any size at the speed of zstd: its chunks copied as they are,
each repetition's times shifted, for the review benchmark's 1 GB and 10 GB files.

The base is a file the suite's recorder wrote (``review.write_large``); the result keeps
its chunks, message indexes and compression as they are, so it reads as the recorder's own
file of that length would: per repetition, every chunk decompressed, its messages' log and
publish times, the header stamps of its stamped messages and the times in its overload
events' values shifted by the base's span (whole seconds, so that no string changes
length), its CRC recomputed and recompressed; the start metadata records kept, the
incidents record holding every repetition's incidents, the summary written anew.
"""

from __future__ import annotations

import io
import json
import math
import struct
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from diagnostic_msgs.msg import DiagnosticStatus
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (
    ChunkIndex,
    DataEnd,
    Footer,
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)
from mcap.summary import Summary
from rclpy.serialization import deserialize_message, serialize_message

NS_PER_S = 1_000_000_000
MAGIC = b"\x89MCAP0\r\n"
STAMPED = {
    "geometry_msgs/msg/WrenchStamped",
    "geometry_msgs/msg/Vector3Stamped",
    "diagnostic_msgs/msg/DiagnosticArray",
    "rcl_interfaces/msg/Log",
}
"""Types whose CDR starts with a builtin_interfaces/Time (after the 4-byte encapsulation)."""
EVENT_TYPE = "diagnostic_msgs/msg/DiagnosticStatus"
TIME_KEYS = ("time_s", "start_s", "end_s")
ZSTD_HEAD = 53  # a zstd chunk record's bytes before its compressed records


def repeated(base: Path, target: Path, size_bytes: int) -> int:
    """``base`` repeated into ``target`` until it holds at least ``size_bytes``; the
    repetitions.
    """
    data = base.read_bytes()
    with base.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        assert summary.statistics is not None
        records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    stats = summary.statistics
    span_s = math.ceil((stats.message_end_time - stats.message_start_time) / NS_PER_S) + 1
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    kinds = {
        channel.id: summary.schemas[channel.schema_id].name for channel in summary.channels.values()
    }
    copies = max(1, math.ceil(size_bytes / len(data)))
    compressor = zstandard.ZstdCompressor()
    decompressor = zstandard.ZstdDecompressor()
    indexes: list[ChunkIndex] = []
    with target.open("wb") as out:
        out.write(data[: chunks[0].chunk_start_offset])  # magic, header, start metadata
        for copy in range(copies):
            shift_s = copy * span_s
            for chunk in chunks:
                indexes.append(
                    _chunk_copy(data, chunk, out, shift_s, kinds, compressor, decompressor)
                )
        incidents = _incidents(records.get("incidents", {}), copies, span_s)
        metadata_index = _metadata_indexes(summary, data, chunks[0].chunk_start_offset)
        metadata_index.append(_write_record(out, Metadata("incidents", incidents), "incidents"))
        _write(out, DataEnd(0))
        _summary(out, summary, stats, indexes, metadata_index, copies, span_s)
    return copies


def _chunk_copy(  # noqa: PLR0917 (one chunk and the context it is copied in)
    data: bytes,
    chunk: ChunkIndex,
    out: io.BufferedWriter,
    shift_s: int,
    kinds: dict[int, str],
    compressor: zstandard.ZstdCompressor,
    decompressor: zstandard.ZstdDecompressor,
) -> ChunkIndex:
    """One chunk and its message indexes written ``shift_s`` later; its index."""
    at = chunk.chunk_start_offset
    index_bytes = data[
        at + chunk.chunk_length : at + chunk.chunk_length + chunk.message_index_length
    ]
    start = out.tell()
    if shift_s == 0:
        out.write(data[at : at + chunk.chunk_length])
        out.write(index_bytes)
        return _moved(chunk, start, chunk.chunk_length)
    shift_ns = shift_s * NS_PER_S
    assert chunk.compression == "zstd"
    records = bytearray(decompressor.decompress(data[at + ZSTD_HEAD : at + chunk.chunk_length]))
    entries = _index_entries(index_bytes)
    _shift_messages(records, entries, shift_ns, shift_s, kinds)
    compressed = compressor.compress(bytes(records))
    head = struct.pack(
        "<BQQQQII4sQ",
        Opcode.CHUNK,
        ZSTD_HEAD - 9 + len(compressed),
        chunk.message_start_time + shift_ns,
        chunk.message_end_time + shift_ns,
        len(records),
        zlib.crc32(records),
        4,
        b"zstd",
        len(compressed),
    )
    out.write(head)
    out.write(compressed)
    out.write(_shifted_indexes(index_bytes, shift_ns))
    moved = _moved(chunk, start, len(head) + len(compressed))
    moved.message_start_time += shift_ns
    moved.message_end_time += shift_ns
    moved.compressed_size = len(compressed)
    return moved


def _moved(chunk: ChunkIndex, start: int, length: int) -> ChunkIndex:
    """``chunk``'s index for its copy at byte ``start`` (its message indexes after it)."""
    return ChunkIndex(
        message_start_time=chunk.message_start_time,
        message_end_time=chunk.message_end_time,
        chunk_start_offset=start,
        chunk_length=length,
        message_index_offsets={
            channel: start + length + (offset - chunk.chunk_start_offset - chunk.chunk_length)
            for channel, offset in chunk.message_index_offsets.items()
        },
        message_index_length=chunk.message_index_length,
        compression=chunk.compression,
        compressed_size=chunk.compressed_size,
        uncompressed_size=chunk.uncompressed_size,
    )


def _index_entries(index_bytes: bytes) -> list[tuple[int, np.ndarray]]:
    """Each message index record's channel and (log time, offset) pairs."""
    found, at = [], 0
    while at < len(index_bytes):
        opcode, length = struct.unpack_from("<BQ", index_bytes, at)
        assert opcode == Opcode.MESSAGE_INDEX
        channel, pairs = struct.unpack_from("<HI", index_bytes, at + 9)
        entries = np.frombuffer(index_bytes, "<u8", pairs // 8, at + 15).reshape(-1, 2)
        found.append((channel, entries))
        at += 9 + length
    return found


def _shifted_indexes(index_bytes: bytes, shift_ns: int) -> bytes:
    shifted, at = bytearray(index_bytes), 0
    while at < len(shifted):
        _, length = struct.unpack_from("<BQ", shifted, at)
        _, pairs = struct.unpack_from("<HI", shifted, at + 9)
        entries = np.ndarray((pairs // 16, 2), "<u8", shifted, at + 15)
        entries[:, 0] += np.uint64(shift_ns)
        at += 9 + length
    return bytes(shifted)


def _shift_messages(
    records: bytearray,
    entries: list[tuple[int, np.ndarray]],
    shift_ns: int,
    shift_s: int,
    kinds: dict[int, str],
) -> None:
    """The messages of a chunk's records, their times ``shift_s`` later, in place."""
    for channel, pairs in entries:
        offsets = pairs[:, 1].astype(np.int64)
        for field in (15, 23):  # log time, publish time: after the head, channel, sequence
            view = np.ndarray((len(records) - 7,), "<u8", records, 0, (1,))
            view[offsets + field] += np.uint64(shift_ns)
        kind = kinds[channel]
        if kind in STAMPED:
            seconds = np.ndarray((len(records) - 3,), "<i4", records, 0, (1,))
            seconds[offsets + 9 + 22 + 4] += np.int32(shift_s)
        elif kind == EVENT_TYPE:
            for offset in offsets.tolist():
                _shift_event(records, offset, shift_s)


def _shift_event(records: bytearray, offset: int, shift_s: int) -> None:
    (length,) = struct.unpack_from("<Q", records, offset + 1)
    begin, end = offset + 9 + 22, offset + 9 + length
    status = deserialize_message(bytes(records[begin:end]), DiagnosticStatus)
    for kv in status.values:
        if kv.key in TIME_KEYS and kv.value:
            kv.value = f"{float(kv.value) + shift_s:.6f}"
    again = bytes(serialize_message(status))
    assert len(again) == end - begin, "a shifted time changed the event's length"
    records[begin:end] = again


def _incidents(base: dict[str, str], copies: int, span_s: int) -> dict[str, str]:
    """The incidents record of ``copies`` repetitions of the base's."""
    incidents = [json.loads(text) for _, text in sorted(base.items())]
    found: dict[str, str] = {}
    for copy in range(copies):
        for incident in incidents:
            shifted = incident | {
                key: incident[key] + copy * span_s for key in TIME_KEYS if incident.get(key)
            }
            found[f"{len(found):08d}"] = json.dumps(shifted)
    return found


def _metadata_indexes(summary: Summary, data: bytes, before: int) -> list[MetadataIndex]:
    """The base's metadata indexes of the records before its first chunk."""
    return [index for index in summary.metadata_indexes if index.offset < before]


def _write(out: io.BufferedWriter, record: object) -> int:
    builder = RecordBuilder()
    record.write(builder)  # type: ignore[attr-defined]
    start = out.tell()
    data = builder.end()  # type: ignore[no-untyped-call]
    out.write(data)
    return start


def _write_record(out: io.BufferedWriter, record: Metadata, name: str) -> MetadataIndex:
    builder = RecordBuilder()
    record.write(builder)
    data = builder.end()  # type: ignore[no-untyped-call]
    start = out.tell()
    out.write(data)
    return MetadataIndex(offset=start, length=len(data), name=name)


def _summary(  # noqa: PLR0917 (the parts of the summary)
    out: io.BufferedWriter,
    summary: Summary,
    stats: Statistics,
    chunks: list[ChunkIndex],
    metadata: list[MetadataIndex],
    copies: int,
    span_s: int,
) -> None:
    """The summary section and the footer, as mcap's writer lays them out."""
    summary_start = out.tell()
    builder = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: int, records: Sequence[Any]) -> None:
        start = builder.count
        for record in records:
            record.write(builder)
        if records:
            offsets.append(SummaryOffset(opcode, summary_start + start, builder.count - start))

    group(Opcode.SCHEMA, list(summary.schemas.values()))
    group(Opcode.CHANNEL, list(summary.channels.values()))
    group(
        Opcode.STATISTICS,
        [
            Statistics(
                attachment_count=0,
                channel_count=stats.channel_count,
                channel_message_counts={
                    k: v * copies for k, v in stats.channel_message_counts.items()
                },
                chunk_count=len(chunks),
                message_count=stats.message_count * copies,
                message_end_time=stats.message_end_time + (copies - 1) * span_s * NS_PER_S,
                message_start_time=stats.message_start_time,
                metadata_count=len(metadata),
                schema_count=stats.schema_count,
            )
        ],
    )
    group(Opcode.METADATA_INDEX, metadata)
    group(Opcode.CHUNK_INDEX, chunks)
    offset_start = summary_start + builder.count
    for summary_offset in offsets:
        summary_offset.write(builder)
    body = builder.end()  # type: ignore[no-untyped-call]
    footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start)
    crc = zlib.crc32(footer_head, zlib.crc32(body))
    out.write(body)
    _write(out, Footer(summary_start, offset_start, crc))
    out.write(MAGIC)
