"""Reading the messages of one MCAP file fast enough for a day of recording, and safely
whatever the file holds.

The supervisor closes a chunk at every flush (half a second of data, a few kB), so a day is
hundreds of thousands of chunks. mcap's own indexed reader re-scans its chunk index for every
chunk and orders messages in a Python heap: hours for a gigabyte. Here a finished file's
summary is read once (:func:`read_index`); its messages come from the chunks the summary
lists (a time window: only those whose time range meets it, found by bisection); a file
without a usable summary is read linearly. Records are taken apart with ``struct`` (mcap's
record classes for the rare schema, channel and summary records), as the MCAP specification
lays them out. Messages come out in file order, which is the order the recorder took them
in; :func:`in_log_time_order` mends the small inversions between threads.

Nothing a file claims is trusted: every length is checked against what is left of the file
before it is read, a chunk's declared size against :data:`MAX_CHUNK_BYTES` before it is
decompressed (and the decompression is capped at that size), every chunk's CRC is checked.
A damaged chunk is skipped, named in the :class:`DamageLog` with its offset, its span of log
times and the number of messages it held (from its message indexes), and reading goes on with
the next one; damage to the records between chunks ends a linear read there
(:class:`DamagedRecordError`).
"""

from __future__ import annotations

import bisect
import dataclasses
import heapq
import io
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from typing import BinaryIO, TypeVar

import lz4.frame  # type: ignore[import-untyped]  # mcap depends on it
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Metadata, MetadataIndex, Schema, Statistics

__all__ = [
    "MAX_CHUNK_BYTES",
    "DamageLog",
    "DamagedRecordError",
    "FileIndex",
    "Found",
    "LostChunk",
    "in_log_time_order",
    "indexed_messages",
    "linear_messages",
    "read_index",
]

MAX_CHUNK_BYTES = 64 * 1024 * 1024
"""The largest chunk (decompressed) and metadata record this reader takes; the recorder
writes 1 MiB chunks, rosbag2 about as much. A larger one is damage, never an allocation."""
MAX_SUMMARY_BYTES = 256 * 1024 * 1024
"""The largest summary section read (a year of half-second chunks is under 200 MB)."""
REORDER_NS = 500_000_000
"""How far out of log-time order the recorder can write a message (threads racing)."""

Found = tuple[Channel, Schema | None, int, bytes]
"""A message: its channel, its schema, its log time (ns), its bytes."""
MAGIC = b"\x89MCAP0\r\n"
RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
MESSAGE_INDEX_HEAD = struct.Struct("<HI")  # channel id, length of the (time, offset) pairs
FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offsets start, crc
FOOTER_LENGTH = 20
MESSAGE_INDEX_ENTRY_BYTES = 16
KNOWN_OPCODES = frozenset(int(op) for op in Opcode)
R = TypeVar("R")


class DamagedRecordError(Exception):
    """A record that cannot be read: where it starts (byte offset), why, and whether it is
    the file's end that cuts it (a recorder stopped while writing it).
    """

    def __init__(self, offset: int, reason: str, *, truncated: bool = False) -> None:
        super().__init__(f"{reason} (the record at byte {offset})")
        self.offset = offset
        self.reason = reason
        self.truncated = truncated


@dataclasses.dataclass(frozen=True)
class LostChunk:
    """A chunk that was skipped: its offset (byte), its span of log times (ns, as its
    header or index says), the messages it held (None: unknown), and why.
    """

    offset: int
    start_ns: int
    end_ns: int
    messages: int | None
    reason: str


@dataclasses.dataclass
class DamageLog:
    """What a read of one file skipped, and the metadata records a linear read met."""

    lost: list[LostChunk] = dataclasses.field(default_factory=list)
    metadata: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)

    def lose(self, chunk: LostChunk) -> None:
        """Note ``chunk`` (once: a file read twice loses the same chunks)."""
        if all(c.offset != chunk.offset for c in self.lost):
            self.lost.append(chunk)


@dataclasses.dataclass(frozen=True)
class FileIndex:
    """A finished file's summary: channels, schemas, metadata records, the span of log times
    (None: no messages), the number of messages, and its chunks sorted by start time.
    """

    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    metadata: dict[str, dict[str, str]]
    span_ns: tuple[int, int] | None
    message_count: int
    chunks: list[ChunkIndex]
    starts: list[int]
    longest_chunk_ns: int


