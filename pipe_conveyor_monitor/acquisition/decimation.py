"""Decimation of the filtered stream to the publish rate, block by block.

Keeps every ``factor``-th sample counting from the first sample ever seen, whatever the block
sizes, so that decimating in blocks equals decimating the whole signal. The low-pass ahead
of it is the anti-alias filter: at the default 100 Hz publish rate the 20 Hz cut-off sits
well below the 50 Hz Nyquist frequency.
"""

from __future__ import annotations

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError

__all__ = ["Decimator", "decimation_factor"]


def decimation_factor(sample_rate_hz: float, publish_rate_hz: float) -> int:
    """sample_rate / publish_rate as a whole number.

    Raises:
        ChainSettingsError: the rates are not positive or their ratio is not a whole number >= 1.
    """
    if not (sample_rate_hz > 0.0 and publish_rate_hz > 0.0):
        raise ChainSettingsError(
            f"rates must be > 0 Hz, got sample {sample_rate_hz!r}, publish {publish_rate_hz!r}"
        )
    ratio = sample_rate_hz / publish_rate_hz
    factor = round(ratio)
    if factor < 1 or abs(ratio - factor) > 1e-9 * ratio:
        raise ChainSettingsError(
            f"publish rate {publish_rate_hz:g} Hz must divide the sample rate "
            f"{sample_rate_hz:g} Hz a whole number of times (ratio {ratio:g})"
        )
    return factor


class Decimator:
    """Which rows of successive blocks to keep: every ``factor``-th sample of the stream."""

    def __init__(self, factor: int) -> None:
        if factor < 1:
            raise ChainSettingsError(f"factor must be >= 1, got {factor}")
        self.factor = factor
        self._offset = 0  # index in the next block of the next sample to keep

    def reset(self) -> None:
        """Start again: the next sample is kept."""
        self._offset = 0

    def rows(self, length: int) -> slice:
        """The rows to keep from the next block of ``length`` rows, as a slice (a view of the
        block, no copy); advances the phase.
        """
        kept = slice(self._offset, length, self.factor)
        self._offset = (self._offset - length) % self.factor
        return kept
