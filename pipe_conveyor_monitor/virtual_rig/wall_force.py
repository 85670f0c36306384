"""The patch force over time as LAMMPS wrote it, and its steady mean with a standard error
by batch means (the samples of a DEM run are correlated, so their plain standard error
would be too small).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.virtual_rig.errors import SimulationFailedError

__all__ = ["BATCHES", "ForceSeries", "SteadyMean", "batch_means", "read_force_series"]

FloatArray = npt.NDArray[np.float64]
BATCHES = 10
"""Batches of the steady window's standard error."""


@dataclasses.dataclass(frozen=True)
class ForceSeries:
    """Radial force on the patch (N), each the mean over one sample period ending at
    ``time`` (s since the start of settling); the belt starts at ``belt_start`` (s).
    """

    time: FloatArray
    force: FloatArray
    belt_start: float

    def between(self, start: float, end: float) -> FloatArray:
        """The forces of the samples ending in (start, end]."""
        return self.force[(self.time > start) & (self.time <= end)]


@dataclasses.dataclass(frozen=True)
class SteadyMean:
    """Mean force (N) over the steady window, its standard error (N), samples used."""

    mean: float
    standard_error: float
    samples: int


def read_force_series(path: Path, step: float, belt_start: float) -> ForceSeries:
    """The samples of a ``fix ave/time`` file (lines ``step value``), ``step`` in s.

    Raises:
        SimulationFailedError: the file is missing, unreadable or holds a non-finite force.
    """
    try:
        table = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as error:
        raise SimulationFailedError(f"{path}: no patch force to read: {error}") from None
    if table.shape[0] == 0 or table.shape[1] != 2:
        raise SimulationFailedError(f"{path}: expected rows of 'step force', got {table.shape}")
    if not np.all(np.isfinite(table[:, 1])):
        raise SimulationFailedError(f"{path}: the patch force is not finite (an unstable run)")
    return ForceSeries(time=table[:, 0] * step, force=table[:, 1], belt_start=belt_start)


def batch_means(values: FloatArray, batches: int = BATCHES) -> SteadyMean:
    """Mean of ``values`` and its standard error from ``batches`` contiguous batches:
    s_b / sqrt(B), s_b the sample standard deviation of the batch means.

    Raises:
        SimulationFailedError: fewer samples than two per batch.
    """
    if len(values) < 2 * batches:
        raise SimulationFailedError(
            f"{len(values)} samples in the steady window, need at least {2 * batches}: "
            f"a longer belt run or a shorter sample period"
        )
    usable = len(values) - len(values) % batches
    means = values[:usable].reshape(batches, -1).mean(axis=1)
    return SteadyMean(
        mean=float(values.mean()),
        standard_error=float(means.std(ddof=1) / math.sqrt(batches)),
        samples=len(values),
    )
