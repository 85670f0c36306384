"""Strain to force with a plant calibration, and the tare that sets its zero.

F = k (strain - strain_0)   (N), with k the gain in N per unit strain and strain_0 the strain
read with the belt running empty. Both are per gauge and come from the plant.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError, TareRefusedError

__all__ = ["ForceCalibration", "tare_offsets"]

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ForceCalibration:
    """Per-gauge gain k (N per unit strain) and zero offset strain_0 (dimensionless)."""

    gains: tuple[float, ...]
    offsets: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.gains) != len(self.offsets):
            raise ChainSettingsError(
                f"{len(self.gains)} gains but {len(self.offsets)} offsets: one of each per gauge"
            )
        if not all(np.isfinite(self.gains)) or not all(np.isfinite(self.offsets)):
            raise ChainSettingsError(
                f"gains {self.gains} and offsets {self.offsets} must be finite"
            )
        if any(gain == 0.0 for gain in self.gains):
            raise ChainSettingsError(f"gains must not be 0 N per unit strain, got {self.gains}")

    @classmethod
    def uniform(cls, channels: int, gain: float) -> ForceCalibration:
        """The same gain on every gauge, no offset."""
        return cls(gains=(gain,) * channels, offsets=(0.0,) * channels)

    @functools.cached_property
    def _gains(self) -> FloatArray:
        return np.asarray(self.gains, dtype=np.float64)

    @functools.cached_property
    def _offsets(self) -> FloatArray:
        return np.asarray(self.offsets, dtype=np.float64)

    def force(self, strain: npt.ArrayLike) -> FloatArray:
        """F = k (strain - strain_0), N, for strain shaped (samples, gauges)."""
        force = np.asarray(strain, dtype=np.float64) - self._offsets
        force *= self._gains
        return force

    def strain(self, force: npt.ArrayLike) -> FloatArray:
        """The inverse: strain = F / k + strain_0, for force shaped (samples, gauges)."""
        return np.asarray(
            np.asarray(force, dtype=np.float64) / np.asarray(self.gains) + np.asarray(self.offsets),
            dtype=np.float64,
        )


def tare_offsets(window: npt.ArrayLike, *, min_samples: int, max_deviation: float) -> FloatArray:
    """Zero offsets: the mean of an unloaded strain window shaped (samples, gauges).

    Raises:
        TareRefusedError: fewer than ``min_samples`` rows, a non-finite sample, or a gauge
            whose standard deviation exceeds ``max_deviation`` (strain): the belt is not
            running steadily empty.
    """
    strain = np.asarray(window, dtype=np.float64)
    if strain.shape[0] < min_samples:
        raise TareRefusedError(
            f"not enough signal to tare: {strain.shape[0]} samples, need {min_samples}"
        )
    if not np.isfinite(strain).all():
        raise TareRefusedError("the tare window holds non-finite samples")
    deviation = strain.std(axis=0)
    unsteady = np.flatnonzero(deviation > max_deviation)
    if unsteady.size:
        worst = float(deviation.max())
        raise TareRefusedError(
            f"signal not steady on gauge(s) {unsteady.tolist()}: standard deviation "
            f"{worst:.3g} > {max_deviation:.3g} (strain); is the belt running empty?"
        )
    return np.asarray(strain.mean(axis=0), dtype=np.float64)
