"""Health of each strain gauge channel, from the source's state and the chain's counters.

Per gauge, worst first: ERROR when the source is down (with its reason) or no sample has
arrived yet; STALE when the last sample is older than the timeout; WARN when samples were
saturated or more than a fraction were non-finite since the previous report, or when its
zero is in doubt (never tared, a tare that could not be kept); else OK.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.signal_chain import ChainCounters
from pipe_conveyor_monitor.acquisition.tare_store import Zero
from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import setting

__all__ = ["CounterWindow", "GaugeLimits", "GaugeWindow", "SourceState", "assess_gauge"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class GaugeLimits:
    """Sample silence after which a gauge is STALE (s); the non-finite share of the samples
    above which it is WARN (1).
    """

    stale_timeout: float = setting(
        1.0, "sample silence after which a gauge is STALE", "s", 0.01, 3600.0
    )
    max_dropped_fraction: float = setting(
        0.01, "share of non-finite samples per report above which a gauge is WARN", "1", 0.0, 1.0
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class SourceState:
    """The source's state: up or down with a message; receipt time (s) of the newest samples."""

    up: bool
    message: str
    last_sample_time: float | None


@dataclasses.dataclass(frozen=True, kw_only=True)
class GaugeWindow:
    """What one gauge saw since the previous report."""

    samples: int
    non_finite: int
    saturated: int


class CounterWindow:
    """Turns a chain's running per-gauge totals into per-report windows."""

    def __init__(self, channels: int) -> None:
        self._taken = np.zeros((3, channels), dtype=np.int64)

    @staticmethod
    def _totals(counters: ChainCounters) -> npt.NDArray[np.int64]:
        samples = np.full_like(counters.non_finite, counters.samples)
        return np.vstack([samples, counters.non_finite, counters.saturated])

    def peek(self, counters: ChainCounters) -> list[GaugeWindow]:
        """The windows since the last :meth:`take`, per gauge, without closing them."""
        delta = self._totals(counters) - self._taken
        return [
            GaugeWindow(samples=int(s), non_finite=int(n), saturated=int(x)) for s, n, x in delta.T
        ]

    def take(self, counters: ChainCounters) -> list[GaugeWindow]:
        """The windows since the last take, per gauge; the next window starts now."""
        windows = self.peek(counters)
        self._taken = self._totals(counters)
        return windows


def assess_gauge(
    source: SourceState, window: GaugeWindow, now: float, limits: GaugeLimits, zero: Zero
) -> HealthReport:
    """The level and message of one gauge at ``now`` (s), whose zero is ``zero``."""
    values = {
        "source": source.message,
        "zero": zero.source,
        "samples": str(window.samples),
        "non_finite_samples": str(window.non_finite),
        "saturated_samples": str(window.saturated),
    }
    if not source.up:
        return HealthReport(
            level=Level.ERROR, message=f"source down: {source.message}", values=values
        )
    if source.last_sample_time is None:
        return HealthReport(level=Level.ERROR, message="no samples yet", values=values)
    silence = now - source.last_sample_time
    if silence > limits.stale_timeout:
        return HealthReport(
            level=Level.STALE,
            message=f"no samples for {silence:.3g} s (timeout {limits.stale_timeout:g} s)",
            values=values,
        )
    warnings = []
    if window.saturated:
        warnings.append(
            f"{window.saturated} saturated samples (reading at the converter's full scale)"
        )
    if window.samples and window.non_finite > limits.max_dropped_fraction * window.samples:
        warnings.append(f"{window.non_finite} of {window.samples} samples dropped as non-finite")
    if zero.problem:
        warnings.append(zero.problem)
    if warnings:
        return HealthReport(level=Level.WARN, message="; ".join(warnings), values=values)
    return HealthReport(level=Level.OK, message="measuring", values=values)
