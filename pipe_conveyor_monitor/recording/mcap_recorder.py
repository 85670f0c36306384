"""Serialized ROS 2 messages to MCAP files, as rosbag2 writes them.

Each file is written as :mod:`mcap_file` lays it out (rosbag2's); messages as they arrived
(no decode, no re-encode), log time = receive time, the chunk in progress flushed at least
every ``flush_period_s`` so that a crash loses at most that much. Files
(:mod:`files`) are named ``<prefix>_<identity>_<UTC start>_<index>.mcap`` (the identity is
the recording node's namespace and name), created exclusively, split by size and duration,
finished (summary and index) by :meth:`McapRecorder.close`; a file that was written while an
incident was open is renamed ``..._incident.mcap`` when it is finished (never over another
file), and retention keeps it longer; retention ages files by the wall clock
(``file_clock_s``), whatever clock names them. Metadata records say what the recording
depends on: each file gets every record set with :meth:`McapRecorder.set_metadata` (at
its start, or when set), and, when it is finished, the records of ``closing_metadata``
(the incidents so far).

Counts are true: a message counts as written once the chunk holding it is in the file. A
write that fails (disk full, permission, the file or directory removed) never raises: the
messages of the chunk in progress count as not written, the file is cut back to its last
complete chunk (readable, as after a crash), the failure is the recorder's state until a
write works again, and new attempts back off from ``retry_period_s`` doubling to
``max_retry_period_s`` (a file that cannot even be started is removed again). All methods
are thread-safe; the lock is held for the bookkeeping and the writes into the open file,
never across finishing a file (its summary, the rename) or retention (a directory scan and
deletions), which run after it is released, in the thread that caused them.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.recording.files import (
    RetentionSettings,
    create_exclusive,
    hold_stem,
    incident_name,
    rename_no_replace,
)
from pipe_conveyor_monitor.recording.mcap_file import ChannelSpec, Metadata, RecordingFile
from pipe_conveyor_monitor.recording.retention import Retention
from pipe_conveyor_monitor.recording.write_failures import WriteFailures

__all__ = ["McapRecorder", "RecorderStatus", "RecordingSettings"]

MIB = 1024 * 1024


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecordingSettings:
    """Where and how to record: directory, file name prefix and the recorder's identity,
    split size (bytes) and duration (s), flush period (s), chunk size (bytes), the first and
    the longest delay between attempts after a failure (s), retention.
    """

    directory: Path = setting(Path("recordings"), "directory of the MCAP files", read_only=True)
    prefix: str = setting("pipe_conveyor", "start of the MCAP file names", read_only=True)
    identity: str = ""
    split_bytes: int = setting(
        512 * MIB,
        "file size after which a new file starts",
        "byte",
        1024,
        2**40,
        name="split_size",
        read_only=True,
    )
    split_seconds: float = setting(
        3600.0,
        "duration after which a new file starts",
        "s",
        1.0,
        604800.0,
        name="split_duration",
        read_only=True,
    )
    flush_period_s: float = setting(
        0.5,
        "period of writing buffered messages out (what a crash can lose)",
        "s",
        0.05,
        1.0,
        name="flush_period",
        read_only=True,
    )
    chunk_bytes: int = MIB
    retry_period_s: float = 1.0
    max_retry_period_s: float = 60.0
    retention: RetentionSettings = group(RetentionSettings)

    @property
    def stem(self) -> str:
        """``<prefix>_<identity>``, or the prefix alone without an identity."""
        return f"{self.prefix}_{self.identity}" if self.identity else self.prefix


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecorderStatus:
    """Healthy or not, why, the current file, the files so far, and the message counts."""

    ok: bool
    message: str
    path: Path | None
    files: tuple[Path, ...]
    written: int
    not_written: int


class McapRecorder:
    """Writes channels and messages; ``clock_ns`` (ns: wall time, or a replay's ROS time)
    names, splits and paces; ``file_clock_s`` (s), the clock of the files' modification
    times, ages them for retention.
    """

    def __init__(
        self,
        settings: RecordingSettings,
        clock_ns: Callable[[], int],
        closing_metadata: Callable[[], Metadata] = dict,
        file_clock_s: Callable[[], float] = time.time,
    ) -> None:
        self.settings = settings
        self._clock_ns = clock_ns
        self._closing_metadata = closing_metadata
        self._metadata: Metadata = {}
        self._lock = threading.Lock()
        self._channels: dict[str, ChannelSpec] = {}
        self._file: RecordingFile | None = None
        self._files: list[Path] = []
        self._index = 0
        self._written = 0
        self._not_written = 0
        self._finishing: list[RecordingFile] = []  # split off or closed, to finish unlocked
        self._retention_due = False
        self._retention = Retention(settings.directory, settings.retention, file_clock_s)
        self._failures = WriteFailures(settings.retry_period_s, settings.max_retry_period_s)
        self._last_flush_ns = clock_ns()
        self._closed = False
        self._stem: str | None = None
        self._lock_fd: int | None = None
        self._incident_open = False
        self._notices: collections.deque[str] = collections.deque()  # appended on any thread
        self._last_status = RecorderStatus(
            ok=True,
            message="waiting for the first message",
            path=None,
            files=(),
            written=0,
            not_written=0,
        )

    def take_notices(self) -> list[str]:
        """The lines for the log since the last call (the name taken, files deleted,
        recording again), oldest first; thread-safe.
        """
        notices = []
        while self._notices:
            notices.append(self._notices.popleft())
        return notices

    @property
    def status(self) -> RecorderStatus:
        """The recorder's state now; while another thread is inside a write (a slow or
        hung disk), the state after the last operation that completed: asking never waits.
        """
        if not self._lock.acquire(blocking=False):
            return self._last_status
        try:
            current = self._file.path if self._file else None
            if self._failures.message is not None:
                message = self._failures.message
            elif current is not None:
                message = f"recording to {current}"
            else:
                message = "closed" if self._closed else "waiting for the first message"
            self._last_status = RecorderStatus(
                ok=not self._failures.failing,
                message=message,
                path=current,
                files=tuple(self._files),
                written=self._written,
                not_written=self._not_written,
            )
            return self._last_status
        finally:
            self._lock.release()

    def add_channel(self, spec: ChannelSpec) -> None:
        """Declare a topic; it is registered in every file from the current one on."""
        with self._lock:
            self._channels[spec.topic] = spec
            if self._file is not None:
                self._guarded(lambda f: f.register(spec))

    def set_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record ``name`` for every file from the current one on."""
        with self._lock:
            self._metadata[name] = dict(data)
            if self._file is not None:
                self._guarded(lambda f: f.add_metadata(name, data))

    def note_incident(self, open_now: bool) -> None:
        """Whether an incident is open now: every file written meanwhile holds one."""
        with self._lock:
            self._incident_open = open_now
            if open_now and self._file is not None:
                self._file.incident = True

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        """Record one serialized message of a declared topic; False if it was not written."""
        with self._lock:
            written = self._write(topic, data, log_time_ns, publish_time_ns)
        self._finish_unlocked()
        return written

    def count_not_written(self, count: int) -> None:
        """Messages that never reached the recorder (dropped on the way) count as not
        written.
        """
        with self._lock:
            self._not_written += count

    def flush(self) -> None:
        """Write out the chunk in progress (call at least every ``flush_period_s``)."""
        with self._lock:
            self._flush(self._clock_ns())
        self._finish_unlocked()

    def close(self) -> None:
        """Finish the current file with its summary and index; later writes are refused."""
        with self._lock:
            self._closed = True
            self._detach()
        self._finish_unlocked()
        with self._lock:
            if self._lock_fd is not None:
                # its files are finished: the name is free again, and nothing is left behind
                with contextlib.suppress(OSError):
                    (self.settings.directory / f"{self._stem}.lock").unlink()
                os.close(self._lock_fd)
                self._lock_fd = None

    # --- without the lock: finishing files and retention --------------------------------

    def _finish_unlocked(self) -> None:
        """Finish the files split off or closed, then apply retention if due."""
        while True:
            with self._lock:
                if not self._finishing:
                    due, self._retention_due = self._retention_due, False
                    current = self._file.path if self._file else None
                    break
                file = self._finishing.pop(0)
            self._finish(file)
        if due and self._stem is not None:
            self._notices.extend(self._retention.apply(self._stem, current))

    def _finish(self, file: RecordingFile) -> None:
        good = file.stream.position
        try:
            file.finish(self._closing_metadata())
        except OSError as error:
            with self._lock:
                self._abandon(file, good, f"finishing {file.path} failed: {error}")
            return
        kept = file.path
        if file.incident:
            renamed = incident_name(file.path)
            try:
                rename_no_replace(file.path, renamed)
                kept = renamed
            except OSError as error:
                self._notices.append(
                    f"{file.path} holds an incident but keeps its name: "
                    f"renaming it to {renamed.name} failed: {error}"
                )
        self._retention.kept(kept)
        with self._lock:
            self._settle(file)
            self._files[self._files.index(file.path)] = kept
            self._retention_due = True

    # --- with the lock held -------------------------------------------------------------

    def _write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        now = self._clock_ns()
        file = None if self._closed else self._file_for(now)
        if file is None:
            self._not_written += 1
            return False
        before = file.stream.position
        written = self._guarded(
            lambda f: f.add_message(topic, data, log_time_ns, publish_time_ns), in_flight=1
        )
        if not written:
            return False
        if file.stream.position != before:  # a full chunk went out, this message in it
            self._settle(file)
        if now - self._last_flush_ns >= self.settings.flush_period_s * NS_PER_S:
            self._flush(now)
        return True

    def _settle(self, file: RecordingFile) -> None:
        """The pending messages are in the file now."""
        self._written += file.settle()

    def _detach(self) -> None:
        """The current file, if any, is to be finished (outside the lock)."""
        if self._file is not None:
            self._finishing.append(self._file)
            self._file = None

    def _file_for(self, now: int) -> RecordingFile | None:
        file = self._file
        if file is not None and (
            now - file.started_ns >= self.settings.split_seconds * NS_PER_S
            or file.stream.position >= self.settings.split_bytes
        ):
            self._detach()
            file = None
        if file is None:
            if not self._failures.may_try(now):
                return None
            file = self._open(now)
        return file

    def _open(self, now: int) -> RecordingFile | None:
        directory = self.settings.directory
        path: Path | None = None
        try:
            directory.mkdir(parents=True, exist_ok=True)
            stem = self._held_stem()
            path, fd, self._index = create_exclusive(directory, stem, now, self._index)
            file = RecordingFile.start(
                path,
                fd,
                now,
                chunk_bytes=self.settings.chunk_bytes,
                channels=self._channels.values(),
                metadata=self._metadata,
                incident=self._incident_open,
            )
        except OSError as error:
            if path is not None:  # a file that could not even be started goes again
                with contextlib.suppress(OSError):
                    path.unlink()
            self._failures.fail(f"cannot open a recording in {directory}: {error}", now)
            return None
        if self._failures.failing:
            self._notices.append(f"recording again, to {path}")
        self._file = file
        self._files.append(path)
        self._index += 1
        self._failures.recovered()
        if len(self._files) == 1:
            self._retention_due = True  # files of this recorder's earlier runs
        return file

    def _held_stem(self) -> str:
        if self._stem is None:
            self._stem, self._lock_fd = hold_stem(self.settings.directory, self.settings.stem)
            if self._stem != self.settings.stem:
                self._notices.append(
                    f"another recorder records as {self.settings.stem} in "
                    f"{self.settings.directory}: this one records as {self._stem}"
                )
        return self._stem

    def _guarded(self, action: Callable[[RecordingFile], object], *, in_flight: int = 0) -> bool:
        """Run ``action`` on the current file; on a failure the pending messages (and
        ``in_flight`` more) are not written, and the file is dropped.
        """
        file = self._file
        if file is None:
            self._not_written += in_flight
            return False
        good = file.stream.position
        try:
            action(file)
        except OSError as error:
            self._not_written += in_flight
            self._abandon(file, good, f"writing {file.path} failed: {error}")
            return False
        return True

    def _flush(self, now: int) -> None:
        self._last_flush_ns = now
        file = self._file
        if file is None:
            return
        if not file.path.exists():
            # writes to an unlinked file succeed and are lost: nothing of it is recorded
            self._written -= file.written
            self._not_written += file.written
            file.written = 0
            self._abandon(file, file.stream.position, f"{file.path} was removed while recording")
            self._files.remove(file.path)
            return
        if self._guarded(lambda f: f.flush()):
            self._settle(file)

    def _abandon(self, file: RecordingFile, good_offset: int, reason: str) -> None:
        """Count the chunk in progress as lost, cut the file back to ``good_offset`` (its
        last complete record: readable, as after a crash), close it and fail.
        """
        self._not_written += file.pending
        file.pending = 0
        file.cut_back(good_offset)
        if self._file is file:
            self._file = None
        self._failures.fail(reason, self._clock_ns())
