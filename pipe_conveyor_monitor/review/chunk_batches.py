"""A finished MCAP file's messages in columns, a block of chunks at a time: what the review
reads a year of recordings with.

A block is up to :data:`BLOCK_BYTES` of consecutive chunks, read from the file in one call
and decompressed chunk by chunk on a thread of its own (zstd lets go of the interpreter
while it works, so reading the next block overlaps taking this one apart). Its records are
then framed all at once from the message index records after each chunk, checked against
the records themselves; a chunk whose indexes do not frame it is framed in lockstep (one
numpy step per record of its longest chunk). A message becomes a row of
:class:`MessageBatch`: its channel id, log time and where its bytes lie in the block.

Only chunks that read cleanly take this path: zstd with the layout checked, the size and
CRC as declared, message records only, on channels the summary defines. Any other chunk
(damaged, another compression, schema or channel records inside) goes through
:mod:`mcap_reading`'s record-by-record path, so it is skipped, named and counted exactly
as it is there, and its messages join the batch in their place.
"""

from __future__ import annotations

import dataclasses
import os
import queue
import threading
from collections.abc import Generator, Iterable, Iterator
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.records import Channel, Schema
from zlib_ng import zlib_ng

from pipe_conveyor_monitor.core.free_memory import release_free_memory
from pipe_conveyor_monitor.review.mcap_reading import (
    MAX_CHUNK_BYTES,
    ChunkTable,
    ChunkWindows,
    DamagedRecordError,
    DamageLog,
    FileIndex,
    Found,
    chunk_messages,
    indexed_chunk_records,
    log_time_bounds,
    lost_indexed_chunk,
)

__all__ = ["BLOCK_BYTES", "MessageBatch", "batches_of", "indexed_batches"]

BLOCK_BYTES = 2 * 1024 * 1024
"""The most of the file read in one call (some four hundred of the suite's half-second
chunks with their message indexes): as fast here as twice as much, at half the memory."""
BLOCK_ROWS = 4096
"""The most chunks in one block (a block of the suite's holds some four hundred)."""
BLOCKS_IN_FLIGHT = 2
"""Blocks alive at once: the one whose batch the caller holds and the next, read and
decompressed meanwhile (memory: twice a block and its records, whatever the file's size).
"""
TRIM_EVERY_BLOCKS = 16
"""How often (32 MiB of the file) the free memory that blocks of many sizes leave in the C
heap goes back to the system: without it, a review's resident memory creeps up as it reads
(226 to 242 MiB for a 1 GB file, none of it in use; 135 to 142 with it, no slower)."""
CHUNK_OPCODE, MESSAGE_OPCODE = 0x06, 0x05
RECORD_HEAD_BYTES = 9  # opcode, u64 length
MESSAGE_HEAD_BYTES = 22  # channel id u16, sequence u32, log time u64, publish time u64
ZSTD_CHUNK_HEAD_BYTES = 53  # record head, start, end, size, crc, "zstd" named, records length


@dataclasses.dataclass(frozen=True)
class MessageBatch:
    """Messages in file order as columns: channel id, log time (ns), and the span of each
    one's bytes in ``buffer``.
    """

    buffer: bytes
    channel: np.ndarray
    log_time: np.ndarray
    data_start: np.ndarray
    data_end: np.ndarray

    def __len__(self) -> int:
        return len(self.channel)

    def data(self, row: int) -> bytes:
        """The bytes of the message in ``row``."""
        return self.buffer[int(self.data_start[row]) : int(self.data_end[row])]

    def rows(self, selected: np.ndarray | slice) -> MessageBatch:
        """The batch of the ``selected`` rows (a mask or indices), over the same buffer."""
        return MessageBatch(
            self.buffer,
            self.channel[selected],
            self.log_time[selected],
            self.data_start[selected],
            self.data_end[selected],
        )

    def compacted(self) -> MessageBatch:
        """The batch over a buffer of its own rows' bytes only (a few rows kept from a
        large block then no longer hold the block).
        """
        return _batch(
            self.channel.tolist(),
            self.log_time.tolist(),
            [self.data(row) for row in range(len(self))],
        )

    @classmethod
    def joined(cls, parts: list[MessageBatch]) -> MessageBatch:
        """``parts`` one after the other, over one buffer."""
        if len(parts) == 1:
            return parts[0]
        buffers: dict[int, tuple[int, bytes]] = {}  # parts of one block share its buffer
        for part in parts:
            if id(part.buffer) not in buffers:
                shift = sum(len(b) for _, b in buffers.values())
                buffers[id(part.buffer)] = (shift, part.buffer)
        shifts = [buffers[id(p.buffer)][0] for p in parts]
        return cls(
            b"".join(b for _, b in buffers.values()),
            np.concatenate([p.channel for p in parts]),
            np.concatenate([p.log_time for p in parts]),
            np.concatenate([p.data_start + s for p, s in zip(parts, shifts, strict=True)]),
            np.concatenate([p.data_end + s for p, s in zip(parts, shifts, strict=True)]),
        )


