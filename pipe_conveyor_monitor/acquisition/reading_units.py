"""Units a converter reports bridge readings in, and their conversion to Vout / Vex (V/V)."""

from __future__ import annotations

import enum

import numpy as np
import numpy.typing as npt

__all__ = ["ReadingUnit"]


class ReadingUnit(enum.Enum):
    """The unit of a scaled reading: bridge output in volts, or millivolts per volt."""

    VOLT = "V"
    MILLIVOLT_PER_VOLT = "mV/V"

    def to_ratio(self, values: npt.ArrayLike, excitation: float) -> npt.NDArray[np.float64]:
        """Vout / Vex (V/V): volts over the excitation ``excitation`` (V), or mV/V x 1e-3."""
        readings = np.asarray(values, dtype=np.float64)
        if self is ReadingUnit.VOLT:
            return readings / excitation
        return readings * 1.0e-3
