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
import struct
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import BinaryIO

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = ["FileSummary", "RecordedChannel", "RecordedMessage", "Recordings"]

MAGIC = b"\x89MCAP0\r\n"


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

    def channels(self) -> dict[str, RecordedChannel]:
        """Every topic of the files (as the first file that has it recorded it)."""
        found: dict[str, RecordedChannel] = {}
        for path in self.paths:
            for channel in _catalogue(path)[0]:
                found.setdefault(channel.topic, channel)
        return found

    def span_ns(self) -> tuple[int, int]:
        """When the earliest and the latest message of the files were logged (ns).

        Raises:
            ToolInputError: no file holds a message.
        """
        spans = [span for path in self.paths if (span := _catalogue(path)[1]) is not None]
        if not spans:
            raise ToolInputError(f"{', '.join(map(str, self.paths))}: no messages")
        return min(s[0] for s in spans), max(s[1] for s in spans)

    def messages(
        self, *, start_ns: int | None = None, end_ns: int | None = None
    ) -> Iterator[RecordedMessage]:
        """Every message of every file in log-time order (files may overlap), within
        [``start_ns``, ``end_ns``) if given.
        """
        streams = [self._file_messages(i, start_ns, end_ns) for i in range(len(self.paths))]
        yield from heapq.merge(*streams, key=lambda m: m.log_time_ns)

    def _file_messages(
        self, index: int, start_ns: int | None, end_ns: int | None
    ) -> Iterator[RecordedMessage]:
        summary = self.files[index]
        summary.messages = 0
        with summary.path.open("rb") as stream:
            finished = _has_summary(stream)
            summary.finished = finished
            if finished:
                reader = make_reader(stream)
                summary.metadata = {
                    record.name: dict(record.metadata) for record in reader.iter_metadata()
                }
                records = reader.iter_messages(starting_at=start_ns, ending_before=end_ns)
                yield from self._decoded(summary, records)
            else:
                yield from self._recovered(summary, stream, start_ns, end_ns)

    def _decoded(
        self,
        summary: FileSummary,
        records: Iterable[tuple[Schema | None, Channel, Message]],
    ) -> Iterator[RecordedMessage]:
        cache: dict[int, Callable[[bytes], SimpleNamespace] | None] = {}
        for schema, channel, message in records:
            if channel.id not in cache:
                cache[channel.id] = self._decoders.decoder_for(channel.message_encoding, schema)
            summary.messages += 1
            yield RecordedMessage(
                channel.topic,
                schema.name if schema else "",
                message.log_time,
                message.data,
                cache[channel.id],
            )

    def _recovered(
        self, summary: FileSummary, stream: BinaryIO, start_ns: int | None, end_ns: int | None
    ) -> Iterator[RecordedMessage]:
        """A file without summary: linearly, in file order (the recorder wrote in arrival
        order), up to the first damage.
        """
        reader = NonSeekingReader(stream)
        records = reader.iter_messages(
            starting_at=start_ns, ending_before=end_ns, log_time_order=False
        )
        try:
            yield from self._decoded(summary, records)
        except (McapError, EOFError, ValueError, struct.error) as error:
            size = summary.path.stat().st_size
            summary.stopped = (
                f"{str(error) or type(error).__name__} before byte {size}"
                if str(error)
                else f"the last record is cut short at byte {size} (the recorder stopped "
                "while writing it)"
            )
        if summary.stopped is None:
            summary.stopped = "the end of the file, which has no summary"


def _catalogue(path: Path) -> tuple[list[RecordedChannel], tuple[int, int] | None]:
    """A file's channels and span of log times (None: no messages): from its summary, or
    read up to its damage.
    """
    with path.open("rb") as stream:
        if _has_summary(stream):
            summary = make_reader(stream).get_summary()
            if summary is not None:
                schemas = summary.schemas
                channels = [
                    _channel(c, schemas.get(c.schema_id)) for c in summary.channels.values()
                ]
                stats = summary.statistics
                if stats is None or stats.message_count == 0:
                    return channels, None
                return channels, (stats.message_start_time, stats.message_end_time)
        stream.seek(0)
        return _catalogue_of_stream(stream)


def _catalogue_of_stream(
    stream: BinaryIO,
) -> tuple[list[RecordedChannel], tuple[int, int] | None]:
    schemas: dict[int, Schema] = {}
    channels: list[RecordedChannel] = []
    first: int | None = None
    last: int | None = None
    try:
        for record in StreamReader(stream).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels.append(_channel(record, schemas.get(record.schema_id)))
            elif isinstance(record, Message):
                first = record.log_time if first is None else min(first, record.log_time)
                last = record.log_time if last is None else max(last, record.log_time)
    except (McapError, EOFError, ValueError, struct.error):
        pass  # the damage: what came before it is the catalogue
    return channels, (first, last) if first is not None and last is not None else None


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