EMPTY = MessageBatch(
    b"",
    np.zeros(0, np.uint16),
    np.zeros(0, np.uint64),
    np.zeros(0, np.int64),
    np.zeros(0, np.int64),
)


def batches_of(
    found: Iterable[Found],
    size: int = 100_000,
    *,
    channels: dict[int, Channel] | None = None,
    schemas: dict[int, Schema] | None = None,
) -> Iterator[MessageBatch]:
    """Messages one at a time (the record-by-record path) as batches of ``size``; the
    channels and schemas they are on put into ``channels`` and ``schemas``.
    """
    channel: list[int] = []
    log_time: list[int] = []
    datas: list[bytes] = []
    try:
        for item in found:
            if channels is not None:
                channels[item[0].id] = item[0]
            if schemas is not None and item[1] is not None:
                schemas[item[1].id] = item[1]
            channel.append(item[0].id)
            log_time.append(item[2])
            datas.append(item[3])
            if len(datas) == size:
                yield _batch(channel, log_time, datas)
                channel, log_time, datas = [], [], []
    finally:  # damage ends ``found``: what came before it is still read
        if datas:
            yield _batch(channel, log_time, datas)


def _batch(channel: list[int], log_time: list[int], datas: list[bytes]) -> MessageBatch:
    ends = np.cumsum(np.array([len(d) for d in datas], dtype=np.int64))
    return MessageBatch(
        b"".join(datas),
        np.array(channel, dtype=np.uint16),
        np.array(log_time, dtype=np.uint64),
        ends - np.array([len(d) for d in datas], dtype=np.int64),
        ends,
    )


@dataclasses.dataclass
class _Block:
    """One block as read and decompressed: the rows of ``chunks`` it holds; ``records``
    holds the records of every chunk that read cleanly (``fast[k]``), chunk ``k`` from
    ``starts[k]`` to ``ends[k]``; the others are read record by record.
    """

    chunks: ChunkTable
    rows: np.ndarray
    records: bytes
    starts: np.ndarray
    ends: np.ndarray
    fast: np.ndarray
    raw: bytes = b""
    """The block as read from the file: the chunks and the message indexes after them."""
    index_at: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    index_end: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    """Where each chunk's message indexes start and end in ``raw``."""


@dataclasses.dataclass(frozen=True)
class _Source:
    """The file being read: its stream and size, the channels and schemas met so far, the
    damage noted, and which channel ids the summary defines.
    """

    stream: BinaryIO
    size: int
    damage: DamageLog
    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    known: np.ndarray


