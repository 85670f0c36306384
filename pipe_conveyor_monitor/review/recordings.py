"""Reading the supervisor's MCAP files back: the split parts of one run as one stream, in
log-time order, decoded from the definitions inside the files (mcap-ros2-support), one file
in memory at a time.

A file that was never finished (the recorder was killed), or whose summary is damaged, is
read linearly up to its first damaged record, and the reader says how much it recovered and
where it stopped; its metadata records are found on the way. A damaged chunk (its CRC, its
compression, its declared size) is skipped and named, with the messages and the span it
held, and the chunks after it are read (:mod:`mcap_reading`). A message whose bytes are
not of its type is :class:`UnreadableMessageError`. A file that is not a regular file, not
MCAP, or holds nothing, is a :class:`ReviewError`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import heapq
import os
import stat
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import BinaryIO, TypeVar

import numpy as np
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from pipe_conveyor_monitor.core.cdr_fields import (
    STAMPED_BODY_BYTES,
    CdrLayoutError,
    StatusFields,
    diagnostic_status,
    first_float64,
    stamped_first_float64,
)
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.review.chunk_batches import MessageBatch, batches_of, indexed_batches
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.mcap_reading import (
    DamagedRecordError,
    DamageLog,
    FileIndex,
    Found,
    LostChunk,
    in_log_time_order,
    indexed_messages,
    linear_messages,
    read_index,
)

__all__ = [
    "FileBatch",
    "FileSummary",
    "RecordedChannel",
    "RecordedMessage",
    "Recordings",
    "UnreadableMessageError",
]

MAGIC = b"\x89MCAP0\r\n"
DIAGNOSTIC_STATUS = "diagnostic_msgs/msg/DiagnosticStatus"
T = TypeVar("T")


class UnreadableMessageError(ReviewError):
    """A recorded message whose bytes are not a message of its type (recorded as they came:
    the supervisor records what it refused, too), or of a type the file cannot decode.
    """


@dataclasses.dataclass(frozen=True)
class RecordedMessage:
    """One message: topic, type, log time (ns), and a decoder of its bytes."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes
    _decode: Callable[[bytes], SimpleNamespace] | None

    def decoded(self) -> SimpleNamespace:
        """The message, decoded with the definition recorded in its file.

        Raises:
            UnreadableMessageError: no definition, or bytes that are not of it.
        """
        if self._decode is None:
            raise UnreadableMessageError(self._unreadable("no definition of it in the file"))
        try:
            return self._decode(self.data)
        except Exception as error:  # a decoder's complaint about the bytes
            raise UnreadableMessageError(self._unreadable(repr(error))) from None

    def stamped_value(self) -> tuple[int, str, float]:
        """(stamp in ns, frame id, ``wrench.force.x`` or ``vector.x``) of a WrenchStamped or
        Vector3Stamped: read from the bytes (the types' layout is fixed), or decoded (another
        encapsulation).

        Raises:
            UnreadableMessageError: bytes that are not such a message.
        """
        body_bytes = STAMPED_BODY_BYTES.get(self.type_name)
        if body_bytes is not None:
            with contextlib.suppress(CdrLayoutError):
                return stamped_first_float64(self.data, body_bytes)
        message = self.decoded()
        try:
            stamp = int(message.header.stamp.sec) * NS_PER_S + int(message.header.stamp.nanosec)
            first = message.wrench.force if hasattr(message, "wrench") else message.vector
            return stamp, str(message.header.frame_id), float(first.x)
        except (AttributeError, TypeError, ValueError):
            raise UnreadableMessageError(
                self._unreadable("not a stamped force or strain")
            ) from None

    def float_value(self) -> float:
        """The value of a std_msgs/Float64 (read from the bytes, or decoded).

        Raises:
            UnreadableMessageError: bytes that are not a Float64.
        """
        if self.type_name == "std_msgs/msg/Float64":
            with contextlib.suppress(CdrLayoutError):
                return first_float64(self.data)
        try:
            return float(self.decoded().data)
        except (AttributeError, TypeError, ValueError):
            raise UnreadableMessageError(self._unreadable("not a std_msgs/msg/Float64")) from None

    def status_fields(self) -> StatusFields:
        """The fields of a diagnostic_msgs/DiagnosticStatus (read from the bytes, or
        decoded).

        Raises:
            UnreadableMessageError: bytes that are not a DiagnosticStatus.
        """
        if self.type_name == DIAGNOSTIC_STATUS:
            with contextlib.suppress(CdrLayoutError):
                return diagnostic_status(self.data)
        status = self.decoded()
        try:
            level = status.level[0] if isinstance(status.level, bytes) else status.level
            return StatusFields(
                level,
                str(getattr(status, "name", "")),
                str(status.message),
                str(status.hardware_id),
                [(str(kv.key), str(kv.value)) for kv in status.values],
            )
        except (AttributeError, TypeError, IndexError):
            raise UnreadableMessageError(f"{self.topic}: not a diagnostic status") from None

    def _unreadable(self, reason: str) -> str:
        return (
            f"{self.topic} at log time {self.log_time_ns / NS_PER_S:.6f} s, recorded as "
            f"{self.type_name or 'no type'}: {reason}"
        )


