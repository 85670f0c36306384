"""Reading the supervisor's MCAP files back: the split parts of one run as one stream, in
log-time order, decoded from the definitions inside the files (mcap-ros2-support), one file
in memory at a time.

A file that was never finished (the recorder was killed) has no index: it is read linearly
up to its first damaged record, and the reader says how much it recovered and where it
stopped. A file that is not MCAP, or holds nothing, is a :class:`ToolInputError`.
"""

from __future__ import annotations

import dataclasses
import heapq
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import BinaryIO

from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from pipe_conveyor_monitor.recording.cdr_fields import (
    STAMPED_BODY_BYTES,
    CdrLayoutError,
    first_float64,
    stamped_first_float64,
)
from pipe_conveyor_monitor.review.mcap_reading import (
    DAMAGE,
    FileIndex,
    Found,
    in_log_time_order,
    linear_messages,
    window_messages,
)
from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = ["FileSummary", "RecordedChannel", "RecordedMessage", "Recordings"]

MAGIC = b"\x89MCAP0\r\n"


NS_PER_S = 1_000_000_000


@dataclasses.dataclass(frozen=True)
class RecordedMessage:
    """One message: topic, type, log time (ns), and a decoder of its bytes."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes
    _decode: Callable[[bytes], SimpleNamespace] | None

    def decoded(self) -> SimpleNamespace:
        """The message, decoded with the definition recorded in its file."""
        if self._decode is None:
            raise ToolInputError(f"{self.topic}: no definition of {self.type_name} in the file")
        return self._decode(self.data)

    def stamped_value(self) -> tuple[int, str, float]:
        """(stamp in ns, frame id, ``wrench.force.x`` or ``vector.x``) of a WrenchStamped or
        Vector3Stamped: read from the bytes (the types' layout is fixed), or decoded.
        """
        body_bytes = STAMPED_BODY_BYTES.get(self.type_name)
        if body_bytes is not None:
            try:
                return stamped_first_float64(self.data, body_bytes)
            except CdrLayoutError:
                pass
        message = self.decoded()
        stamp = int(message.header.stamp.sec) * NS_PER_S + int(message.header.stamp.nanosec)
        first = message.wrench.force if hasattr(message, "wrench") else message.vector
        return stamp, str(message.header.frame_id), float(first.x)

    def float_value(self) -> float:
        """The value of a std_msgs/Float64 (read from the bytes, or decoded)."""
        if self.type_name == "std_msgs/msg/Float64":
            try:
                return first_float64(self.data)
            except CdrLayoutError:
                pass
        return float(self.decoded().data)


@dataclasses.dataclass(frozen=True)
class RecordedChannel:
    """A recorded topic: its type and the QoS its publishers offered (rosbag2's YAML)."""

    topic: str
    type_name: str
    offered_qos_profiles: str


@dataclasses.dataclass
class FileSummary:
    """What was read of one file: messages, whether it was finished, where reading stopped
    (a truncated file), its metadata records.
    """

    path: Path
    messages: int = 0
    finished: bool = True
    stopped: str | None = None
    metadata: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)


class Recordings:
    """The split parts of one run (or several runs), read as one stream in log-time order."""

    def __init__(self, paths: Iterable[Path]) -> None:
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise ToolInputError("no recording given")
        for path in self.paths:
            _check_mcap(path)
        self.files: list[FileSummary] = [FileSummary(path) for path in self.paths]
        self._decoders = DecoderFactory()
        self._indexes: dict[int, FileIndex | None] = {}
        self._catalogues: dict[int, _Catalogue] = {}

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
            ToolInputError: no file holds a message.
        """
        spans = [span for n in range(len(self.paths)) if (span := self._catalogue(n).span_ns)]
        if not spans:
            raise ToolInputError(f"{', '.join(map(str, self.paths))}: no messages")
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
            self._indexes[number] = FileIndex.read(stream) if _has_summary(stream) else None
            stream.seek(0)
        return self._indexes[number]

    def _catalogue(self, number: int) -> _Catalogue:
        if number not in self._catalogues:
            with self.paths[number].open("rb") as stream:
                index = self._index(number, stream)
                self._catalogues[number] = (
                    _Catalogue.of_index(index)
                    if index is not None
                    else _Catalogue.of_stream(stream)
                )
        return self._catalogues[number]

    def _file_messages(
        self, number: int, start_ns: int | None, end_ns: int | None
    ) -> Iterator[RecordedMessage]:
        summary = self.files[number]
        summary.messages = 0
        with summary.path.open("rb") as stream:
            index = self._index(number, stream)
            summary.finished = index is not None
            if index is not None:
                summary.metadata = index.metadata
            found: Iterable[Found]
            if index is not None and index.span_ns and (start_ns or end_ns):
                found = window_messages(
                    stream,
                    index,
                    start_ns if start_ns is not None else index.span_ns[0],
                    end_ns if end_ns is not None else index.span_ns[1] + 1,
                )
            else:
                found = _within(linear_messages(stream), start_ns, end_ns)
            yield from self._decoded(summary, in_log_time_order(_up_to_damage(summary, found)))

    def _decoded(self, summary: FileSummary, found: Iterable[Found]) -> Iterator[RecordedMessage]:
        cache: dict[int, Callable[[bytes], SimpleNamespace] | None] = {}
        for channel, schema, log_time, data in found:
            if channel.id not in cache:
                cache[channel.id] = self._decoders.decoder_for(channel.message_encoding, schema)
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


def _up_to_damage(summary: FileSummary, found: Iterable[Found]) -> Iterator[Found]:
    """``found`` until the file's damage, noted in ``summary.stopped``."""
    summary.stopped = None
    try:
        yield from found
    except DAMAGE as error:
        size = summary.path.stat().st_size
        summary.stopped = (
            f"{error} before byte {size}"
            if str(error)
            else f"the last record is cut short at byte {size} (the recorder stopped "
            "while writing it)"
        )
        return
    if not summary.finished:
        summary.stopped = "the end of the file, which has no summary"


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
    def of_stream(cls, stream: BinaryIO) -> _Catalogue:
        """Read up to the damage of a file without summary."""
        channels: dict[int, RecordedChannel] = {}
        first: int | None = None
        last: int | None = None
        try:
            for channel, schema, log_time, _ in linear_messages(stream):
                if channel.id not in channels:
                    channels[channel.id] = _channel(channel, schema)
                first = log_time if first is None else min(first, log_time)
                last = log_time if last is None else max(last, log_time)
        except DAMAGE:
            pass  # the damage: what came before it is the catalogue
        span = (first, last) if first is not None and last is not None else None
        return cls(list(channels.values()), span)


def _channel(channel: Channel, schema: Schema | None) -> RecordedChannel:
    return RecordedChannel(
        channel.topic,
        schema.name if schema else "",
        channel.metadata.get("offered_qos_profiles", ""),
    )


def _check_mcap(path: Path) -> None:
    try:
        with path.open("rb") as stream:
            head = stream.read(len(MAGIC))
    except OSError as error:
        raise ToolInputError(f"{path}: cannot read: {error.strerror}") from error
    if head != MAGIC:
        raise ToolInputError(f"{path}: not an MCAP file")


def _has_summary(stream: BinaryIO) -> bool:
    """Whether the file ends with a footer and the closing magic (it was finished)."""
    stream.seek(0, 2)
    size = stream.tell()
    if size < 2 * len(MAGIC) + 29:
        stream.seek(0)
        return False
    stream.seek(size - len(MAGIC))
    finished = stream.read(len(MAGIC)) == MAGIC
    stream.seek(0)
    return finished
