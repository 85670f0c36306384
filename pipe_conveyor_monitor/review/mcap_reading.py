"""Reading the messages of one MCAP file fast enough for a day of recording, and safely
whatever the file holds.

The supervisor closes a chunk at every flush (half a second of data, a few kB), so a day is
hundreds of thousands of chunks. mcap's own indexed reader re-scans its chunk index for every
chunk and orders messages in a Python heap: hours for a gigabyte. Here a finished file's
summary is read once (:func:`read_index`); its messages come from the chunks the summary
lists (a time window: only those whose time range meets it, found by bisection); a file
without a usable summary is read linearly. Records are taken apart with ``struct`` (mcap's
record classes for the rare schema, channel and summary records), as the MCAP specification
lays them out; a summary's millions of chunk index records are read again a part at a time
when the chunks are read, never held. Messages come out in file order, which is the order
the recorder took them in; :func:`in_log_time_order` mends the small inversions between
threads.

Nothing a file claims is trusted: every length is checked against what is left of the file
before it is read, a chunk's declared size against :data:`MAX_CHUNK_BYTES` before it is
decompressed (and the decompression is capped at that size), every chunk's CRC is checked.
A damaged chunk is skipped, named in the :class:`DamageLog` with its offset, its span of log
times and the number of messages it held (from its message indexes), and reading goes on with
the next one; damage to the records between chunks ends a linear read there
(:class:`DamagedRecordError`).
"""

from __future__ import annotations

import array
import dataclasses
import heapq
import io
import os
import struct
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import BinaryIO, TypeVar

import lz4.frame  # type: ignore[import-untyped]  # mcap depends on it
import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Metadata, MetadataIndex, Schema, Statistics
from zlib_ng import zlib_ng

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
class ChunkTable:
    """Chunks as a file's summary lists them, in columns sorted by their first log time
    (stable): first log time and the span to the last (ns, modulo 2^64 as the summary's
    u64 fields), where the chunk record starts and its length (bytes), the length of the
    message index records after it (bytes), and where its chunk index record starts (bytes
    from ``summary_at``; read again only for a damaged chunk). Eight bytes a column per
    chunk, four for the span, the lengths and the index record's place where every one
    fits.
    """

    start_ns: np.ndarray
    span_ns: np.ndarray
    offset: np.ndarray
    length: np.ndarray
    index_length: np.ndarray
    index_at: np.ndarray
    summary_at: int = 0

    def __len__(self) -> int:
        return len(self.offset)

    def end_ns(self, rows: slice) -> np.ndarray:
        """The last log times of the chunks of ``rows`` (ns)."""
        ends: np.ndarray = self.start_ns[rows] + self.span_ns[rows]
        return ends

    def within(self, low: int, high: int) -> np.ndarray:
        """The rows (in start order) of the chunks whose log times meet [low, high)."""
        last = int(np.searchsorted(self.start_ns, min(max(high, 0), 2**64 - 1), "left"))
        rows = np.arange(last)
        return rows[self.end_ns(slice(0, last)) >= max(low, 0)]

    def meeting(self, windows: ChunkWindows) -> np.ndarray:
        """The rows (in start order) of the chunks whose log times meet any of ``windows``."""
        met = windows.met(self.start_ns, self.end_ns(slice(None)))
        return np.flatnonzero(met)

    def in_file_order(self) -> np.ndarray:
        """Every row, in the order the chunks lie in the file."""
        if (self.offset[1:] > self.offset[:-1]).all():
            return np.arange(len(self), dtype=np.uint32 if len(self) < 2**32 else np.int64)
        return np.argsort(self.offset, kind="stable")

    def taken(self, rows: np.ndarray) -> ChunkTable:
        """The chunks of ``rows``, in that order."""
        return ChunkTable(
            self.start_ns[rows],
            self.span_ns[rows],
            self.offset[rows],
            self.length[rows],
            self.index_length[rows],
            self.index_at[rows],
            self.summary_at,
        )