@dataclasses.dataclass(frozen=True)
class RecordedChannel:
    """A recorded topic: its type and the QoS its publishers offered (rosbag2's YAML)."""

    topic: str
    type_name: str
    offered_qos_profiles: str


@dataclasses.dataclass(frozen=True)
class FileBatch:
    """A batch of one file's messages (its number in :attr:`Recordings.paths`), with the
    channels and schemas its channel ids refer to.
    """

    file: int
    messages: MessageBatch
    channels: dict[int, Channel]
    schemas: dict[int, Schema]

    @functools.cached_property
    def channel_rows(self) -> dict[int, np.ndarray]:
        """The rows of each channel id in the batch, in order: one radix sort of the ids
        for every reader of the batch.
        """
        channel = self.messages.channel
        order = np.argsort(channel, kind="stable")
        counts = np.bincount(channel)
        (present,) = np.nonzero(counts)
        ends = np.cumsum(counts[present]).tolist()
        starts = [0, *ends[:-1]]
        return {c: order[a:b] for c, a, b in zip(present.tolist(), starts, ends, strict=True)}

    def rows_on(self, channel_ids: Iterable[int]) -> np.ndarray:
        """The rows on any of ``channel_ids``, in order."""
        parts = [self.channel_rows[c] for c in channel_ids if c in self.channel_rows]
        if len(parts) > 1:
            return np.sort(np.concatenate(parts))
        return parts[0] if parts else np.zeros(0, np.int64)


@dataclasses.dataclass
class FileSummary:
    """What was read of one file: messages, whether it was finished, where reading stopped
    (a truncated file), the chunks skipped as damaged, why its summary was not used (a
    damaged one), its metadata records.
    """

    path: Path
    messages: int = 0
    finished: bool = True
    stopped: str | None = None
    lost: list[LostChunk] = dataclasses.field(default_factory=list)
    summary_damage: str | None = None
    metadata: Mapping[str, Mapping[str, str]] = dataclasses.field(default_factory=dict)


