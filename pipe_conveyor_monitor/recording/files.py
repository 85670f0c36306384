"""The recorder's files on disk: names that cannot collide, a stream whose failures are
exact, one owner per name, and retention.

- Names: ``<stem>_<UTC start>_<index>.mcap``, the stem ``<prefix>_<node identity>``; a file
  is created exclusively (never opened over an existing one, never through a symlink): a
  taken name, or one whose ``_incident`` twin exists, moves to the next index. A finished
  file is renamed to its ``_incident`` name without ever replacing a file
  (:func:`rename_no_replace`).
- One owner: a recorder holds ``<stem>.lock`` (flock, opened without following a symlink)
  while it records; a second recorder of the same stem in the same directory takes
  ``<stem>-2`` (and so on).
- Writes go straight to the file descriptor, all of the bytes or an OSError (a short write
  on a full disk is not lost silently), so that the offset after a successful write is the
  end of what is really in the file.
- Retention (:func:`expired`): the oldest finished files of one stem beyond a total size or
  an age; a file that holds an incident (``_incident`` in its name) is kept for its own,
  longer, age, and the newest file is always kept. Ages are wall-clock ages (the files'
  modification times against the wall clock, never a node's ROS time: a replay's clock can
  be years ahead).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import errno
import fcntl
import os
import re
from pathlib import Path

from pipe_conveyor_monitor.core.settings import setting
from pipe_conveyor_monitor.core.units import seconds

__all__ = [
    "INCIDENT_SUFFIX",
    "CheckedStream",
    "RetentionSettings",
    "StoredFile",
    "create_exclusive",
    "expired",
    "hold_stem",
    "incident_name",
    "rename_no_replace",
    "stored_files",
]

write_to_fd = os.write
"""Every byte of a recording goes through this (tests replace it with one that runs out of
room, where they cannot mount a small filesystem)."""
INCIDENT_SUFFIX = "_incident"
MAX_OWNERS = 99
MAX_INDEX = 100_000


class CheckedStream:
    """A binary output stream on a file descriptor: every write is complete or raises."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            written = write_to_fd(self.fd, view)
            if written <= 0:  # pragma: no cover - os.write raises instead
                raise OSError(errno.ENOSPC, "no space left on device")
            view = view[written:]
            self.position += written
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        """Nothing is buffered here."""

    def cut_to(self, offset: int) -> None:
        """Drop everything after ``offset`` (a torn record at the end of a failed write)."""
        os.ftruncate(self.fd, offset)
        os.lseek(self.fd, offset, os.SEEK_SET)
        self.position = offset

    def close(self) -> None:
        with contextlib.suppress(OSError):
            os.close(self.fd)


