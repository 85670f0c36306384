"""Streaming Butterworth low-pass over blocks of multi-channel samples.

Designed with scipy.signal as second-order sections and run with sosfilt, carrying the
filter state ``zi`` from block to block, so that filtering a signal in blocks of any size
gives the same output as filtering it whole. The state starts in steady state at the first
sample (no start-up step from zero).

Non-finite samples never reach the filter state (one NaN would poison an IIR filter for
good): each is replaced by the channel's last finite value (a zero-order hold bridging the
gap, which keeps the channels aligned in time). A channel that has had no
finite value yet holds at 0. A longer outage is the caller's to detect (a gap in the time
stamps), answered with :meth:`StreamingLowPass.reset`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError, SampleShapeError

__all__ = ["LowPassDesign", "StreamingLowPass"]

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True, kw_only=True)
class LowPassDesign:
    """Butterworth low-pass: cut-off (-3 dB) in Hz, order, sample rate in Hz."""

    cutoff_hz: float = 20.0
    order: int = 4
    sample_rate_hz: float = 1000.0

    def __post_init__(self) -> None:
        nyquist = self.sample_rate_hz / 2.0
        if not 0.0 < self.cutoff_hz < nyquist:
            raise ChainSettingsError(
                f"cut-off {self.cutoff_hz!r} Hz must lie in (0, {nyquist:g}) Hz, "
                f"below the Nyquist frequency of {self.sample_rate_hz:g} Hz sampling"
            )
        if not 1 <= self.order <= 12:
            raise ChainSettingsError(f"order must lie in [1, 12], got {self.order!r}")

    def sections(self) -> FloatArray:
        """Second-order sections of the design (scipy's ``sos`` layout)."""
        from scipy import signal  # noqa: PLC0415 (a second to load: not before a filter is made)

        return np.asarray(
            signal.butter(self.order, self.cutoff_hz, fs=self.sample_rate_hz, output="sos"),
            dtype=np.float64,
        )


class StreamingLowPass:
    """Low-pass filter of ``channels`` channels fed blocks shaped (samples, channels)."""

    def __init__(self, design: LowPassDesign, channels: int) -> None:
        if channels < 1:
            raise ChainSettingsError(f"channels must be >= 1, got {channels}")
        self.design = design
        self.channels = channels
        from scipy import signal  # noqa: PLC0415 (as in LowPassDesign.sections)

        self._sosfilt = signal.sosfilt
        self._sos = design.sections()
        self._unit_state = signal.sosfilt_zi(self._sos)  # (sections, 2) for a unit step
        self._state: FloatArray | None = None
        self._last_finite = np.full(channels, np.nan)

    def reset(self) -> None:
        """Forget the state: the next block starts in steady state at its first sample."""
        self._state = None
        self._last_finite = np.full(self.channels, np.nan)

    def process(self, block: npt.ArrayLike, *, finite: bool = False) -> FloatArray:
        """Filtered block, same shape (samples, channels); ``finite``: the caller knows
        every sample is finite (nothing to bridge, nothing to check).
        """
        samples = np.asarray(block, dtype=np.float64)
        if samples.ndim != 2:
            samples = np.array(samples, ndmin=2)
        if samples.shape[1] != self.channels:
            raise SampleShapeError(
                f"block has {samples.shape[1]} channels, expected {self.channels}"
            )
        if samples.shape[0] == 0:
            return samples
        if finite:
            self._last_finite = samples[-1].copy()
        else:
            samples = self._bridge_non_finite(samples)
        if self._state is None:
            self._state = self._unit_state[:, :, np.newaxis] * samples[0][np.newaxis, np.newaxis, :]
        filtered, self._state = self._sosfilt(self._sos, samples, axis=0, zi=self._state)
        return np.asarray(filtered, dtype=np.float64)

    def _bridge_non_finite(self, samples: FloatArray) -> FloatArray:
        finite = np.isfinite(samples)
        if finite.all():
            self._last_finite = samples[-1].copy()
            return samples
        # index of the latest finite sample at or before each row, per channel (-1: none yet)
        rows = np.where(finite, np.arange(samples.shape[0])[:, np.newaxis], -1)
        latest = np.maximum.accumulate(rows, axis=0)
        padded = np.vstack([self._last_finite[np.newaxis, :], samples])
        held = np.take_along_axis(padded, latest + 1, axis=0)
        held = np.where(np.isnan(held), 0.0, held)
        self._last_finite = np.where(latest[-1] >= 0, held[-1], self._last_finite)
        return held
