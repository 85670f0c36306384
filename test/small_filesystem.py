"""Filesystems that fill, none of them on this machine's own mounts.

- :func:`small_filesystem`, for this process: a directory whose writes fail with ENOSPC as a
  full tmpfs's would, counted in pages (the recorder's writes all go through
  ``files.write_to_fd``, patched here).
- :func:`on_small_disk`, for a program of its own (LAMMPS writes outside this process): the
  command runs in a mount namespace of its own (``unshare --mount``) where the directory is
  a real tmpfs of a few hundred KiB; the mount never exists outside it and ends with it.
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from pipe_conveyor_monitor.recording import files

__all__ = ["LEFT", "SmallFilesystem", "namespaces_allowed", "on_small_disk", "small_filesystem"]

LEFT = "left on the disk: "
"""The prefix of each path :func:`on_small_disk` lists after the command."""
_SCRIPT = """
mount -t tmpfs -o size="$1" tmpfs "$2" || exit 97
disk=$2
shift 2
"$@"
status=$?
find "$disk" -mindepth 1 | sed 's|^|LEFT|'
exit $status
""".replace("LEFT", LEFT)


PAGE_BYTES = 4096
"""tmpfs keeps file data in whole pages."""


def _pages(size: int) -> int:
    return -(-size // PAGE_BYTES)


class SmallFilesystem:
    """``directory`` holds at most ``size`` bytes of file data, counted in pages as tmpfs
    counts them: a write that needs a page more than is left fails with ENOSPC (so does the
    first write to a new file on a full disk); deleting a file makes its pages free again.
    """

    def __init__(self, directory: Path, size: int) -> None:
        self.directory = directory
        self.capacity_pages = _pages(size)

    def used_pages(self) -> int:
        """Pages the files in the directory take now."""
        return sum(_pages(p.stat().st_size) for p in self.directory.iterdir() if p.is_file())

    def free(self, taking_room: Path) -> None:
        """Delete ``taking_room``: there is room again."""
        taking_room.unlink()


@contextmanager
def small_filesystem(
    root: Path, size: int, monkeypatch: pytest.MonkeyPatch
) -> Iterator[SmallFilesystem]:
    """``root/small``, where this process's recorder can write about ``size`` bytes (its
    writes append, as the recorder's do).
    """
    directory = root / "small"
    directory.mkdir()
    filesystem = SmallFilesystem(directory, size)
    real_write = files.write_to_fd

    def limited_write(fd: int, data: bytes | memoryview) -> int:
        held = os.fstat(fd).st_size
        needed = _pages(held + len(data)) - _pages(held)
        if filesystem.used_pages() + needed > filesystem.capacity_pages:
            raise OSError(errno.ENOSPC, "No space left on device (injected)")
        return real_write(fd, data)

    monkeypatch.setattr(files, "write_to_fd", limited_write)
    yield filesystem


def namespaces_allowed() -> bool:
    """Whether this process may run a command in a mount namespace of its own with a tmpfs."""
    if shutil.which("unshare") is None:
        return False
    probe = ["unshare", "--mount", "--propagation", "private", "true"]
    return subprocess.run(probe, capture_output=True, check=False).returncode == 0


def on_small_disk(command: list[str], directory: Path, size: int) -> list[str]:
    """``command`` with ``directory`` (which must exist) a tmpfs of ``size`` bytes, in a
    mount namespace of its own; after it, each path left on that disk is printed on
    standard output after :data:`LEFT`, and its status is the command's.
    """
    return [
        "unshare",
        "--mount",
        "--propagation",
        "private",
        "sh",
        "-c",
        _SCRIPT,
        "sh",
        str(size),
        str(directory),
        *command,
    ]