class ChunkWindows:
    """Windows [start, end) of log times (ns), sorted for asking which chunks meet any."""

    def __init__(self, windows: Iterable[tuple[int, int]]) -> None:
        clamped = sorted((max(a, 0), min(max(b, 0), 2**64 - 1)) for a, b in windows)
        self._starts = np.array([a for a, _ in clamped], dtype=np.uint64)
        self._reach = np.maximum.accumulate(np.array([b for _, b in clamped], dtype=np.uint64))
        """The latest end of the windows up to each (in start order)."""

    def met(self, first_ns: np.ndarray, last_ns: np.ndarray) -> np.ndarray:
        """Whether each span [first_ns, last_ns] meets a window: one that starts by its
        last log time and ends after its first.
        """
        if not len(self._starts):
            return np.zeros(len(first_ns), dtype=bool)
        begun = np.searchsorted(self._starts, last_ns, "right")
        reach = self._reach[np.maximum(begun - 1, 0)]
        met: np.ndarray = (begun > 0) & (reach > first_ns)
        return met


@dataclasses.dataclass(frozen=True)
class _ListedPart:
    """Whole records of a summary section (``length`` bytes at file offset ``at``, with
    their CRC) that hold ``rows`` chunk index records, their chunks' log times between
    ``first_ns`` and ``last_ns``.
    """

    at: int
    length: int
    rows: int
    first_ns: int
    last_ns: int
    crc: int


@dataclasses.dataclass(frozen=True)
class ChunkListing:
    """A file's chunks as its summary lists them, never all in memory at once: where each
    part of the summary's chunk index records lies, read again a part at a time
    (:meth:`tables`), so that a year of half-second chunks (8 GB of summary) costs a few
    hundred kB of memory, not gigabytes. A summary whose chunks are not listed in the order they lie
    in the file and begin in time (another writer's) is held whole instead (``held``).
    """

    count: int
    parts: tuple[_ListedPart, ...]
    summary_at: int
    held: ChunkTable | None = None

    def __len__(self) -> int:
        return self.count

    def tables(
        self,
        stream: BinaryIO,
        size: int,
        start_ns: int | None = None,
        end_ns: int | None = None,
        windows: ChunkWindows | None = None,
    ) -> Iterator[ChunkTable]:
        """The chunks to read, a part at a time, in the order to read them: all of them in
        file order; with [start_ns, end_ns) (log times, ns, either may be open) or
        ``windows``, those meeting them in start order.

        Raises:
            DamagedRecordError: a part of the summary that no longer reads as it did.
        """
        whole = windows is None and start_ns is None and end_ns is None
        low, high = log_time_bounds(start_ns, end_ns)
        if self.held is not None:
            rows = _rows(self.held, whole, low, high, windows)
            for first in range(0, len(rows), HELD_ROWS_AT_ONCE):
                yield self.held.taken(rows[first : first + HELD_ROWS_AT_ONCE])
            return
        for part in self.parts:
            if not whole and not _part_meets(part, low, high, windows):
                continue
            table = _table([_part_columns(stream, size, part, self.summary_at)], self.summary_at)
            rows = _rows(table, whole, low, high, windows)
            if len(rows) == len(table):
                yield table
            elif len(rows):
                yield table.taken(rows)


HELD_ROWS_AT_ONCE = 65536
"""Chunks handed on at once from a summary held whole."""


def _rows(
    table: ChunkTable, whole: bool, low: int, high: int, windows: ChunkWindows | None
) -> np.ndarray:
    if whole:
        return table.in_file_order()
    if windows is not None:
        return table.meeting(windows)
    return table.within(low, high)


def _part_meets(part: _ListedPart, low: int, high: int, windows: ChunkWindows | None) -> bool:
    first, last = np.array([part.first_ns], np.uint64), np.array([part.last_ns], np.uint64)
    if windows is not None:
        return bool(windows.met(first, last)[0])
    return part.first_ns < min(max(high, 0), 2**64 - 1) and part.last_ns >= max(low, 0)


@dataclasses.dataclass(frozen=True)
class FileIndex:
    """A finished file's summary: channels, schemas, metadata records, the span of log times
    (None: no messages), the number of messages, and its chunks.
    """

    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    metadata: dict[str, Mapping[str, str]]
    span_ns: tuple[int, int] | None
    message_count: int
    chunks: ChunkListing


def _parsed(kind: Callable[[ReadDataStream], R], body: bytes, offset: int, name: str) -> R:
    """A record of mcap's classes from its content, or damage (garbage in any field)."""
    try:
        return kind(ReadDataStream(io.BytesIO(body)))
    except Exception as error:  # any garbage: struct, UTF-8, EOF, value errors
        raise DamagedRecordError(offset, f"{name} record unreadable: {error!r}") from None


