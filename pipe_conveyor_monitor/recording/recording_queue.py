"""The recorder on a thread of its own, so that the message path never waits for the disk.

A subscription callback hands each message (and each new channel, metadata record and
incident flag, in the order they came) to :class:`RecordingQueue` and returns at once; the
queue's thread writes them to the :class:`~.mcap_recorder.McapRecorder` in that order,
writes out the chunk in progress every flush period even when no message comes, and so
does every write, file split, finishing and retention the recorder does. If the disk falls
so far behind that the queue holds ``capacity`` items, what does not fit is dropped and
counted as not written: detection goes on regardless. :meth:`RecordingQueue.close` writes
what is queued and finishes the file.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

from pipe_conveyor_monitor.recording.mcap_file import ChannelSpec
from pipe_conveyor_monitor.recording.mcap_recorder import (
    McapRecorder,
    RecorderStatus,
)

__all__ = ["DEFAULT_CAPACITY", "RecordingQueue"]

DEFAULT_CAPACITY = 100_000
"""Items the queue holds: 10 s of the suite's heaviest plant load (six gauges' strain and
force at 500 Hz each is 6000 messages/s), about 30 MB at most."""
_STOP = object()


class RecordingQueue:
    """Feeds ``recorder`` from a thread of its own; every method returns at once."""

    def __init__(self, recorder: McapRecorder, *, capacity: int = DEFAULT_CAPACITY) -> None:
        self.recorder = recorder
        self._items: queue.Queue[Any] = queue.Queue(maxsize=capacity)
        self._dropped = 0
        self._error: str | None = None
        self._dropped_lock = threading.Lock()
        self._flush_period_s = recorder.settings.flush_period_s
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    @property
    def status(self) -> RecorderStatus:
        """The recorder's state (never waits for the disk), drops on the way included."""
        status = self.recorder.status
        with self._dropped_lock:
            dropped, error = self._dropped, self._error
        if not dropped and error is None:
            return status
        return RecorderStatus(
            ok=status.ok and error is None,
            message=status.message if error is None else error,
            path=status.path,
            files=status.files,
            written=status.written,
            not_written=status.not_written + dropped,
        )

    def add_channel(self, spec: ChannelSpec) -> None:
        """Declare a topic (before its first message)."""
        self._put(self.recorder.add_channel, spec)

    def set_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record for every file from now on."""
        self._put(self.recorder.set_metadata, name, data)

    def note_incident(self, open_now: bool) -> None:
        """Whether an incident is open from now on (the files meanwhile are kept longer)."""
        self._put(self.recorder.note_incident, open_now)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Record one serialized message of a declared topic."""
        self._put(self.recorder.write, topic, data, log_time_ns, publish_time_ns)

    def close(self) -> None:
        """Write everything queued, then finish the file (summary, index)."""
        self._items.put(_STOP)
        self._thread.join()

    def _put(self, action: Callable[..., object], *arguments: object) -> None:
        try:
            self._items.put_nowait((action, arguments))
        except queue.Full:
            with self._dropped_lock:
                self._dropped += 1

    def _run(self) -> None:
        recorder = self.recorder
        while True:
            try:
                item = self._items.get(timeout=self._flush_period_s)
            except queue.Empty:
                recorder.flush()
                continue
            if item is _STOP:
                break
            action, arguments = item
            try:
                action(*arguments)
            except Exception as error:  # a fault of the recorder's own: said, not fatal
                with self._dropped_lock:
                    self._dropped += 1
                    self._error = f"recorder fault: {type(error).__name__}: {error}"
        recorder.close()
