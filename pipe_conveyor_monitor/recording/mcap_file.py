"""One MCAP file being written as rosbag2 writes it: profile ``ros2``, per type a schema
with encoding ``ros2msg`` and the complete definition, per topic a channel with message
encoding ``cdr`` and metadata ``offered_qos_profiles``, zstd chunks; and what is known of
it (messages out in the file, messages in the chunk in progress, whether an incident was
open while it was written).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterable
from pathlib import Path

from mcap.writer import CompressionType, Writer

from pipe_conveyor_monitor.recording.files import CheckedStream

__all__ = ["ChannelSpec", "Metadata", "RecordingFile"]

Metadata = dict[str, dict[str, str]]
"""MCAP metadata records by name."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class ChannelSpec:
    """One topic: its type (``package/msg/Name``), complete ros2msg definition and the
    ``offered_qos_profiles`` YAML.
    """

    topic: str
    type_name: str
    definition: str
    offered_qos: str


@dataclasses.dataclass
class RecordingFile:
    """A file open for writing at ``path`` through ``stream``; ``started_ns`` on the clock
    that names files. Its writes raise OSError as the disk does.
    """

    path: Path
    stream: CheckedStream
    writer: Writer
    started_ns: int
    channel_ids: dict[str, int] = dataclasses.field(default_factory=dict)
    written: int = 0
    """Messages out in the file (in complete chunks)."""
    pending: int = 0
    """Messages in the chunk in progress."""
    incident: bool = False

    @classmethod
    def start(
        cls,
        path: Path,
        fd: int,
        started_ns: int,
        *,
        chunk_bytes: int,
        channels: Iterable[ChannelSpec],
        metadata: Metadata,
        incident: bool,
    ) -> RecordingFile:
        """The file on ``fd`` (its own from now on), its header, channels and metadata
        written.
        """
        stream = CheckedStream(fd)
        writer = Writer(
            stream,  # type: ignore[arg-type]
            chunk_size=chunk_bytes,
            compression=CompressionType.ZSTD,
        )
        file = cls(path, stream, writer, started_ns, incident=incident)
        try:
            writer.start(profile="ros2", library="pipe_conveyor_monitor")
            for spec in channels:
                file.register(spec)
            for name, data in metadata.items():
                file.add_metadata(name, data)
        except OSError:
            stream.close()
            raise
        return file

    def register(self, spec: ChannelSpec) -> None:
        """A schema and a channel for ``spec``'s topic."""
        schema_id = self.writer.register_schema(
            name=spec.type_name, encoding="ros2msg", data=spec.definition.encode("utf-8")
        )
        self.channel_ids[spec.topic] = self.writer.register_channel(
            topic=spec.topic,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={"offered_qos_profiles": spec.offered_qos},
        )

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record ``name``."""
        self.writer.add_metadata(name, data)

    def add_message(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """One serialized message of a registered topic, into the chunk in progress."""
        self.writer.add_message(
            channel_id=self.channel_ids[topic],
            log_time=log_time_ns,
            publish_time=publish_time_ns,
            data=data,
        )
        self.pending += 1

    def flush(self) -> None:
        """Write out the chunk in progress."""
        self.writer.flush()

    def settle(self) -> int:
        """The pending messages are out in the file now; how many they were."""
        settled, self.pending = self.pending, 0
        self.written += settled
        return settled

    def finish(self, closing: Metadata) -> None:
        """The ``closing`` records, the summary and the index; the file closed."""
        for name, data in closing.items():
            self.add_metadata(name, data)
        self.writer.finish()
        self.stream.close()

    def cut_back(self, good_offset: int) -> None:
        """Cut the file back to ``good_offset`` (its last complete record: readable, as
        after a crash) and close it.
        """
        with contextlib.suppress(OSError):  # the disk is failing: what was out stays out
            self.stream.cut_to(good_offset)
        self.stream.close()