def indexed_batches(
    stream: BinaryIO,
    size: int,
    index: FileIndex,
    damage: DamageLog,
    *,
    start_ns: int | None = None,
    end_ns: int | None = None,
    windows: list[tuple[int, int]] | None = None,
    channels: dict[int, Channel] | None = None,
    schemas: dict[int, Schema] | None = None,
) -> Generator[MessageBatch, None, None]:
    """The messages of the chunks the summary lists, a block at a time, as
    :func:`mcap_reading.indexed_messages` gives them (same order, same window, same
    damage), in columns; ``channels`` and ``schemas`` (the summary's if not given) learn
    what chunks define. With ``windows`` ([start, end) log times, ns), every message of the
    chunks that meet one of them, in start order. Closed early, it ends its reader.
    """
    if windows is not None:
        low, high = -1, 2**64
        tables = index.chunks.tables(stream, size, windows=ChunkWindows(windows))
    else:
        low, high = log_time_bounds(start_ns, end_ns)
        tables = index.chunks.tables(stream, size, start_ns, end_ns)
    known = np.zeros(65536, dtype=bool)
    known[list(index.channels)] = True
    source = _Source(
        stream,
        size,
        damage,
        channels if channels is not None else dict(index.channels),
        schemas if schemas is not None else dict(index.schemas),
        known,
    )
    blocks: queue.Queue[_Block | BaseException | None] = queue.Queue()
    hand_off = _HandOff(threading.Semaphore(BLOCKS_IN_FLIGHT), threading.Event())
    reader = threading.Thread(
        target=_read_blocks,
        args=(source, tables, blocks, hand_off),
        name="mcap-blocks",
        daemon=True,
    )
    reader.start()
    taken = 0
    try:
        while (block := blocks.get()) is not None:
            if isinstance(block, BaseException):
                raise block
            taken += 1
            if taken % TRIM_EVERY_BLOCKS == 0:
                release_free_memory()
            batch = _block_messages(source, block)
            del block
            if low > 0 or high < 2**64:
                inside = (batch.log_time >= max(low, 0)) & (batch.log_time < min(high, 2**64 - 1))
                batch = batch.rows(inside)
            if len(batch):
                yield batch
            del batch  # the caller is done with it: the reader may start another block
            hand_off.free.release()
    finally:
        hand_off.stop.set()
        hand_off.free.release()
        reader.join()


@dataclasses.dataclass(frozen=True)
class _HandOff:
    """Between the reader and the caller: ``free`` counts the blocks the reader may start
    (BLOCKS_IN_FLIGHT less those the caller has not finished with); ``stop`` ends it.
    """

    free: threading.Semaphore
    stop: threading.Event

    def may_start(self) -> bool:
        """Wait until a block may be started; False once stopped."""
        while not self.free.acquire(timeout=0.1):
            if self.stop.is_set():
                return False
        return not self.stop.is_set()


def _read_blocks(
    source: _Source,
    tables: Iterator[ChunkTable],
    out: queue.Queue[_Block | BaseException | None],
    hand_off: _HandOff,
) -> None:
    """Read and decompress the chunks of ``tables`` a block at a time into ``out`` (then
    None).
    """
    size = source.size
    try:
        for chunks in tables:
            first = 0
            while first < len(chunks) and hand_off.may_start():
                rows = np.arange(first, min(first + BLOCK_ROWS, len(chunks)))
                offsets = chunks.offset[rows].astype(np.int64)
                lengths = chunks.length[rows].astype(np.int64)
                index_lengths = np.minimum(chunks.index_length[rows].astype(np.int64), size)
                n = _block_end(offsets, lengths + index_lengths)
                out.put(
                    _decompressed_block(
                        source, chunks, rows[:n], offsets[:n], lengths[:n], index_lengths[:n]
                    )
                )
                first += n
            if hand_off.stop.is_set():
                return
        out.put(None)
    except BaseException as error:  # handed to the consumer, raised there
        out.put(error)


def _block_end(offsets: np.ndarray, lengths: np.ndarray) -> int:
    """How many of the chunks at ``offsets`` make the next block: consecutive in the file,
    at most BLOCK_BYTES from the first's start (one chunk at least).
    """
    base = offsets[0]
    fits = (offsets + lengths - base <= BLOCK_BYTES) & (offsets >= base)
    increasing = np.concatenate([[True], offsets[1:] > offsets[:-1]])
    good = fits & np.logical_and.accumulate(increasing)
    return max(1, int(np.argmin(good)) if not good.all() else len(good))