class Recordings:
    """The split parts of one run (or several runs), read as one stream in log-time order."""

    def __init__(self, paths: Iterable[Path]) -> None:
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise ReviewError("no recording given")
        self._sizes = [_checked_size(path) for path in self.paths]
        self.files: list[FileSummary] = [FileSummary(path) for path in self.paths]
        self._damage = [DamageLog() for _ in self.paths]
        self.unreadable: dict[str, tuple[int, str]] = {}
        """Per topic, messages skipped as unreadable: how many, and the first one's reason."""
        self._unreadable_seen: set[tuple[str, int]] = set()
        self._mistyped: set[str] = set()
        self._decoders = DecoderFactory()
        self._batch_decoders: dict[tuple[int, int], Callable[[bytes], SimpleNamespace] | None] = {}
        self._indexes: dict[int, FileIndex | None] = {}
        self._catalogues: dict[int, _Catalogue] = {}

    def mistyped(self, topic: str, count: int, reason: str) -> None:
        """Count all ``count`` messages of ``topic`` as unreadable: it is of another type."""
        self._mistyped.add(topic)
        self.unreadable[topic] = (count, f"{topic}: {reason}")

    def skip_unreadable(self, message: RecordedMessage, error: UnreadableMessageError) -> None:
        """Count ``message`` as unreadable (once, however many passes meet it)."""
        key = (message.topic, message.log_time_ns)
        if key in self._unreadable_seen or message.topic in self._mistyped:
            return
        self._unreadable_seen.add(key)
        count, first = self.unreadable.get(message.topic, (0, str(error)))
        self.unreadable[message.topic] = (count + 1, first)

    def damage_note(self) -> str:
        """What reading skipped or stopped at so far, for an error message ("" if nothing)."""
        said = [
            f"{f.path.name}: {c.reason} (chunk at byte {c.offset})"
            for f, damage in zip(self.files, self._damage, strict=True)
            for c in damage.lost
        ]
        said += [f"{f.path.name}: {f.summary_damage}" for f in self.files if f.summary_damage]
        said += [
            f"{f.path.name}: {f.stopped}"
            for f in self.files
            if f.stopped and f.stopped.startswith("damage")
        ]
        return "; skipped: " + "; ".join(said[:3]) if said else ""

    def channels(self) -> dict[str, RecordedChannel]:
        """Every topic of the files (as the first file that has it recorded it)."""
        found: dict[str, RecordedChannel] = {}
        for number in range(len(self.paths)):
            for channel in self._catalogue(number).channels:
                found.setdefault(channel.topic, channel)
        return found

    def span_ns(self) -> tuple[int, int]:
        """When the earliest and the latest message of the files were logged (ns).

        Raises:
            ReviewError: no file holds a message.
        """
        spans = [span for n in range(len(self.paths)) if (span := self._catalogue(n).span_ns)]
        if not spans:
            raise ReviewError(f"{', '.join(map(str, self.paths))}: no messages{self.damage_note()}")
        return min(s[0] for s in spans), max(s[1] for s in spans)

    def messages(
        self, *, start_ns: int | None = None, end_ns: int | None = None
    ) -> Iterator[RecordedMessage]:
        """Every message of every file in log-time order (files may overlap), within
        [``start_ns``, ``end_ns``) if given.
        """
        streams = [self._file_messages(n, start_ns, end_ns) for n in range(len(self.paths))]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda m: m.log_time_ns)

    def _index(self, number: int, stream: BinaryIO) -> FileIndex | None:
        if number not in self._indexes:
            summary = self.files[number]
            try:
                self._indexes[number] = read_index(stream, self._sizes[number], self.paths[number])
            except DamagedRecordError as error:
                summary.summary_damage = str(error)
                self._indexes[number] = None
            index = self._indexes[number]
            summary.finished = index is not None
            # a linear read fills the damage log's metadata as it meets the records
            summary.metadata = (
                index.metadata if index is not None else self._damage[number].metadata
            )
        return self._indexes[number]

    def _catalogue(self, number: int) -> _Catalogue:
        if number not in self._catalogues:
            with self.paths[number].open("rb") as stream:
                index = self._index(number, stream)
                self._catalogues[number] = (
                    _Catalogue.of_index(index)
                    if index is not None
                    else _Catalogue.of_stream(stream, self._sizes[number], self._damage[number])
                )
        return self._catalogues[number]

    def _file_messages(
        self, number: int, start_ns: int | None, end_ns: int | None
    ) -> Iterator[RecordedMessage]:
        summary = self.files[number]
        summary.messages = 0
        size, damage = self._sizes[number], self._damage[number]
        with summary.path.open("rb") as stream:
            index = self._index(number, stream)
            found: Iterable[Found]
            if index is not None and (len(index.chunks) or not index.message_count):
                found = indexed_messages(
                    stream, size, index, damage, start_ns=start_ns, end_ns=end_ns
                )
            else:
                found = _within(linear_messages(stream, size, damage), start_ns, end_ns)
            yield from self._decoded(
                summary, in_log_time_order(_up_to_damage(summary, found, damage, size))
            )

    def batches(
        self,
        *,
        start_ns: int | None = None,
        end_ns: int | None = None,
        windows: list[tuple[int, int]] | None = None,
    ) -> Iterator[FileBatch]:
        """Every message of every file within [``start_ns``, ``end_ns``) if given, in
        columns, file by file, each in file order (not log-time order): what
        :meth:`messages` reads, with the same damage noted, a block of chunks at a time.
        With ``windows`` ([start, end) log times, ns), the messages of the chunks that meet
        them instead (a file without a summary: all of them), in the order
        :meth:`messages` reads a window's.
        """
        for number, summary in enumerate(self.files):
            summary.messages = 0
            size, damage = self._sizes[number], self._damage[number]
            with summary.path.open("rb") as stream:
                index = self._index(number, stream)
                channels: dict[int, Channel] = {}
                schemas: dict[int, Schema] = {}
                found: Iterable[MessageBatch]
                if index is not None and (len(index.chunks) or not index.message_count):
                    channels |= index.channels
                    schemas |= index.schemas
                    found = indexed_batches(
                        stream,
                        size,
                        index,
                        damage,
                        start_ns=start_ns,
                        end_ns=end_ns,
                        windows=windows,
                        channels=channels,
                        schemas=schemas,
                    )
                else:
                    found = batches_of(
                        _within(linear_messages(stream, size, damage), start_ns, end_ns),
                        channels=channels,
                        schemas=schemas,
                    )
                for batch in _up_to_damage(summary, found, damage, size):
                    summary.messages += len(batch)
                    yield FileBatch(number, batch, channels, schemas)

    def message_of(self, batch: FileBatch, row: int) -> RecordedMessage:
        """The message in ``row`` of ``batch``, with its decoder."""
        channel = batch.channels[int(batch.messages.channel[row])]
        schema = batch.schemas.get(channel.schema_id)
        key = (batch.file, channel.id)
        if key not in self._batch_decoders:
            try:
                decoder = self._decoders.decoder_for(channel.message_encoding, schema)
            except Exception:  # a definition its parser cannot take
                decoder = None
            self._batch_decoders[key] = decoder
        return RecordedMessage(
            channel.topic,
            schema.name if schema else "",
            int(batch.messages.log_time[row]),
            batch.messages.data(row),
            self._batch_decoders[key],
        )

    def _decoded(self, summary: FileSummary, found: Iterable[Found]) -> Iterator[RecordedMessage]:
        cache: dict[int, Callable[[bytes], SimpleNamespace] | None] = {}
        for channel, schema, log_time, data in found:
            if channel.id not in cache:
                try:
                    cache[channel.id] = self._decoders.decoder_for(channel.message_encoding, schema)
                except Exception:  # a definition its parser cannot take
                    cache[channel.id] = None
            summary.messages += 1
            yield RecordedMessage(
                channel.topic, schema.name if schema else "", log_time, data, cache[channel.id]
            )