def _parsed(kind: Callable[[ReadDataStream], R], body: bytes, offset: int, name: str) -> R:
    """A record of mcap's classes from its content, or damage (garbage in any field)."""
    try:
        return kind(ReadDataStream(io.BytesIO(body)))
    except Exception as error:  # any garbage: struct, UTF-8, EOF, value errors
        raise DamagedRecordError(offset, f"{name} record unreadable: {error!r}") from None


def _read_at(stream: BinaryIO, size: int, offset: int, length: int, what: str) -> bytes:
    """``length`` bytes at ``offset``, checked against the file's ``size`` first."""
    if offset < 0 or length < 0 or offset > size or length > size - offset:
        raise DamagedRecordError(
            offset,
            f"{what} of {length} bytes past the end of the file ({size} bytes)",
            truncated=0 <= offset <= size,
        )
    stream.seek(offset)
    data = stream.read(length)
    if len(data) < length:  # the file shrank meanwhile
        raise DamagedRecordError(
            offset, f"{what} cut short at byte {offset + len(data)}", truncated=True
        )
    return data


def read_index(stream: BinaryIO, size: int) -> FileIndex | None:
    """The summary of a file of ``size`` bytes; None if it has none (never finished).

    Raises:
        DamagedRecordError: a footer or summary that cannot be used (the file is then read
            linearly).
    """
    section = _summary_section(stream, size)
    if section is None:
        return None
    summary_start, summary = section
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunks: list[ChunkIndex] = []
    metadata_indexes: list[MetadataIndex] = []
    statistics: Statistics | None = None
    for opcode, at, body in _framed(summary, summary_start):
        if opcode == Opcode.SCHEMA:
            schema = _parsed(Schema.read, body, at, "schema")
            schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = _parsed(Channel.read, body, at, "channel")
            channels[channel.id] = channel
        elif opcode == Opcode.CHUNK_INDEX:
            chunks.append(_parsed(ChunkIndex.read, body, at, "chunk index"))
        elif opcode == Opcode.METADATA_INDEX:
            metadata_indexes.append(_parsed(MetadataIndex.read, body, at, "metadata index"))
        elif opcode == Opcode.STATISTICS:
            statistics = _parsed(Statistics.read, body, at, "statistics")
    metadata = {}
    for index in metadata_indexes:
        record = _metadata_at(stream, size, index.offset)
        metadata[record.name] = record.metadata
    chunks.sort(key=lambda c: c.message_start_time)
    count = statistics.message_count if statistics is not None else 0
    return FileIndex(
        channels=channels,
        schemas=schemas,
        metadata=metadata,
        span_ns=(statistics.message_start_time, statistics.message_end_time)
        if statistics is not None and count
        else None,
        message_count=count,
        chunks=chunks,
        starts=[c.message_start_time for c in chunks],
        longest_chunk_ns=max(
            (c.message_end_time - c.message_start_time for c in chunks), default=0
        ),
    )


def _summary_section(stream: BinaryIO, size: int) -> tuple[int, bytes] | None:
    """Where the summary section starts and its bytes, its CRC checked; None without."""
    if size < 2 * len(MAGIC) + FOOTER.size:
        return None
    footer_at = size - len(MAGIC) - FOOTER.size
    tail = _read_at(stream, size, footer_at, FOOTER.size + len(MAGIC), "footer")
    if tail[FOOTER.size :] != MAGIC:
        return None
    opcode, length, summary_start, _, summary_crc = FOOTER.unpack_from(tail)
    if opcode != Opcode.FOOTER or length != FOOTER_LENGTH:
        raise DamagedRecordError(footer_at, "no footer before the closing magic")
    if summary_start == 0:
        return None
    if not len(MAGIC) <= summary_start <= footer_at:
        raise DamagedRecordError(
            footer_at, f"the footer's summary offset {summary_start} is outside the file"
        )
    if footer_at - summary_start > MAX_SUMMARY_BYTES:
        raise DamagedRecordError(summary_start, "a summary section over 256 MiB")
    summary = _read_at(stream, size, summary_start, footer_at - summary_start, "summary section")
    if summary_crc and zlib.crc32(tail[: FOOTER.size - 4], zlib.crc32(summary)) != summary_crc:
        raise DamagedRecordError(summary_start, "the summary section's CRC does not match")
    return summary_start, summary


