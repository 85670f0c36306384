"""Serialized ROS 2 messages to MCAP files, as rosbag2 writes them.

Profile ``ros2``; per type a schema with encoding ``ros2msg`` and the complete definition;
per topic a channel with message encoding ``cdr`` and metadata ``offered_qos_profiles``;
messages as they arrived (no decode, no re-encode), log time = receive time. zstd chunks,
flushed at least every ``flush_period_s`` so that a crash loses at most that much. Files split
by size and by duration, named ``<prefix>_<UTC start>_<index>.mcap``, and are finished (summary
and index) by :meth:`McapRecorder.close`.

A write that fails (disk full, permission, directory removed) never raises: the recorder
counts the message as not written, reports the reason in :attr:`McapRecorder.status`, drops
the broken file, and starts a new file at the first write after ``retry_period_s``.
All methods are thread-safe.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import threading
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

__all__ = ["ChannelSpec", "McapRecorder", "RecorderStatus", "RecordingSettings"]

MIB = 1024 * 1024


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecordingSettings:
    """Where and how to record: directory, file name prefix, split size (bytes) and
    duration (s), flush period (s), chunk size (bytes), retry period after a failure (s).
    """

    directory: Path
    prefix: str = "pipe_conveyor"
    split_bytes: int = 512 * MIB
    split_seconds: float = 3600.0
    flush_period_s: float = 0.5
    chunk_bytes: int = MIB
    retry_period_s: float = 1.0


@dataclasses.dataclass(frozen=True, kw_only=True)
class ChannelSpec:
    """One topic: its type (``package/msg/Name``), complete ros2msg definition and the
    ``offered_qos_profiles`` YAML.
    """

    topic: str
    type_name: str
    definition: str
    offered_qos: str


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecorderStatus:
    """Healthy or not, why, the current file, and the message counts so far."""

    ok: bool
    message: str
    path: Path | None
    files: tuple[Path, ...]
    written: int
    not_written: int


@dataclasses.dataclass
class _OpenFile:
    path: Path
    stream: BinaryIO
    writer: Writer
    started_ns: int
    channel_ids: dict[str, int]


class McapRecorder:
    """Writes channels and messages; ``clock_ns`` (wall time, ns) names files and splits them."""

    def __init__(self, settings: RecordingSettings, clock_ns: Callable[[], int]) -> None:
        self.settings = settings
        self._clock_ns = clock_ns
        self._lock = threading.Lock()
        self._channels: dict[str, ChannelSpec] = {}
        self._file: _OpenFile | None = None
        self._files: list[Path] = []
        self._index = 0
        self._written = 0
        self._not_written = 0
        self._failure: str | None = None
        self._failed_at_ns: int | None = None
        self._last_flush_ns = clock_ns()
        self._closed = False

    @property
    def status(self) -> RecorderStatus:
        """The recorder's state now."""
        with self._lock:
            current = self._file.path if self._file else None
            idle = "closed" if self._closed else "waiting for the first message"
            message = self._failure or (f"recording to {current}" if current else idle)
            return RecorderStatus(
                ok=self._failure is None,
                message=message,
                path=current,
                files=tuple(self._files),
                written=self._written,
                not_written=self._not_written,
            )

    def add_channel(self, spec: ChannelSpec) -> None:
        """Declare a topic; it is registered in every file from the current one on."""
        with self._lock:
            self._channels[spec.topic] = spec
            if self._file is not None:
                self._guarded(lambda f: self._register(f, spec))

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        """Record one serialized message of a declared topic; False if it was not written."""
        with self._lock:
            if self._closed:
                self._not_written += 1
                return False
            now = self._clock_ns()
            file = self._file_for(now)
            if file is None:
                self._not_written += 1
                return False
            written = self._guarded(
                lambda f: f.writer.add_message(
                    channel_id=f.channel_ids[topic],
                    log_time=log_time_ns,
                    publish_time=publish_time_ns,
                    data=data,
                )
            )
            if not written:
                self._not_written += 1
                return False
            self._written += 1
            if now - self._last_flush_ns >= self.settings.flush_period_s * 1e9:
                self._flush(now)
            return True

    def flush(self) -> None:
        """Write out the chunk in progress (call at least every ``flush_period_s``)."""
        with self._lock:
            self._flush(self._clock_ns())

    def close(self) -> None:
        """Finish the current file with its summary and index; later writes are refused."""
        with self._lock:
            self._closed = True
            self._finish()

    # --- with the lock held -------------------------------------------------------------

    def _file_for(self, now: int) -> _OpenFile | None:
        file = self._file
        if file is not None and (
            now - file.started_ns >= self.settings.split_seconds * 1e9
            or file.stream.tell() >= self.settings.split_bytes
        ):
            self._finish()
            file = None
        if file is None:
            if self._failed_at_ns is not None and (
                now - self._failed_at_ns < self.settings.retry_period_s * 1e9
            ):
                return None
            file = self._open(now)
        return file

    def _open(self, now: int) -> _OpenFile | None:
        started = datetime.datetime.fromtimestamp(now / 1e9, tz=datetime.UTC)
        name = f"{self.settings.prefix}_{started:%Y%m%dT%H%M%SZ}_{self._index:03d}.mcap"
        path = self.settings.directory / name
        try:
            self.settings.directory.mkdir(parents=True, exist_ok=True)
            stream = path.open("wb")
            writer = Writer(
                stream, chunk_size=self.settings.chunk_bytes, compression=CompressionType.ZSTD
            )
            writer.start(profile="ros2", library="pipe_conveyor_monitor")
            file = _OpenFile(path, stream, writer, now, {})
            for spec in self._channels.values():
                self._register(file, spec)
            stream.flush()
        except OSError as error:
            self._fail(f"cannot open {path}: {error}", now)
            return None
        self._file = file
        self._files.append(path)
        self._index += 1
        self._failure = None
        self._failed_at_ns = None
        return file

    @staticmethod
    def _register(file: _OpenFile, spec: ChannelSpec) -> None:
        schema_id = file.writer.register_schema(
            name=spec.type_name, encoding="ros2msg", data=spec.definition.encode("utf-8")
        )
        file.channel_ids[spec.topic] = file.writer.register_channel(
            topic=spec.topic,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={"offered_qos_profiles": spec.offered_qos},
        )

    def _guarded(self, action: Callable[[_OpenFile], object]) -> bool:
        file = self._file
        if file is None:
            return False
        try:
            action(file)
        except OSError as error:
            self._fail(f"writing {file.path} failed: {error}", self._clock_ns())
            return False
        return True

    def _flush(self, now: int) -> None:
        self._last_flush_ns = now
        if self._file is not None and not self._file.path.exists():
            # writes to an unlinked file succeed and are lost: a removed directory or file
            self._fail(f"{self._file.path} was removed while recording", now)
            return
        self._guarded(lambda f: f.writer.flush())

    def _finish(self) -> None:
        file = self._file
        if file is None:
            return
        try:
            file.writer.finish()
            file.stream.close()
        except OSError as error:
            self._fail(f"finishing {file.path} failed: {error}", self._clock_ns())
        self._file = None

    def _fail(self, reason: str, now: int) -> None:
        self._failure = reason
        self._failed_at_ns = now
        broken, self._file = self._file, None
        if broken is not None:
            with contextlib.suppress(OSError):  # the file is lost; the reason above counts
                broken.stream.close()