def hold_stem(directory: Path, stem: str) -> tuple[str, int]:
    """The stem this recorder may use in ``directory`` and the descriptor of its lock:
    ``stem`` if no other process holds it, else ``stem-2``, ``stem-3``, ...

    Raises:
        OSError: the directory cannot be used, or every name is held.
    """
    for owner in range(1, MAX_OWNERS + 1):
        candidate = stem if owner == 1 else f"{stem}-{owner}"
        fd = os.open(directory / f"{candidate}.lock", os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return candidate, fd
    raise OSError(errno.EBUSY, f"{MAX_OWNERS} recorders already record as {stem} here")


def create_exclusive(
    directory: Path, stem: str, started_ns: int, index: int
) -> tuple[Path, int, int]:
    """A new file ``<stem>_<UTC start>_<index>.mcap`` that did not exist, created for
    writing; the path, its descriptor and the index used (a taken name, or one whose
    incident twin exists, moves it on). ``O_EXCL`` also refuses a symlink at the name.
    """
    started = datetime.datetime.fromtimestamp(seconds(started_ns), tz=datetime.UTC)
    for candidate in range(index, index + MAX_INDEX):
        path = directory / f"{stem}_{started:%Y%m%dT%H%M%SZ}_{candidate:03d}.mcap"
        if os.path.lexists(incident_name(path)):
            continue
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
        except FileExistsError:
            continue
        return path, fd, candidate
    raise OSError(errno.EEXIST, f"no free file name for {stem} in {directory}")


def incident_name(path: Path) -> Path:
    """``<name>_incident.mcap`` for ``<name>.mcap``."""
    return path.with_name(f"{path.stem}{INCIDENT_SUFFIX}{path.suffix}")


def rename_no_replace(source: Path, target: Path) -> None:
    """Rename ``source`` to ``target`` unless ``target`` exists (``FileExistsError``):
    a hard link then the old name's removal, never ``rename(2)``, which replaces silently.
    """
    os.link(source, target, follow_symlinks=False)
    source.unlink()


@dataclasses.dataclass(frozen=True, kw_only=True)
class RetentionSettings:
    """Total size (bytes) and age (s) beyond which the oldest finished files go (0: no
    limit); files holding an incident are kept for ``incident_retention_s`` instead.
    """

    max_total_bytes: int = setting(
        0,
        "total size of this recorder's files beyond which the oldest go (0: no limit)",
        "byte",
        0,
        2**50,
        name="max_total_size",
        read_only=True,
    )
    max_age_s: float = setting(
        0.0,
        "age beyond which this recorder's files go (0: no limit)",
        "s",
        0.0,
        1.0e9,
        name="max_age",
        read_only=True,
    )
    incident_retention_s: float = setting(
        0.0,
        "age up to which a file that holds an incident is kept, whatever the size (0: always)",
        "s",
        0.0,
        1.0e9,
        name="incident_retention",
        read_only=True,
    )


@dataclasses.dataclass(frozen=True)
class StoredFile:
    """A finished file of the recorder: path, size (bytes), modification time (s)."""

    path: Path
    size: int
    modified_s: float

    @property
    def holds_incident(self) -> bool:
        return self.path.stem.endswith(INCIDENT_SUFFIX)


def stored_files(directory: Path, stem: str, *, except_path: Path | None) -> list[StoredFile]:
    """The files of ``stem`` in ``directory`` (not another stem's), oldest first."""
    pattern = re.compile(
        rf"^{re.escape(stem)}_\d{{8}}T\d{{6}}Z_\d{{3,}}({INCIDENT_SUFFIX})?\.mcap$"
    )
    found = []
    for path in directory.iterdir() if directory.is_dir() else ():
        if pattern.match(path.name) and path != except_path:
            with contextlib.suppress(OSError):  # gone meanwhile
                stat = path.stat()
                found.append(StoredFile(path, stat.st_size, stat.st_mtime))
    return sorted(found, key=lambda f: (f.modified_s, f.path.name))


def expired(
    files: list[StoredFile], now_s: float, settings: RetentionSettings
) -> list[tuple[StoredFile, str]]:
    """The files retention deletes, oldest first, each with the reason; ``files`` oldest
    first, ``now_s`` the wall clock (s) their modification times are compared with. The
    newest file is never deleted for the budget (a budget smaller than one file keeps it).
    """

    def protected(file: StoredFile) -> bool:
        return file.holds_incident and (
            settings.incident_retention_s <= 0
            or now_s - file.modified_s <= settings.incident_retention_s
        )

    doomed: list[tuple[StoredFile, str]] = []
    for file in files:
        age = now_s - file.modified_s
        limit = settings.incident_retention_s if file.holds_incident else settings.max_age_s
        if limit > 0 and age > limit:
            doomed.append((file, f"older than {limit:g} s"))
    total = sum(f.size for f in files) - sum(f.size for f, _ in doomed)
    for file in files[:-1]:
        if settings.max_total_bytes <= 0 or total <= settings.max_total_bytes:
            break
        if protected(file) or any(file is f for f, _ in doomed):
            continue
        doomed.append((file, f"over the {settings.max_total_bytes} byte budget"))
        total -= file.size
    return doomed