def _metadata_at(stream: BinaryIO, size: int, offset: int) -> Metadata:
    head = _read_at(stream, size, offset, RECORD_HEAD.size, "metadata record")
    opcode, length = RECORD_HEAD.unpack(head)
    if opcode != Opcode.METADATA or length > MAX_CHUNK_BYTES:
        raise DamagedRecordError(offset, "the metadata index points at no metadata record")
    body = _read_at(stream, size, offset + RECORD_HEAD.size, length, "metadata record")
    return _metadata(body, offset)


def _metadata(body: bytes, offset: int) -> Metadata:
    record: Metadata = _parsed(Metadata.read, body, offset, "metadata")
    record.metadata = {str(k): str(v) for k, v in record.metadata.items()}
    return record


def _framed(data: bytes, base: int) -> Iterator[tuple[int, int, bytes]]:
    """The records in ``data`` (which starts at byte ``base`` of the file): opcode, offset,
    content.
    """
    at, end = 0, len(data)
    while at < end:
        if end - at < RECORD_HEAD.size:
            raise DamagedRecordError(base + at, "a record head cut short")
        opcode, length = RECORD_HEAD.unpack_from(data, at)
        body = at + RECORD_HEAD.size
        if length > end - body:
            raise DamagedRecordError(base + at, f"a record of {length} bytes past its section")
        yield opcode, base + at, data[body : body + length]
        at = body + length


def linear_messages(stream: BinaryIO, size: int, damage: DamageLog) -> Iterator[Found]:
    """Every message in file order, from the start, up to the data section's end; damaged
    chunks skipped into ``damage`` (with the metadata records met), and a damaged record
    between chunks raised (:class:`DamagedRecordError`): nothing after it can be framed.
    """
    at = len(MAGIC)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    skipped = _SkippedChunk(damage)
    while True:
        if at == size:
            raise DamagedRecordError(at, "the file ends before its data end record", truncated=True)
        head = _read_at(stream, size, at, RECORD_HEAD.size, "record head")
        opcode, length = RECORD_HEAD.unpack(head)
        if opcode not in KNOWN_OPCODES and opcode < 0x80:  # 0x80 and up: user records
            raise DamagedRecordError(at, f"no MCAP record (opcode {opcode:#04x})")
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            break
        body_at = at + RECORD_HEAD.size
        if length > size - body_at:
            raise DamagedRecordError(
                at, f"a record of {length} bytes past the end of the file", truncated=True
            )
        if opcode == Opcode.MESSAGE_INDEX:
            skipped.count_index(stream, size, body_at, length)
        else:
            skipped.close()
        if opcode == Opcode.CHUNK:
            yield from _linear_chunk(
                stream, size, at, length=length, schemas=schemas, channels=channels, skipped=skipped
            )
        elif opcode == Opcode.METADATA:
            if length > MAX_CHUNK_BYTES:
                raise DamagedRecordError(at, f"a metadata record claiming {length} bytes")
            record = _metadata(_read_at(stream, size, body_at, length, "metadata"), at)
            damage.metadata[record.name] = record.metadata
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
            if length > MAX_CHUNK_BYTES:
                raise DamagedRecordError(at, f"a record claiming {length} bytes")
            content = _read_at(stream, size, body_at, length, "record")
            yield from _records(head + content, at, schemas, channels)
        at = body_at + length
    skipped.close()


class _SkippedChunk:
    """The chunk a linear read skipped last, while the message indexes after it are
    counted (they say how many messages it held).
    """

    def __init__(self, damage: DamageLog) -> None:
        self.damage = damage
        self._chunk: LostChunk | None = None
        self._messages = 0

    def skip(self, chunk: LostChunk) -> None:
        self.close()
        self._chunk, self._messages = chunk, 0

    def count_index(self, stream: BinaryIO, size: int, body_at: int, length: int) -> None:
        if self._chunk is not None and length >= MESSAGE_INDEX_HEAD.size:
            head = _read_at(stream, size, body_at, MESSAGE_INDEX_HEAD.size, "message index")
            self._messages += MESSAGE_INDEX_HEAD.unpack(head)[1] // MESSAGE_INDEX_ENTRY_BYTES

    def close(self) -> None:
        if self._chunk is not None:
            self.damage.lose(dataclasses.replace(self._chunk, messages=self._messages or None))
            self._chunk = None


