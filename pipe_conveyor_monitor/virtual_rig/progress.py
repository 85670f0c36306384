"""A progress bar per case: redrawn in place on a terminal, a line per tenth done in a log."""

from __future__ import annotations

import threading
import time
from typing import TextIO

__all__ = ["ProgressBoard"]

WIDTH = 30


class ProgressBoard:
    """One line per case name; :meth:`update` from any thread."""

    def __init__(self, names: list[str], stream: TextIO) -> None:
        self._names = names
        self._stream = stream
        self._terminal = stream.isatty()
        self._lock = threading.Lock()
        self._started = time.monotonic()
        self._lines = {name: f"{name}: waiting" for name in names}
        self._tenths = dict.fromkeys(names, -1)
        if self._terminal:
            stream.write("\n".join(self._lines.values()) + "\n")
            stream.flush()

    def update(self, name: str, spheres: int, share: float, state: str = "") -> None:
        """Case ``name`` has ``spheres`` spheres and is ``share`` (0-1) done; ``state``
        replaces the percentage (done, failed: ...).
        """
        filled = round(WIDTH * min(max(share, 0.0), 1.0))
        bar = "#" * filled + "." * (WIDTH - filled)
        elapsed = time.monotonic() - self._started
        status = state or f"{share:6.1%}"
        line = f"{name:>24} {spheres:>8,d} spheres [{bar}] {status} ({elapsed:.0f} s)"
        with self._lock:
            self._lines[name] = line
            if self._terminal:
                self._redraw()
            elif state or int(share * 10) > self._tenths[name]:
                self._tenths[name] = int(share * 10)
                self._stream.write(line + "\n")
                self._stream.flush()

    def _redraw(self) -> None:
        up = f"\x1b[{len(self._names)}F"
        body = "".join(f"\x1b[2K{self._lines[name]}\n" for name in self._names)
        self._stream.write(up + body)
        self._stream.flush()
