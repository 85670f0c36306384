"""Retention applied to one recorder's files: the directory is scanned the first time (the
files of its earlier runs), then the recorder's finished files are kept track of here (a
scan of a year of files at each split would take the interpreter from everything else).
Files are aged by ``file_clock_s`` (s: the clock of their modification times).
"""

from __future__ import annotations

import collections
import contextlib
import threading
from collections.abc import Callable
from pathlib import Path

from pipe_conveyor_monitor.recording.files import (
    RetentionSettings,
    StoredFile,
    expired,
    stored_files,
)

__all__ = ["MAX_DELETIONS_LOGGED_ONE_BY_ONE", "Retention"]

MAX_DELETIONS_LOGGED_ONE_BY_ONE = 3
"""Retention deleting more files at once says so in one line (a first pass over a year of
files would otherwise log thousands)."""


class Retention:
    """What retention keeps of the files a recorder named ``stem`` writes in ``directory``."""

    def __init__(
        self, directory: Path, settings: RetentionSettings, file_clock_s: Callable[[], float]
    ) -> None:
        self._directory = directory
        self._settings = settings
        self._file_clock_s = file_clock_s
        self._lock = threading.Lock()
        self._stored: list[StoredFile] | None = None

    def kept(self, path: Path) -> None:
        """``path`` is a finished file of the recorder's (one removed meanwhile is none)."""
        try:
            stat = path.stat()
        except OSError:
            return
        with self._lock:
            if self._stored is not None:
                self._stored.append(StoredFile(path, stat.st_size, stat.st_mtime))

    def apply(self, stem: str, current: Path | None) -> list[str]:
        """Delete what retention says of the recorder's files (never ``current``, the file
        being written); the lines for the log.
        """
        if self._stored is None:
            found = stored_files(self._directory, stem, except_path=current)
            with self._lock:
                self._stored = found
        with self._lock:
            doomed = expired(self._stored, self._file_clock_s(), self._settings)
            gone = {id(f) for f, _ in doomed}
            self._stored = [f for f in self._stored if id(f) not in gone]
        deleted: list[tuple[StoredFile, str]] = []
        for stored, reason in doomed:
            with contextlib.suppress(FileNotFoundError):
                stored.path.unlink()
                deleted.append((stored, reason))
        if len(deleted) <= MAX_DELETIONS_LOGGED_ONE_BY_ONE:
            return [f"deleted {s.path} ({s.size} bytes): {reason}" for s, reason in deleted]
        reasons = collections.Counter(reason for _, reason in deleted)
        return [
            f"deleted {len(deleted)} files ({sum(f.size for f, _ in deleted)} bytes) in "
            f"{self._directory}, {deleted[0][0].path.name} to {deleted[-1][0].path.name}: "
            + ", ".join(f"{count} {reason}" for reason, count in reasons.items())
        ]
