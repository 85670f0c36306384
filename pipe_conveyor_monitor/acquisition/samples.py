"""A block of bridge samples as every source delivers it."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import SampleShapeError

__all__ = ["SampleBlock"]


@dataclasses.dataclass(frozen=True)
class SampleBlock:
    """Rows of simultaneous bridge readings, one column per gauge channel.

    ``times_ns``: acquisition time of each row, ns (int64, shape (n,)).
    ``ratio``: bridge output over excitation, Vout / Vex in V/V (float64, shape (n, channels));
    NaN or inf where the converter gave no valid reading.
    """

    times_ns: npt.NDArray[np.int64]
    ratio: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.ratio.ndim != 2 or self.times_ns.shape != (self.ratio.shape[0],):
            raise SampleShapeError(
                f"times {self.times_ns.shape} and ratio {self.ratio.shape} do not match: "
                "expected (n,) and (n, channels)"
            )

    @classmethod
    def empty(cls, channels: int) -> SampleBlock:
        """No samples."""
        return cls(np.empty(0, dtype=np.int64), np.empty((0, channels), dtype=np.float64))

    @property
    def channels(self) -> int:
        """Number of gauge channels."""
        return int(self.ratio.shape[1])

    def __len__(self) -> int:
        return int(self.times_ns.shape[0])