def _decompressed_block(  # noqa: PLR0917 (a block's columns, taken together)
    source: _Source,
    chunks: ChunkTable,
    rows: np.ndarray,
    offsets: np.ndarray,
    lengths: np.ndarray,
    index_lengths: np.ndarray,
) -> _Block:
    """The chunks of one block decompressed where their heads are as the suite's (and
    rosbag2's) writer lays them out and their size and CRC check; the rest marked slow.
    """
    base = int(offsets[0])
    span = min(int((offsets + lengths + index_lengths).max()), source.size) - base
    block = os.pread(source.stream.fileno(), span, base)  # positional: the consumer reads too
    if len(block) < int((offsets + lengths).max()) - base:
        nothing = np.zeros(len(rows), dtype=np.int64)
        return _Block(chunks, rows, b"", nothing, nothing, np.zeros(len(rows), dtype=bool))
    view = np.frombuffer(block, dtype=np.uint8)
    at = offsets - base
    fits = (lengths >= ZSTD_CHUNK_HEAD_BYTES) & (lengths <= MAX_CHUNK_BYTES + 1024)
    head = np.zeros((len(rows), ZSTD_CHUNK_HEAD_BYTES), dtype=np.uint8)
    head[fits] = view[at[fits, None] + np.arange(ZSTD_CHUNK_HEAD_BYTES)]
    content_length = _u64(head, 1)
    uncompressed = _u64(head, 25)
    crc = _u32(head, 33)
    fast = (
        fits
        & (head[:, 0] == CHUNK_OPCODE)
        & (content_length == lengths - RECORD_HEAD_BYTES)
        & (_u32(head, 37) == 4)
        & (head[:, 41:45] == np.frombuffer(b"zstd", np.uint8)).all(axis=1)
        & (_u64(head, 45) == lengths - ZSTD_CHUNK_HEAD_BYTES)
        & (uncompressed <= MAX_CHUNK_BYTES)
    )
    parts = _chunk_records(block, at, lengths, uncompressed, fast)
    for k in np.flatnonzero(fast).tolist():  # the records of those whose CRC checks
        if crc[k] and zlib_ng.crc32(parts[k]) != crc[k]:
            fast[k] = False
    declared = np.where(fast, uncompressed, 0)
    ends = np.cumsum(declared)
    starts = ends - declared
    index_at = at + lengths
    return _Block(
        chunks,
        rows,
        b"".join(parts[k] for k in np.flatnonzero(fast).tolist()),
        starts,
        ends,
        fast,
        block,
        index_at,
        np.minimum(index_at + index_lengths, len(block)),
    )


def _chunk_records(
    block: bytes, at: np.ndarray, lengths: np.ndarray, uncompressed: np.ndarray, fast: np.ndarray
) -> dict[int, memoryview | bytes]:
    """The records of the ``fast`` chunks of ``block`` (at ``at``, ``lengths`` bytes
    each), decompressed: all at once, and one by one if any does not decompress to its
    declared size (those marked slow in ``fast``).
    """
    decompressor = zstandard.ZstdDecompressor()
    chunks = np.flatnonzero(fast)
    if not len(chunks):
        return {}
    frames = np.stack([at[chunks] + ZSTD_CHUNK_HEAD_BYTES, lengths[chunks] - ZSTD_CHUNK_HEAD_BYTES])
    try:
        together = decompressor.multi_decompress_to_buffer(
            zstandard.BufferWithSegments(block, frames.T.astype("<u8").tobytes()),
            decompressed_sizes=uncompressed[chunks].astype("<u8").tobytes(),
            threads=1,  # on this thread, the GIL let go: more would take the caller's core
        )
    except zstandard.ZstdError:
        pass
    else:
        # a BufferSegment has the buffer protocol, though its stub does not say so
        return {k: memoryview(together[j]) for j, k in enumerate(chunks.tolist())}  # type: ignore[arg-type]
    memory = memoryview(block)
    parts: dict[int, memoryview | bytes] = {}
    for k in chunks.tolist():
        declared = int(uncompressed[k])
        try:
            records = decompressor.decompress(
                memory[int(at[k]) + ZSTD_CHUNK_HEAD_BYTES : int(at[k] + lengths[k])],
                max_output_size=declared + 1,
            )
        except zstandard.ZstdError:
            fast[k] = False
            continue
        if len(records) != declared:
            fast[k] = False
            continue
        parts[k] = records
    return parts