def _linear_chunk(
    stream: BinaryIO,
    size: int,
    at: int,
    *,
    length: int,
    schemas: dict[int, Schema],
    channels: dict[int, Channel],
    skipped: _SkippedChunk,
) -> Iterator[Found]:
    """The messages of the chunk record at byte ``at``; a damaged one skipped."""
    body_at = at + RECORD_HEAD.size
    if length > MAX_CHUNK_BYTES + 1024:
        head = _read_at(stream, size, body_at, min(length, CHUNK_HEAD.size), "chunk")
        skipped.skip(_lost(head, at, f"a chunk of {length} bytes, over the reader's 64 MiB"))
        return
    content = _read_at(stream, size, body_at, length, "chunk")
    try:
        records = _chunk_records(content, at)
    except DamagedRecordError as error:
        skipped.skip(_lost(content, at, error.reason))
        return
    yield from _chunk_messages(records, at, schemas, channels, skipped.damage)


def _lost(content: bytes, at: int, reason: str) -> LostChunk:
    """A skipped chunk, with the span its header claims (0, 0 when even that is cut)."""
    start, end = struct.unpack_from("<QQ", content) if len(content) >= 16 else (0, 0)
    return LostChunk(at, start, end, None, reason)


def indexed_messages(
    stream: BinaryIO,
    size: int,
    index: FileIndex,
    damage: DamageLog,
    *,
    start_ns: int | None = None,
    end_ns: int | None = None,
) -> Iterator[Found]:
    """The messages of the chunks the summary lists (logged in [start_ns, end_ns) if given;
    all of them in file order otherwise); damaged chunks skipped into ``damage``.
    """
    schemas, channels = dict(index.schemas), dict(index.channels)
    if start_ns is None and end_ns is None:
        chunks = sorted(index.chunks, key=lambda c: c.chunk_start_offset)
        low, high = -1, 2**64
    else:
        low = start_ns if start_ns is not None else -1
        high = end_ns if end_ns is not None else 2**64
        first = bisect.bisect_left(index.starts, low - index.longest_chunk_ns)
        last = bisect.bisect_left(index.starts, high)
        chunks = [c for c in index.chunks[first:last] if c.message_end_time >= low]
    for chunk in chunks:
        try:
            if chunk.chunk_length > MAX_CHUNK_BYTES + 1024:
                raise DamagedRecordError(
                    chunk.chunk_start_offset, f"a chunk of {chunk.chunk_length} bytes"
                )
            record = _read_at(stream, size, chunk.chunk_start_offset, chunk.chunk_length, "chunk")
            opcode, length = RECORD_HEAD.unpack_from(record)
            if opcode != Opcode.CHUNK or length != chunk.chunk_length - RECORD_HEAD.size:
                raise DamagedRecordError(chunk.chunk_start_offset, "the index points at no chunk")
            records = _chunk_records(record[RECORD_HEAD.size :], chunk.chunk_start_offset)
        except DamagedRecordError as error:
            damage.lose(
                LostChunk(
                    chunk.chunk_start_offset,
                    chunk.message_start_time,
                    chunk.message_end_time,
                    _indexed_count(stream, size, chunk),
                    error.reason,
                )
            )
            continue
        for found in _chunk_messages(records, chunk.chunk_start_offset, schemas, channels, damage):
            if low <= found[2] < high:
                yield found


def _indexed_count(stream: BinaryIO, size: int, chunk: ChunkIndex) -> int | None:
    """The messages a chunk held, from its message index records (None: unreadable)."""
    count = 0
    try:
        for offset in chunk.message_index_offsets.values():
            head = _read_at(
                stream, size, offset, RECORD_HEAD.size + MESSAGE_INDEX_HEAD.size, "message index"
            )
            opcode, _ = RECORD_HEAD.unpack_from(head)
            if opcode != Opcode.MESSAGE_INDEX:
                return None
            _, pairs = MESSAGE_INDEX_HEAD.unpack_from(head, RECORD_HEAD.size)
            count += pairs // MESSAGE_INDEX_ENTRY_BYTES
    except DamagedRecordError:
        return None
    return count