def _within(found: Iterable[Found], start_ns: int | None, end_ns: int | None) -> Iterable[Found]:
    if start_ns is None and end_ns is None:
        return found
    low = start_ns if start_ns is not None else -1
    high = end_ns if end_ns is not None else 2**63
    return (item for item in found if low <= item[2] < high)


def _up_to_damage(
    summary: FileSummary, found: Iterable[T], damage: DamageLog, size: int
) -> Iterator[T]:
    """``found`` until the file's damage, noted in ``summary.stopped``; the chunks skipped
    on the way in ``summary.lost``.
    """
    summary.stopped = None
    try:
        yield from found
    except DamagedRecordError as error:
        summary.stopped = (
            f"the last record is cut short at byte {size} (the recorder stopped while writing it)"
            if error.truncated
            else f"damage at byte {error.offset}: {error.reason}"
        )
    else:
        if not summary.finished:
            summary.stopped = "the end of the file, which has no summary"
    finally:
        summary.lost = sorted(damage.lost, key=lambda c: c.offset)


@dataclasses.dataclass(frozen=True)
class _Catalogue:
    """A file's channels and span of log times (None: no messages)."""

    channels: list[RecordedChannel]
    span_ns: tuple[int, int] | None

    @classmethod
    def of_index(cls, index: FileIndex) -> _Catalogue:
        return cls(
            [_channel(c, index.schemas.get(c.schema_id)) for c in index.channels.values()],
            index.span_ns,
        )

    @classmethod
    def of_stream(cls, stream: BinaryIO, size: int, damage: DamageLog) -> _Catalogue:
        """Read up to the damage of a file without (usable) summary."""
        channels: dict[int, RecordedChannel] = {}
        first: int | None = None
        last: int | None = None
        try:
            for channel, schema, log_time, _ in linear_messages(stream, size, damage):
                if channel.id not in channels:
                    channels[channel.id] = _channel(channel, schema)
                first = log_time if first is None else min(first, log_time)
                last = log_time if last is None else max(last, log_time)
        except DamagedRecordError:
            pass  # the damage: what came before it is the catalogue
        span = (first, last) if first is not None and last is not None else None
        return cls(list(channels.values()), span)


def _channel(channel: Channel, schema: Schema | None) -> RecordedChannel:
    return RecordedChannel(
        channel.topic,
        schema.name if schema else "",
        channel.metadata.get("offered_qos_profiles", ""),
    )


def _checked_size(path: Path) -> int:
    """The size (bytes) of the MCAP file at ``path``, opened only when it is a regular file
    (a FIFO or a device would block or never end).
    """
    try:
        status = path.stat()
        if not stat.S_ISREG(status.st_mode):
            raise ReviewError(f"{path}: not a regular file")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as stream:
            head = stream.read(len(MAGIC))
    except OSError as error:
        raise ReviewError(f"{path}: cannot read: {error.strerror}") from error
    if head != MAGIC:
        raise ReviewError(f"{path}: not an MCAP file")
    return status.st_size
