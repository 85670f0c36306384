"""A filesystem that fills: a real tmpfs of a few hundred KiB when this process may mount
one (root, and the kernel lets it), else a directory whose writes fail with ENOSPC past a
byte budget (the recorder's writes all go through ``files.write_to_fd``, which is patched).
``kind`` says which one a test ran on, and the test prints it.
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


class SmallFilesystem:
    """``directory`` holds at most about ``size`` bytes; ``free()`` makes room again."""

    def __init__(self, directory: Path, size: int, kind: str) -> None:
        self.directory = directory
        self.size = size
        self.kind = kind
        self.budget = size  # for the injected kind

    def free(self, taking_room: Path) -> None:
        """Delete ``taking_room``: there is room again."""
        taking_room.unlink()
        self.budget = self.size


@contextmanager
def small_filesystem(
    root: Path, size: int, monkeypatch: pytest.MonkeyPatch
) -> Iterator[SmallFilesystem]:
    directory = root / "small"
    directory.mkdir()
    mounted = (
        os.geteuid() == 0
        and shutil.which("mount") is not None
        and subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(directory)],
            capture_output=True,
            check=False,
        ).returncode
        == 0
    )
    filesystem = SmallFilesystem(directory, size, "tmpfs" if mounted else "injected ENOSPC")
    if not mounted:
        real_write = files.write_to_fd

        def limited_write(fd: int, data: bytes | memoryview) -> int:
            if len(data) > filesystem.budget:
                raise OSError(errno.ENOSPC, "No space left on device (injected)")
            filesystem.budget -= len(data)
            return real_write(fd, data)

        monkeypatch.setattr(files, "write_to_fd", limited_write)
    try:
        yield filesystem
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(directory)], check=False)