def _u64(head: np.ndarray, at: int) -> np.ndarray:
    return np.ascontiguousarray(head[:, at : at + 8]).view("<u8").ravel().astype(np.int64)


def _u32(head: np.ndarray, at: int) -> np.ndarray:
    return np.ascontiguousarray(head[:, at : at + 4]).view("<u4").ravel().astype(np.int64)


def _block_messages(source: _Source, block: _Block) -> MessageBatch:
    """The messages of a decompressed block in chunk order: framed in lockstep where the
    chunk read cleanly, record by record where it did not.
    """
    framed = _framed_by_index(block)
    if framed is not None:
        chunk_of, batch = framed
        unknown = ~source.known[batch.channel]
        if unknown.any() or not block.fast.all():  # else every message is kept
            clean = np.ones(len(block.rows), dtype=bool)
            clean[chunk_of[unknown]] = False
            block.fast &= clean
            batch = batch.rows(block.fast[chunk_of])
            chunk_of = chunk_of[block.fast[chunk_of]]
    if block.fast.all() and framed is not None:
        return batch
    parts: list[MessageBatch] = []
    if framed is not None:
        bounds = np.searchsorted(chunk_of, np.arange(len(block.rows) + 1))
    for k in range(len(block.rows)):
        if block.fast[k] and framed is not None:
            parts.append(batch.rows(slice(bounds[k], bounds[k + 1])))
        else:
            parts.extend(_slow_chunk(source, block.chunks, int(block.rows[k])))
    parts = [p for p in parts if len(p)]
    return MessageBatch.joined(parts) if parts else EMPTY


def _slow_chunk(source: _Source, chunks: ChunkTable, row: int) -> Iterator[MessageBatch]:
    """One chunk record by record, as :func:`mcap_reading.indexed_messages` reads it."""
    offset, length = int(chunks.offset[row]), int(chunks.length[row])
    try:
        records = indexed_chunk_records(source.stream, source.size, offset, length)
    except DamagedRecordError as error:
        lost = lost_indexed_chunk(source.stream, source.size, chunks, row, error.reason)
        source.damage.lose(lost)
        return
    yield from batches_of(
        chunk_messages(records, offset, source.schemas, source.channels, source.damage)
    )


def _framed(block: _Block) -> tuple[np.ndarray, MessageBatch] | None:
    """Every record of the block's clean chunks, framed in lockstep: the chunk of each
    message and the messages; chunks whose records do not frame (a length past the
    chunk's end, a record other than a message) marked slow in ``block.fast``.
    """
    chunks = np.flatnonzero(block.fast)
    if not len(chunks) or len(block.records) < RECORD_HEAD_BYTES + MESSAGE_HEAD_BYTES:
        return None
    view = np.frombuffer(block.records, dtype=np.uint8)
    lengths = _unaligned(block.records, "<u8", 1)  # a record's length, by where it starts
    last_head = len(lengths) - 1
    cursor = block.starts[chunks].copy()
    end = block.ends[chunks]
    found_chunk: list[np.ndarray] = []
    found_at: list[np.ndarray] = []
    active = np.flatnonzero(cursor < end)
    bad = np.zeros(len(chunks), dtype=bool)
    while len(active):
        at = cursor[active]
        length = np.minimum(lengths[np.minimum(at, last_head)], MAX_CHUNK_BYTES).astype(np.int64)
        following = at + RECORD_HEAD_BYTES + length
        ok = (view[at] == MESSAGE_OPCODE) & (length >= MESSAGE_HEAD_BYTES)
        ok &= following <= end[active]
        if not ok.all():
            bad[active[~ok]] = True
            active, at, following = active[ok], at[ok], following[ok]
        found_chunk.append(active)
        found_at.append(at)
        cursor[active] = following
        active = active[following < end[active]]
    block.fast[chunks[bad]] = False
    chunk_index = np.concatenate(found_chunk)
    at = np.concatenate(found_at)
    order = np.lexsort((at, chunk_index))
    chunk_index, at = chunk_index[order], at[order]
    body = at + RECORD_HEAD_BYTES
    batch = MessageBatch(
        block.records,
        _unaligned(block.records, "<u2", 0)[body],
        _unaligned(block.records, "<u8", 6)[body],
        body + MESSAGE_HEAD_BYTES,
        body + lengths[at].astype(np.int64),
    )
    return chunks[chunk_index], batch


