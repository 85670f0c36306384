"""The most recent rows of a multi-channel stream (a ring buffer), e.g. the tare window."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError

__all__ = ["RecentRows"]


class RecentRows:
    """Keeps the last ``capacity`` rows of ``channels`` columns appended to it."""

    def __init__(self, capacity: int, channels: int) -> None:
        if capacity < 1:
            raise ChainSettingsError(f"capacity must be >= 1 row, got {capacity}")
        self._rows = np.full((capacity, channels), np.nan)
        self._count = 0  # rows ever appended

    def append(self, rows: npt.ArrayLike) -> None:
        """Add rows shaped (n, channels); the oldest beyond the capacity are forgotten."""
        block = np.asarray(rows, dtype=np.float64)
        skipped = max(0, block.shape[0] - self.capacity)
        positions = (self._count + skipped + np.arange(block.shape[0] - skipped)) % self.capacity
        self._rows[positions] = block[skipped:]
        self._count += block.shape[0]

    @property
    def capacity(self) -> int:
        """Most rows kept."""
        return int(self._rows.shape[0])

    def rows(self) -> npt.NDArray[np.float64]:
        """The kept rows, oldest first."""
        kept = min(self._count, self.capacity)
        positions = (self._count - kept + np.arange(kept)) % self.capacity
        return self._rows[positions]