def read_at(stream: BinaryIO, size: int, offset: int, length: int, what: str) -> bytes:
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


def read_index(stream: BinaryIO, size: int, path: Path | None = None) -> FileIndex | None:
    """The summary of a file of ``size`` bytes; None if it has none (never finished).

    The summary section is read in blocks (its CRC first, then its records), so that its
    size costs no memory: of its chunk index records only where each block's lie is kept
    (:class:`ChunkListing`). A metadata record larger than
    :data:`HELD_METADATA_BYTES` is checked and, the file's ``path`` given, left there
    (:class:`StoredMetadata`).

    Raises:
        DamagedRecordError: a footer or summary that cannot be used (the file is then read
            linearly).
    """
    section = _summary_section(stream, size)
    if section is None:
        return None
    summary_start, summary_length = section
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    chunks = _ListingBuilder(stream, size, summary_start)
    metadata_indexes: list[MetadataIndex] = []
    statistics: Statistics | None = None
    for opcode, at, body in _section_records(stream, size, summary_start, summary_length, chunks):
        if opcode == Opcode.SCHEMA:
            schema = _parsed(Schema.read, body, at, "schema")
            schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = _parsed(Channel.read, body, at, "channel")
            channels[channel.id] = channel
        elif opcode == Opcode.METADATA_INDEX:
            metadata_indexes.append(_parsed(MetadataIndex.read, body, at, "metadata index"))
        elif opcode == Opcode.STATISTICS:
            statistics = _parsed(Statistics.read, body, at, "statistics")
    listing = chunks.listing()
    metadata: dict[str, Mapping[str, str]] = {}
    for index in metadata_indexes:
        body = _metadata_body(stream, size, index.offset)
        name = _stored_name(body) if path is not None and len(body) > HELD_METADATA_BYTES else None
        if path is not None and name is not None:
            metadata[name] = StoredMetadata(path, size, index.offset)
        else:
            record = _metadata(body, index.offset)
            metadata[record.name] = record.metadata
        del body
    count = statistics.message_count if statistics is not None else 0
    return FileIndex(
        channels=channels,
        schemas=schemas,
        metadata=metadata,
        span_ns=(statistics.message_start_time, statistics.message_end_time)
        if statistics is not None and count
        else None,
        message_count=count,
        chunks=listing,
    )


CHUNK_INDEX_HEAD = struct.Struct("<QQQQI")  # start, end, chunk offset, chunk length, map bytes
MAP_ENTRY_BYTES = 10  # channel id (u16), message index offset (u64)


class _ListingBuilder:
    """The chunk index records of a summary as its section is read, a block at a time:
    each block's records gathered into columns (to check their order), then only their
    part's place kept (:class:`ChunkListing`).
    """

    def __init__(self, stream: BinaryIO, size: int, summary_at: int) -> None:
        self._stream, self._size, self._summary_at = stream, size, summary_at
        self._parts: list[_ListedPart] = []
        self._in_order = True
        self._last_start, self._last_offset = -1, -1

    def add(self, data: bytes, base: int, end: int, positions: array.array[int]) -> None:
        """The chunk index records at ``positions`` of the first ``end`` bytes of ``data``
        (whole records, from byte ``base`` of the file).
        """
        columns = _chunk_columns(data, base, positions, self._summary_at)
        starts, spans, offsets = columns[0], columns[1], columns[2]
        self._in_order = (
            self._in_order
            and int(starts[0]) >= self._last_start
            and int(offsets[0]) > self._last_offset
            and bool((offsets[1:] > offsets[:-1]).all())
            and bool((starts[1:] >= starts[:-1]).all())
        )
        self._last_start, self._last_offset = int(starts[-1]), int(offsets[-1])
        ends = starts + spans  # modulo 2^64, as ChunkTable.end_ns
        self._parts.append(
            _ListedPart(
                base,
                end,
                len(positions),
                int(starts.min()),
                int(ends.max()),
                zlib_ng.crc32(memoryview(data)[:end]),
            )
        )

    def listing(self) -> ChunkListing:
        parts = tuple(self._parts)
        count = sum(part.rows for part in parts)
        if self._in_order:
            return ChunkListing(count, parts, self._summary_at)
        columns = [
            _part_columns(self._stream, self._size, part, self._summary_at) for part in parts
        ]
        return ChunkListing(count, parts, self._summary_at, _table(columns, self._summary_at))