def _unaligned(buffer: bytes, dtype: str, shift: int) -> np.ndarray:
    """The ``dtype`` value that starts ``shift`` bytes after every byte of ``buffer``."""
    width = np.dtype(dtype).itemsize
    count = len(buffer) - shift - width + 1
    return np.ndarray((max(count, 0),), dtype, buffer, shift, (1,))


MESSAGE_INDEX_OPCODE = 0x07
MESSAGE_INDEX_HEAD_BYTES = 15  # record head, channel id u16, pairs length u32
INDEX_ENTRY_BYTES = 16  # log time u64, offset u64


def _framed_by_index(block: _Block) -> tuple[np.ndarray, MessageBatch] | None:
    """The messages of the block's clean chunks where their message index records (after
    each chunk in the file) frame them: every record a message the indexes name, each
    starting where the one before it ends, from the chunk's start to its end, on the
    channel its index says. Chunks whose indexes do not (none written, schema or channel
    records inside, damage) are framed in lockstep (:func:`_framed`).
    """
    chunks = np.flatnonzero(block.fast)
    if not len(chunks):
        return None
    failed = np.zeros(len(chunks), dtype=bool)
    index = _index_records(block, chunks, failed)
    if not failed.any():
        position = np.sort(index.positions(block.starts[chunks]), kind="stable")
        whole = _framed_whole(block, chunks, position)
        if whole is not None:
            return whole
    entries = index.entries(block, chunks, failed)
    order = np.argsort(entries.position, kind="stable")
    position, chunk, channel = (
        x[order] for x in (entries.position, entries.chunk, entries.channel)
    )
    heads = _verify_chain(block, chunks, position, chunk, channel, failed)
    batch = _messages_at(block.records, position, heads)
    if not failed.any():
        return chunks[chunk], batch
    keep = ~failed[chunk]
    return _with_lockstep(block, chunks[failed], chunks[chunk[keep]], batch.rows(keep))


def _framed_whole(
    block: _Block, chunks: np.ndarray, position: np.ndarray
) -> tuple[np.ndarray, MessageBatch] | None:
    """The block's messages where the records at ``position`` (sorted) tile its records
    exactly: the first at 0, each starting where the one before ends, the last ending at
    the end, every one a message, every chunk beginning with one; then they are what
    lockstep framing finds, whatever else the indexes say. None where they do not (the
    chunks are then checked one by one).
    """
    records = block.records
    if not len(position) or int(position[0]) != 0:
        return None
    heads = _message_heads(records, position)
    if not heads.message.all() or int(heads.following[-1]) != len(records):
        return None
    if not (heads.following[:-1] == position[1:]).all():
        return None
    starts, ends = block.starts[chunks], block.ends[chunks]
    first, last = np.searchsorted(position, starts), np.searchsorted(position, ends)
    filled = ends > starts
    if not (position[np.minimum(first[filled], len(position) - 1)] == starts[filled]).all():
        return None
    return np.repeat(chunks, last - first), _messages_at(records, position, heads)


@dataclasses.dataclass(frozen=True)
class _Heads:
    """The heads of the records at some places: where each ends, whether it is a message
    record (its opcode, a length that holds a message's head, room for that head before
    the end), and its channel id and log time (ns) as a message's.
    """

    following: np.ndarray
    message: np.ndarray
    channel: np.ndarray
    log_time: np.ndarray


HEAD_FIELDS_BYTES = RECORD_HEAD_BYTES + MESSAGE_HEAD_BYTES - 8
"""What is read of a message record's head: opcode, length, channel id, sequence, log time
(not the publish time)."""


