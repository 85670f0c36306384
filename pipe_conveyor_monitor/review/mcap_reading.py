"""Reading the messages of one MCAP file fast enough for a day of recording.

The supervisor closes a chunk at every flush (half a second of data, a few kB), so a day is
hundreds of thousands of chunks. mcap's own indexed reader re-scans its chunk index for every
chunk and orders messages in a Python heap: hours for a gigabyte. Here a finished file's
summary is read once (:class:`FileIndex`); a whole file is read linearly; a time window reads
only the chunks whose time range meets it, found by bisection. Records are taken apart with
``struct`` (mcap's record classes only for the rare schema and channel records), chunks
decompressed with zstandard or lz4, as the MCAP specification lays them out. Messages
come out in file order, which is the order the recorder took them in; :func:`in_log_time_order`
mends the small inversions between threads.
"""

from __future__ import annotations

import bisect
import dataclasses
import heapq
import io
import struct
from collections.abc import Iterable, Iterator
from typing import BinaryIO

import lz4.frame  # type: ignore[import-untyped]  # mcap depends on it
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, ChunkIndex, Metadata, Schema
from mcap.stream_reader import StreamReader

__all__ = [
    "DAMAGE",
    "FileIndex",
    "Found",
    "in_log_time_order",
    "linear_messages",
    "window_messages",
]

DAMAGE = (McapError, EOFError, ValueError, KeyError, struct.error, zstandard.ZstdError)
"""What reading a cut or corrupted file raises."""
REORDER_NS = 500_000_000
"""How far out of log-time order the recorder can write a message (threads racing)."""

Found = tuple[Channel, Schema | None, int, bytes]
"""A message: its channel, its schema, its log time (ns), its bytes."""
MAGIC = b"\x89MCAP0\r\n"
RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
SKIPPED = frozenset({Opcode.MESSAGE_INDEX, Opcode.HEADER, Opcode.ATTACHMENT, Opcode.METADATA})


@dataclasses.dataclass(frozen=True)
class FileIndex:
    """A finished file's summary: channels, schemas, metadata records, the span of log times
    (None: no messages), and its chunks sorted by start time.
    """

    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    metadata: dict[str, dict[str, str]]
    span_ns: tuple[int, int] | None
    chunks: list[ChunkIndex]
    starts: list[int]
    longest_chunk_ns: int

    @classmethod
    def read(cls, stream: BinaryIO) -> FileIndex | None:
        """The index of a finished file; None if it has no summary."""
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None:
            return None
        metadata = {}
        for index in summary.metadata_indexes:
            stream.seek(index.offset)
            record = next(iter(StreamReader(stream, skip_magic=True).records))
            if isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
        stats = summary.statistics
        chunks = sorted(summary.chunk_indexes, key=lambda c: c.message_start_time)
        return cls(
            channels=dict(summary.channels),
            schemas=dict(summary.schemas),
            metadata=metadata,
            span_ns=(stats.message_start_time, stats.message_end_time)
            if stats is not None and stats.message_count
            else None,
            chunks=chunks,
            starts=[c.message_start_time for c in chunks],
            longest_chunk_ns=max(
                (c.message_end_time - c.message_start_time for c in chunks), default=0
            ),
        )


def linear_messages(stream: BinaryIO) -> Iterator[Found]:
    """Every message in file order, from the start, up to the data section's end or the
    first damage (raised: one of DAMAGE).
    """
    stream.seek(len(MAGIC))
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    while True:
        head = stream.read(RECORD_HEAD.size)
        if len(head) < RECORD_HEAD.size:
            raise EOFError("")
        opcode, length = RECORD_HEAD.unpack(head)
        if opcode in SKIPPED:
            stream.seek(length, 1)
            continue
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            return
        content = stream.read(length)
        if len(content) < length:
            raise EOFError("")
        if opcode == Opcode.CHUNK:
            yield from _records(_chunk_records(content), schemas, channels)
        else:
            yield from _records(bytes(head) + content, schemas, channels)


def window_messages(
    stream: BinaryIO, index: FileIndex, start_ns: int, end_ns: int
) -> Iterator[Found]:
    """The messages logged in [start_ns, end_ns), in file order, from the chunks that hold
    them.
    """
    schemas, channels = dict(index.schemas), dict(index.channels)
    first = bisect.bisect_left(index.starts, start_ns - index.longest_chunk_ns)
    last = bisect.bisect_left(index.starts, end_ns)
    for chunk_index in index.chunks[first:last]:
        if chunk_index.message_end_time < start_ns:
            continue
        stream.seek(chunk_index.chunk_start_offset + RECORD_HEAD.size)
        content = stream.read(chunk_index.chunk_length - RECORD_HEAD.size)
        for found in _records(_chunk_records(content), schemas, channels):
            if start_ns <= found[2] < end_ns:
                yield found


def _chunk_records(content: bytes) -> bytes:
    """The records inside a chunk record's content, decompressed."""
    _, _, uncompressed_size, _, name_length = CHUNK_HEAD.unpack_from(content)
    at = CHUNK_HEAD.size
    compression = content[at : at + name_length].decode()
    at += name_length
    (data_length,) = struct.unpack_from("<Q", content, at)
    data = content[at + 8 : at + 8 + data_length]
    if compression == "zstd":
        return bytes(zstandard.ZstdDecompressor().decompress(data, uncompressed_size))
    if compression == "lz4":
        return bytes(lz4.frame.decompress(data))
    if compression == "":
        return bytes(data)
    raise McapError(f"chunk compressed with {compression!r}, which this reader does not know")


def _records(
    data: bytes, schemas: dict[int, Schema], channels: dict[int, Channel]
) -> Iterator[Found]:
    """The messages among the records in ``data``, learning schemas and channels."""
    at, end = 0, len(data)
    while at < end:
        opcode, length = RECORD_HEAD.unpack_from(data, at)
        body = at + RECORD_HEAD.size
        at = body + length
        if at > end:
            raise EOFError("")
        if opcode == Opcode.MESSAGE:
            channel_id, _, log_time, _ = MESSAGE_HEAD.unpack_from(data, body)
            channel = channels[channel_id]
            yield (
                channel,
                schemas.get(channel.schema_id),
                log_time,
                data[body + MESSAGE_HEAD.size : at],
            )
        elif opcode == Opcode.SCHEMA:
            schema = Schema.read(ReadDataStream(io.BytesIO(data[body:at])))
            schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = Channel.read(ReadDataStream(io.BytesIO(data[body:at])))
            channels[channel.id] = channel


def in_log_time_order(found: Iterable[Found]) -> Iterator[Found]:
    """``found`` in log-time order, given that no message is more than REORDER_NS out of it."""
    pending: list[tuple[int, int, Found]] = []
    for count, item in enumerate(found):
        log_time = item[2]
        heapq.heappush(pending, (log_time, count, item))
        while pending[0][0] < log_time - REORDER_NS:
            yield heapq.heappop(pending)[2]
    while pending:
        yield heapq.heappop(pending)[2]