def _chunk_records(content: bytes, at: int) -> bytes:
    """The records inside a chunk record's content (the chunk at byte ``at``), decompressed
    within the declared size and :data:`MAX_CHUNK_BYTES`, their CRC checked.
    """
    if len(content) < CHUNK_HEAD.size:
        raise DamagedRecordError(at, "a chunk header cut short")
    _, _, uncompressed_size, crc, name_length = CHUNK_HEAD.unpack_from(content)
    if uncompressed_size > MAX_CHUNK_BYTES:
        raise DamagedRecordError(
            at, f"a chunk declaring {uncompressed_size} bytes, over the reader's 64 MiB"
        )
    name_at = CHUNK_HEAD.size
    if name_length > len(content) - name_at - 8:
        raise DamagedRecordError(at, "a chunk's compression name past its end")
    compression = content[name_at : name_at + name_length]
    data_at = name_at + name_length + 8
    (data_length,) = struct.unpack_from("<Q", content, data_at - 8)
    if data_length != len(content) - data_at:
        raise DamagedRecordError(at, "a chunk whose data length is not its record's")
    data = content[data_at:]
    try:
        records = _decompressed(compression, data, uncompressed_size)
    except Exception as error:  # a decompressor's complaint about its input
        raise DamagedRecordError(at, f"the chunk does not decompress: {error}") from None
    if len(records) != uncompressed_size:
        raise DamagedRecordError(
            at,
            f"the chunk decompresses to more or less than its declared {uncompressed_size} bytes",
        )
    if crc and zlib.crc32(records) != crc:
        raise DamagedRecordError(at, "the chunk's CRC does not match")
    return records


def _decompressed(compression: bytes, data: bytes, limit: int) -> bytes:
    """``data`` decompressed, never to more than ``limit`` + 1 bytes.

    Raises:
        ValueError: a frame declaring more, or an unknown compression (as the
            decompressors raise on bad data).
    """
    if compression == b"zstd":
        declared = zstandard.frame_content_size(data)
        if declared > limit:
            raise ValueError(f"a zstd frame declaring {declared} bytes")
        if declared >= 0:
            return bytes(zstandard.ZstdDecompressor().decompress(data))
        return bytes(zstandard.ZstdDecompressor().decompress(data, max_output_size=limit + 1))
    if compression == b"lz4":
        return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=limit + 1))
    if compression == b"":
        return data
    raise ValueError(f"compressed with {compression[:32]!r}, unknown here")


def _chunk_messages(
    records: bytes,
    at: int,
    schemas: dict[int, Schema],
    channels: dict[int, Channel],
    damage: DamageLog,
) -> Iterator[Found]:
    """The messages of a decompressed chunk; the rest of it skipped if it is damaged."""
    yielded = 0
    try:
        for found in _records(records, at, schemas, channels):
            yielded += 1
            yield found
    except DamagedRecordError as error:
        damage.lose(LostChunk(at, 0, 0, None, f"after {yielded} messages: {error.reason}"))


def _records(
    data: bytes, at: int, schemas: dict[int, Schema], channels: dict[int, Channel]
) -> Iterator[Found]:
    """The messages among the records in ``data`` (of the chunk or record at byte ``at``),
    learning schemas and channels.
    """
    offset, end = 0, len(data)
    while offset < end:
        if end - offset < RECORD_HEAD.size:
            raise DamagedRecordError(at, "a record head cut short")
        opcode, length = RECORD_HEAD.unpack_from(data, offset)
        body = offset + RECORD_HEAD.size
        offset = body + length
        if offset > end:
            raise DamagedRecordError(at, f"a record of {length} bytes past its chunk")
        if opcode == Opcode.MESSAGE:
            if length < MESSAGE_HEAD.size:
                raise DamagedRecordError(at, "a message record cut short")
            channel_id, _, log_time, _ = MESSAGE_HEAD.unpack_from(data, body)
            channel = channels.get(channel_id)
            if channel is None:
                raise DamagedRecordError(at, f"a message on channel {channel_id}, never defined")
            yield (
                channel,
                schemas.get(channel.schema_id),
                log_time,
                data[body + MESSAGE_HEAD.size : offset],
            )
        elif opcode == Opcode.SCHEMA:
            schema = _parsed(Schema.read, data[body:offset], at, "schema")
            schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = _parsed(Channel.read, data[body:offset], at, "channel")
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