def _part_columns(
    stream: BinaryIO, size: int, part: _ListedPart, summary_at: int
) -> list[np.ndarray]:
    """The columns of one part's chunk index records, read again (positionally: the
    caller's thread may be reading the same stream), as they read the first time.

    Raises:
        DamagedRecordError: the part no longer holds what it did.
    """
    if part.at + part.length > size:
        raise DamagedRecordError(part.at, "the summary section shrank since it was read")
    data = os.pread(stream.fileno(), part.length, part.at)
    if len(data) < part.length or zlib_ng.crc32(data) != part.crc:
        raise DamagedRecordError(part.at, "the summary section changed since it was read")
    _, positions, _ = _framed_records(data, part.at, part.at + part.length)
    return _chunk_columns(data, part.at, positions, summary_at)


def _chunk_columns(
    data: bytes, base: int, positions: array.array[int], summary_at: int
) -> list[np.ndarray]:
    """The columns of the chunk index records at ``positions`` of ``data`` (which starts
    at byte ``base`` of the file), each read as mcap's reader reads it (its message index
    map to the entry that crosses its stated end, then the rest), or damage.
    """
    view = np.frombuffer(data, dtype=np.uint8)
    body = np.frombuffer(positions, dtype=np.uint64).astype(np.int64) + RECORD_HEAD.size

    def gathered(at: np.ndarray, width: int) -> np.ndarray:
        return view[np.minimum(at[:, None] + np.arange(width), len(view) - 1)]

    def unsigned(at: np.ndarray, width: int) -> np.ndarray:
        return gathered(at, width).view(f"<u{width}").ravel().astype(np.int64)

    length = unsigned(body - 8, 8)
    head = gathered(body, CHUNK_INDEX_HEAD.size)
    map_bytes = head[:, 32:36].copy().view("<u4").ravel().astype(np.int64)
    after_map = CHUNK_INDEX_HEAD.size + -(-map_bytes // MAP_ENTRY_BYTES) * MAP_ENTRY_BYTES
    name_length = unsigned(body + after_map + 8, 4)
    name = gathered(body + after_map + 12, NAME_BYTES_AT_ONCE)
    fast = (
        (length >= CHUNK_INDEX_HEAD.size)
        & (after_map + 12 + name_length + CHUNK_INDEX_TAIL_BYTES <= length)
        & (name_length <= NAME_BYTES_AT_ONCE)
        & ((name < 0x80) | (np.arange(NAME_BYTES_AT_ONCE) >= name_length[:, None])).all(axis=1)
    )
    columns = [head[:, 8 * k : 8 * k + 8].copy().view("<u8").ravel() for k in range(4)]
    columns.append(unsigned(body + after_map, 8).astype(np.uint64))
    columns.append((body - RECORD_HEAD.size + base - summary_at).astype(np.uint64))
    for row in np.flatnonzero(~fast).tolist():
        at = int(body[row]) - RECORD_HEAD.size
        values = _chunk_index(
            data[at + RECORD_HEAD.size : at + RECORD_HEAD.size + int(length[row])], base + at
        )
        values = (*values[:5], values[5] - summary_at)
        for column, value in zip(columns, values, strict=True):
            column[row] = value
    columns[1] -= columns[0]  # the span, modulo 2^64
    return [_narrowed(column) if k in NARROWED else column for k, column in enumerate(columns)]


def _table(parts: list[list[np.ndarray]], summary_at: int) -> ChunkTable:
    """The chunk table of ``parts``' columns (in summary order), sorted by start."""
    columns = []
    for k in range(6):  # a column at a time: its parts' memory goes as it is joined
        pieces = [part[k] for part in parts]
        for part in parts:
            part[k] = np.zeros(0, np.uint64)
        column = np.concatenate(pieces) if pieces else np.zeros(0, np.uint64)
        del pieces
        columns.append(column)
    starts = columns[0]
    if not (starts[1:] >= starts[:-1]).all():  # as a writer lays them out: no copy
        order = np.argsort(starts, kind="stable")
        columns = [column[order] for column in columns]
    start_ns, span_ns, offset, length, index_length, index_at = columns
    return ChunkTable(start_ns, span_ns, offset, length, index_length, index_at, summary_at)


NARROWED = (1, 3, 4, 5)
"""The columns kept as u32 where they fit: the span, the lengths, the index record's place."""
NAME_BYTES_AT_ONCE = 8
"""Compression names read with the other fields (ASCII, up to eight bytes: zstd, lz4)."""
CHUNK_INDEX_TAIL_BYTES = 16  # compressed size, uncompressed size (after the compression name)


def _chunk_index(body: bytes, at: int) -> tuple[int, ...]:
    """The columns of the chunk index record at byte ``at`` with content ``body``: start,
    end, chunk offset and length, message index length and ``at``; or damage.
    """
    try:
        start, end, offset, length, map_bytes = CHUNK_INDEX_HEAD.unpack_from(body)
        after_map = CHUNK_INDEX_HEAD.size + -(-map_bytes // MAP_ENTRY_BYTES) * MAP_ENTRY_BYTES
        index_length, name_length = struct.unpack_from("<QI", body, after_map)
        name_at = after_map + 12
        if name_at + name_length + CHUNK_INDEX_TAIL_BYTES > len(body):
            raise struct.error("the record ends before its fields do")
        body[name_at : name_at + name_length].decode("utf-8")
    except (struct.error, UnicodeDecodeError) as error:
        raise DamagedRecordError(at, f"chunk index record unreadable: {error!r}") from None
    return start, end, offset, length, index_length, at


def _narrowed(column: np.ndarray) -> np.ndarray:
    """``column`` as u32 where every value fits (half the memory), else as it is."""
    return column.astype(np.uint32) if not len(column) or column.max() < 2**32 else column


def _summary_section(stream: BinaryIO, size: int) -> tuple[int, int] | None:
    """Where the summary section starts and its length (bytes), its CRC checked; None
    without one.
    """
    if size < 2 * len(MAGIC) + FOOTER.size:
        return None
    footer_at = size - len(MAGIC) - FOOTER.size
    tail = read_at(stream, size, footer_at, FOOTER.size + len(MAGIC), "footer")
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
    summary_length = footer_at - summary_start
    if summary_crc:
        crc = 0
        for block in _blocks(stream, size, summary_start, summary_length, "summary section"):
            crc = zlib_ng.crc32(block, crc)
        if zlib_ng.crc32(tail[: FOOTER.size - 4], crc) != summary_crc:
            raise DamagedRecordError(summary_start, "the summary section's CRC does not match")
    return summary_start, summary_length


SECTION_BLOCK_BYTES = 2 * 1024 * 1024
"""The summary section is read this much at a time, and its chunk index records listed in
parts of about this size (some eleven thousand chunks): a quarter of the memory a part of
8 MiB takes to gather, at 0.05 s more a GB."""


def _blocks(stream: BinaryIO, size: int, start: int, length: int, what: str) -> Iterator[bytes]:
    """The ``length`` bytes from ``start``, in blocks of SECTION_BLOCK_BYTES."""
    for at in range(start, start + length, SECTION_BLOCK_BYTES):
        yield read_at(stream, size, at, min(SECTION_BLOCK_BYTES, start + length - at), what)


def _section_records(
    stream: BinaryIO, size: int, start: int, length: int, chunk_indexes: _ListingBuilder
) -> Iterator[tuple[int, int, bytes]]:
    """The records of the ``length`` bytes from ``start``: opcode, offset, content; read in
    blocks, a record that crosses a block's end carried into the next. Chunk index records
    (a year of them is millions) go to ``chunk_indexes`` a block at a time instead.
    """
    carried, base = b"", start
    for block in _blocks(stream, size, start, length, "summary section"):
        data = carried + block
        at, positions, others = _framed_records(data, base, start + length)
        for record_at in others:
            opcode, record_length = RECORD_HEAD.unpack_from(data, record_at)
            body = record_at + RECORD_HEAD.size
            yield opcode, base + record_at, data[body : body + record_length]
        if positions:
            chunk_indexes.add(data, base, at, positions)
        carried, base = data[at:], base + at
    if carried:
        raise DamagedRecordError(base, "a record head cut short")


def _framed_records(
    data: bytes, base: int, section_end: int
) -> tuple[int, array.array[int], list[int]]:
    """The whole records at the start of ``data`` (byte ``base`` of a section that ends at
    ``section_end``): where the first that does not end in it starts, where each chunk
    index record starts and where each other record starts.
    """
    at, end = 0, len(data)
    positions = array.array("Q")
    others: list[int] = []
    while end - at >= RECORD_HEAD.size:
        opcode, record_length = RECORD_HEAD.unpack_from(data, at)
        body = at + RECORD_HEAD.size
        if record_length > section_end - (base + body):
            raise DamagedRecordError(
                base + at, f"a record of {record_length} bytes past its section"
            )
        if record_length > end - body:
            break  # it ends in the next block
        if opcode == Opcode.CHUNK_INDEX:
            positions.append(at)
        else:
            others.append(at)
        at = body + record_length
    return at, positions, others


def _metadata_body(stream: BinaryIO, size: int, offset: int) -> bytes:
    head = read_at(stream, size, offset, RECORD_HEAD.size, "metadata record")
    opcode, length = RECORD_HEAD.unpack(head)
    if opcode != Opcode.METADATA or length > MAX_CHUNK_BYTES:
        raise DamagedRecordError(offset, "the metadata index points at no metadata record")
    return read_at(stream, size, offset + RECORD_HEAD.size, length, "metadata record")


HELD_METADATA_BYTES = 1024 * 1024
"""The largest metadata record held with a file's summary (the supervisor's settings are
a few kB; a year of its incidents tens of MB, read from the file when asked for)."""


class StoredMetadata(Mapping[str, str]):
    """A metadata record's map, read from its file each time it is asked for (found
    readable when the summary was read): its entries one at a time, never all held.
    """

    def __init__(self, path: Path, size: int, offset: int) -> None:
        self._path, self._size, self._offset = path, size, offset

    def items(self) -> Iterator[tuple[str, str]]:  # type: ignore[override]
        """Its entries in file order (as a dict of them would give them)."""
        with self._path.open("rb") as stream:
            body = _metadata_body(stream, self._size, self._offset)
        keys = [key for key, _ in _metadata_entries(body, values=False)]
        if len(set(keys)) < len(keys):  # a key twice: the later value in the first place
            yield from _metadata(body, self._offset).metadata.items()
            return
        del keys
        yield from _metadata_entries(body, values=True)

    def __getitem__(self, key: str) -> str:
        return dict(self.items())[key]

    def __iter__(self) -> Iterator[str]:
        return (key for key, _ in self.items())

    def __len__(self) -> int:
        return sum(1 for _ in self.items())


def _stored_name(body: bytes) -> str | None:
    """The name of the metadata record whose content is ``body`` if all of it reads as
    mcap's reader reads it, else None (it is then read by mcap's reader, which says why).
    """
    try:
        for _ in _metadata_entries(body, values=True):
            pass
        return _string(body, 0)[0]
    except ValueError:
        return None


def _string(body: bytes, at: int) -> tuple[str, int]:
    """The length-prefixed UTF-8 string at byte ``at`` of ``body``, and where it ends.

    Raises:
        ValueError: it runs past ``body`` or is not UTF-8.
    """
    end = at + 4 + int.from_bytes(body[at : at + 4], "little")
    if at + 4 > len(body) or end > len(body):
        raise ValueError(f"a string at byte {at} runs past its record")
    return body[at + 4 : end].decode("utf-8"), end


def _metadata_entries(body: bytes, *, values: bool) -> Iterator[tuple[str, str]]:
    """The key and value (with ``values``, else "") of each entry of a metadata record's
    content, in file order, read as mcap's reader reads them.

    Raises:
        ValueError: a length that runs past the record, or text that is not UTF-8.
    """
    _, at = _string(body, 0)  # the record's name
    if at + 4 > len(body):
        raise ValueError("the record ends before its map")
    end = at + 4 + int.from_bytes(body[at : at + 4], "little")
    at += 4
    while at < end:
        key, at = _string(body, at)
        if values:
            value, at = _string(body, at)
        else:
            value, at = "", at + 4 + int.from_bytes(body[at : at + 4], "little")
        yield key, value


def _metadata(body: bytes, offset: int) -> Metadata:
    record: Metadata = _parsed(Metadata.read, body, offset, "metadata")
    record.metadata = {str(k): str(v) for k, v in record.metadata.items()}
    return record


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
        head = read_at(stream, size, at, RECORD_HEAD.size, "record head")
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
            record = _metadata(read_at(stream, size, body_at, length, "metadata"), at)
            damage.metadata[record.name] = record.metadata
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
            if length > MAX_CHUNK_BYTES:
                raise DamagedRecordError(at, f"a record claiming {length} bytes")
            content = read_at(stream, size, body_at, length, "record")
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
            head = read_at(stream, size, body_at, MESSAGE_INDEX_HEAD.size, "message index")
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
        head = read_at(stream, size, body_at, min(length, CHUNK_HEAD.size), "chunk")
        skipped.skip(_lost(head, at, f"a chunk of {length} bytes, over the reader's 64 MiB"))
        return
    content = read_at(stream, size, body_at, length, "chunk")
    try:
        records = chunk_records(content, at)
    except DamagedRecordError as error:
        skipped.skip(_lost(content, at, error.reason))
        return
    yield from chunk_messages(records, at, schemas, channels, skipped.damage)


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
    low, high = log_time_bounds(start_ns, end_ns)
    for chunks in index.chunks.tables(stream, size, start_ns, end_ns):
        for row in range(len(chunks)):
            offset, length = int(chunks.offset[row]), int(chunks.length[row])
            try:
                records = indexed_chunk_records(stream, size, offset, length)
            except DamagedRecordError as error:
                damage.lose(lost_indexed_chunk(stream, size, chunks, row, error.reason))
                continue
            for found in chunk_messages(records, offset, schemas, channels, damage):
                if low <= found[2] < high:
                    yield found


def log_time_bounds(start_ns: int | None, end_ns: int | None) -> tuple[int, int]:
    """The window [low, high) of log times (ns) to read: -1 and 2^64 where not given."""
    return (
        start_ns if start_ns is not None else -1,
        end_ns if end_ns is not None else 2**64,
    )


def indexed_chunk_records(stream: BinaryIO, size: int, offset: int, length: int) -> bytes:
    """The decompressed records of the chunk record the summary puts at ``offset``.

    Raises:
        DamagedRecordError: no such chunk there, or one that cannot be read.
    """
    if length > MAX_CHUNK_BYTES + 1024:
        raise DamagedRecordError(offset, f"a chunk of {length} bytes")
    record = read_at(stream, size, offset, length, "chunk")
    check_chunk_head(record, offset, length)
    return chunk_records(record[RECORD_HEAD.size :], offset)


def check_chunk_head(record: bytes, offset: int, length: int) -> None:
    """Raises DamagedRecordError unless ``record`` starts a chunk record of ``length``."""
    opcode, content_length = RECORD_HEAD.unpack_from(record)
    if opcode != Opcode.CHUNK or content_length != length - RECORD_HEAD.size:
        raise DamagedRecordError(offset, "the index points at no chunk")


def lost_indexed_chunk(
    stream: BinaryIO, size: int, chunks: ChunkTable, row: int, reason: str
) -> LostChunk:
    """The chunk of ``row`` in the table, skipped for ``reason``: with its span and the
    messages its message indexes say it held.
    """
    return LostChunk(
        int(chunks.offset[row]),
        int(chunks.start_ns[row]),
        int(chunks.end_ns(slice(row, row + 1))[0]),
        _indexed_count(stream, size, chunks.summary_at + int(chunks.index_at[row])),
        reason,
    )


def _indexed_count(stream: BinaryIO, size: int, index_at: int) -> int | None:
    """The messages a chunk held, from the message index records its chunk index record
    (at byte ``index_at``) names (None: unreadable).
    """
    head = read_at(stream, size, index_at, RECORD_HEAD.size, "chunk index")
    _, length = RECORD_HEAD.unpack(head)
    body = read_at(stream, size, index_at + RECORD_HEAD.size, length, "chunk index")
    chunk = _parsed(ChunkIndex.read, body, index_at, "chunk index")
    count = 0
    try:
        for offset in chunk.message_index_offsets.values():
            head = read_at(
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


def chunk_records(content: bytes, at: int) -> bytes:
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
    if crc and zlib_ng.crc32(records) != crc:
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


def chunk_messages(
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