def _message_heads(records: bytes, position: np.ndarray) -> _Heads:
    """The heads of the records at ``position`` (sorted) in ``records``, each gathered as
    one value of its bytes: a third of the time of a gather per field (numpy's gathers of
    unaligned values cost the same whatever their width).
    """
    room = len(records) - RECORD_HEAD_BYTES - MESSAGE_HEAD_BYTES  # the last head that fits
    if room < 0 or not len(position):
        nothing = np.zeros(len(position), np.uint16)
        return _Heads(position, nothing.astype(bool), nothing, nothing.astype(np.uint64))
    head = position if int(position[-1]) <= room else np.minimum(position, room)
    gathered = _unaligned(records, f"V{HEAD_FIELDS_BYTES}", 0)[head]

    def field(dtype: str, at: int) -> np.ndarray:
        return np.ndarray((len(head),), dtype, gathered, at, (HEAD_FIELDS_BYTES,))

    lengths = np.minimum(field("<u8", 1), MAX_CHUNK_BYTES)
    message = (field("u1", 0) == MESSAGE_OPCODE) & (lengths >= MESSAGE_HEAD_BYTES)
    if head is not position:
        message &= head == position
    return _Heads(
        position + RECORD_HEAD_BYTES + lengths.astype(np.int64),
        message,
        field("<u2", RECORD_HEAD_BYTES).copy(),
        field("<u8", RECORD_HEAD_BYTES + 6).copy(),
    )


def _messages_at(records: bytes, position: np.ndarray, heads: _Heads) -> MessageBatch:
    """The message records at ``position`` in ``records``, with their ``heads``."""
    return MessageBatch(
        records,
        heads.channel,
        heads.log_time,
        position + RECORD_HEAD_BYTES + MESSAGE_HEAD_BYTES,
        heads.following,
    )


@dataclasses.dataclass(frozen=True)
class _IndexEntries:
    """Per message the indexes name: its chunk (its place in the chunks framed), channel
    and where its record starts in the block's records.
    """

    chunk: np.ndarray
    channel: np.ndarray
    position: np.ndarray


@dataclasses.dataclass(frozen=True)
class _IndexRecords:
    """The message index records after the chunks framed: per record, its chunk (its place
    among them), channel and number of entries; per entry, the offset it names.
    """

    chunk: np.ndarray
    channel: np.ndarray
    counts: np.ndarray
    offset: np.ndarray

    def positions(self, starts: np.ndarray) -> np.ndarray:
        """Where each entry's record starts in the block's records (chunk ``k`` from
        ``starts[k]``), as named: any value, for the caller to check.
        """
        return np.repeat(starts[self.chunk], self.counts) + self.offset.view(np.int64)

    def entries(self, block: _Block, chunks: np.ndarray, failed: np.ndarray) -> _IndexEntries:
        """Each entry's chunk, channel and position; an offset past its chunk's end taken as
        the end, its chunk marked in ``failed``.
        """
        chunk = np.repeat(self.chunk, self.counts)
        start, size = block.starts[chunks], (block.ends - block.starts)[chunks]
        entry_size = np.repeat(size[self.chunk], self.counts).astype(np.uint64)
        offset = self.offset
        beyond = offset >= entry_size
        if beyond.any():
            failed[chunk[beyond]] = True
            offset = np.minimum(offset, entry_size)
        return _IndexEntries(
            chunk,
            np.repeat(self.channel, self.counts),
            np.repeat(start[self.chunk], self.counts) + offset.astype(np.int64),
        )


def _index_records(block: _Block, chunks: np.ndarray, failed: np.ndarray) -> _IndexRecords:
    """The message index records after each of ``chunks`` (read in lockstep, a record per
    step); chunks whose indexes do not frame marked in ``failed``.
    """
    raw = np.frombuffer(block.raw, dtype=np.uint8)
    raw_u64 = _unaligned(block.raw, "<u8", 1)
    raw_u32 = _unaligned(block.raw, "<u4", 11)
    last = max(len(block.raw) - MESSAGE_INDEX_HEAD_BYTES, 0)
    cursor = block.index_at[chunks].copy()
    end = block.index_end[chunks]
    found: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    active = np.flatnonzero(cursor < end)
    while len(active):
        at = cursor[active]
        safe = np.minimum(at, last)
        length = np.minimum(raw_u64[safe], MAX_CHUNK_BYTES).astype(np.int64)
        pairs = raw_u32[safe].astype(np.int64)
        ok = (at <= last) & (raw[safe] == MESSAGE_INDEX_OPCODE)
        ok &= (length == pairs + 6) & (pairs % INDEX_ENTRY_BYTES == 0)
        ok &= at + RECORD_HEAD_BYTES + length <= end[active]
        if not ok.all():
            failed[active[~ok]] = True
            active, at, length, pairs, safe = (x[ok] for x in (active, at, length, pairs, safe))
        found.append((active, at + MESSAGE_INDEX_HEAD_BYTES, pairs // INDEX_ENTRY_BYTES, safe))
        cursor[active] = at + RECORD_HEAD_BYTES + length
        active = active[cursor[active] < end[active]]
    if not found:
        empty = np.zeros(0, np.int64)
        return _IndexRecords(empty, empty.astype(np.uint16), empty, empty.astype(np.uint64))
    columns = zip(*found, strict=True)
    record_chunk, entries_at, counts, record_at = (np.concatenate(x) for x in columns)
    before = np.cumsum(counts) - counts
    entry_at = np.repeat(entries_at - INDEX_ENTRY_BYTES * before, counts)
    entry_at += INDEX_ENTRY_BYTES * np.arange(len(entry_at))
    return _IndexRecords(
        record_chunk,
        _unaligned(block.raw, "<u2", 9)[record_at],
        counts,
        _unaligned(block.raw, "<u8", 8)[entry_at],
    )


def _verify_chain(  # noqa: PLR0917 (the columns of the entries, sorted together)
    block: _Block,
    chunks: np.ndarray,
    position: np.ndarray,
    entry_chunk: np.ndarray,
    entry_channel: np.ndarray,
    failed: np.ndarray,
) -> _Heads:
    """The heads of the named message records (``position`` sorted); chunks whose records
    the entries do not frame from start to end, each a message on its entry's channel,
    marked in ``failed``.
    """
    heads = _message_heads(block.records, position)
    if not len(position):
        failed |= block.ends[chunks] > block.starts[chunks]
        return heads
    following = heads.following
    good = heads.message & (heads.channel == entry_channel)
    same_chunk = entry_chunk[1:] == entry_chunk[:-1]
    good[:-1] &= (following[:-1] == position[1:]) | ~same_chunk
    first = np.flatnonzero(np.concatenate([[True], ~same_chunk]))  # of each chunk's run
    last = np.concatenate([first[1:] - 1, [len(position) - 1]])
    good[first] &= position[first] == block.starts[chunks][entry_chunk[first]]
    good[last] &= following[last] == block.ends[chunks][entry_chunk[last]]
    failed[entry_chunk[~good]] = True
    named = np.zeros(len(chunks), dtype=bool)
    named[entry_chunk] = True
    failed |= ~named & (block.ends[chunks] > block.starts[chunks])
    return heads


def _with_lockstep(
    block: _Block, retried: np.ndarray, chunk_of: np.ndarray, batch: MessageBatch
) -> tuple[np.ndarray, MessageBatch]:
    """The ``retried`` chunks framed in lockstep, their messages put among ``batch``'s in
    chunk order.
    """
    block.fast[retried] = False
    retry = _Block(
        block.chunks, block.rows, block.records, block.starts, block.ends, np.zeros_like(block.fast)
    )
    retry.fast[retried] = True
    framed = _framed(retry)
    block.fast[retried] = retry.fast[retried]
    if framed is None:
        return chunk_of, batch
    again_of, again = framed
    joined = MessageBatch.joined([batch, again])
    together = np.concatenate([chunk_of, again_of])
    order = np.argsort(together, kind="stable")
    return together[order], joined.rows(order)
