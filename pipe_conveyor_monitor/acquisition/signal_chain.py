"""The signal chain of one gauge station: bridge readings in, filtered strain and force out.

Per block of samples (no per-sample Python loop): quarter-bridge conversion to strain,
saturation flags (|Vout/Vex| at the converter's full scale), the streaming low-pass,
decimation to the publish rate, and force from the plant calibration.

A gap in the time stamps longer than ``gap_timeout_s`` (or time running backwards) starts the
filter and the decimation afresh at the first sample after it, since filtering across the
gap would smear old and new signal together. Non-finite samples are bridged inside the filter
(see :mod:`low_pass`); the outputs they produce are marked not valid, so that a held value is
never passed on as a measurement. So are outputs whose strain or force is not finite (a
reading of exactly -0.5 V/V, where the bridge equation divides by zero; a force that
overflows the calibration).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.decimation import Decimator, decimation_factor
from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError, SampleShapeError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign, StreamingLowPass
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.core.units import NS_PER_S

__all__ = ["ChainCounters", "ChainOutput", "ChainSettings", "SignalChain"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ChainSettings:
    """Bridge, filter, publish rate (Hz), converter full scale (|Vout/Vex|, V/V) and the
    time-stamp gap (s) beyond which the filter starts afresh.
    """

    bridge: QuarterBridge = dataclasses.field(default_factory=QuarterBridge)
    low_pass: LowPassDesign = dataclasses.field(default_factory=LowPassDesign)
    publish_rate_hz: float = 100.0
    full_scale_ratio: float = 2.0e-3
    gap_timeout_s: float = 0.1

    def __post_init__(self) -> None:
        decimation_factor(self.low_pass.sample_rate_hz, self.publish_rate_hz)
        if not self.full_scale_ratio > 0.0:
            raise ChainSettingsError(
                f"full_scale_ratio must be > 0 V/V, got {self.full_scale_ratio!r}"
            )
        if not self.gap_timeout_s > 1.0 / self.low_pass.sample_rate_hz:
            raise ChainSettingsError(
                f"gap_timeout_s {self.gap_timeout_s!r} must exceed one sample period "
                f"({1.0 / self.low_pass.sample_rate_hz:g} s)"
            )


@dataclasses.dataclass(frozen=True)
class ChainOutput:
    """Decimated rows: time (ns, (m,)), filtered strain (dimensionless) and force (N), both
    (m, gauges), and ``valid`` (m, gauges): False where the input sample was not finite.
    """

    times_ns: npt.NDArray[np.int64]
    strain: FloatArray
    force: FloatArray
    valid: BoolArray

    def __len__(self) -> int:
        return int(self.times_ns.shape[0])

    def newest_valid_force(self, *, into: FloatArray) -> None:
        """Write each gauge's newest valid force (N) into ``into`` (shape (gauges,)); a gauge
        with no valid row in this output keeps its entry.
        """
        if len(self) == 0:
            return
        rows = np.arange(len(self))[:, np.newaxis]
        newest = np.where(self.valid, rows, -1).max(axis=0)
        columns = np.flatnonzero(newest >= 0)
        into[columns] = self.force[newest[columns], columns]


@dataclasses.dataclass
class ChainCounters:
    """Running totals since the chain was built: input rows, and per gauge the non-finite
    and the saturated samples; how many times a gap restarted the filter.
    """

    samples: int
    non_finite: npt.NDArray[np.int64]
    saturated: npt.NDArray[np.int64]
    filter_restarts: int = 0


class SignalChain:
    """Bridge readings of ``channels`` gauges to filtered strain and force, block by block."""

    def __init__(
        self, settings: ChainSettings, calibration: ForceCalibration, channels: int
    ) -> None:
        if len(calibration.gains) != channels:
            raise ChainSettingsError(
                f"calibration has {len(calibration.gains)} gauges, not {channels}"
            )
        self.channels = channels
        self.calibration = calibration
        self.counters = ChainCounters(
            samples=0,
            non_finite=np.zeros(channels, dtype=np.int64),
            saturated=np.zeros(channels, dtype=np.int64),
        )
        self._last_time_ns: int | None = None
        self.reconfigure(settings)

    def reconfigure(self, settings: ChainSettings) -> None:
        """Use new settings; the filter starts afresh at the next sample."""
        self.settings = settings
        self._filter = StreamingLowPass(settings.low_pass, self.channels)
        self._decimator = Decimator(
            decimation_factor(settings.low_pass.sample_rate_hz, settings.publish_rate_hz)
        )

    def process(self, block: SampleBlock) -> ChainOutput:
        """Filtered, decimated strain and force of ``block``'s rows (any number, even 0)."""
        if block.channels != self.channels:
            raise SampleShapeError(f"block has {block.channels} channels, expected {self.channels}")
        outputs = [self._process_segment(segment) for segment in self._segments(block)]
        if len(outputs) == 1:  # the usual case: no jump in the stamps
            return outputs[0]
        if not outputs:
            empty = np.empty((0, self.channels))
            return ChainOutput(np.empty(0, dtype=np.int64), empty, empty, empty.astype(bool))
        return ChainOutput(
            np.concatenate([o.times_ns for o in outputs]),
            np.vstack([o.strain for o in outputs]),
            np.vstack([o.force for o in outputs]),
            np.vstack([o.valid for o in outputs]),
        )

    def _segments(self, block: SampleBlock) -> list[SampleBlock]:
        """``block`` split where the stamps jump; the filter restarts before each jump."""
        if len(block) == 0:
            return []
        gap_ns = self.settings.gap_timeout_s * NS_PER_S
        times = block.times_ns
        previous = times[0] if self._last_time_ns is None else self._last_time_ns
        self._last_time_ns = int(times[-1])
        inner = times[1:] - times[:-1]
        if 0 <= times[0] - previous <= gap_ns and (
            inner.size == 0 or (inner.min() >= 0 and inner.max() <= gap_ns)
        ):
            return [block]  # the usual case, checked without building the steps
        steps = np.diff(times, prepend=previous)
        breaks = np.flatnonzero((steps > gap_ns) | (steps < 0))
        bounds = np.unique([0, *breaks.tolist(), len(block)]).tolist()
        segments = []
        for start, stop in itertools.pairwise(bounds):
            if start in breaks:
                self._restart()
            segments.append(SampleBlock(block.times_ns[start:stop], block.ratio[start:stop]))
        return segments

    def _restart(self) -> None:
        self._filter.reset()
        self._decimator.reset()
        self.counters.filter_restarts += 1

    def _process_segment(self, segment: SampleBlock) -> ChainOutput:
        ratio = segment.ratio
        # a non-finite reading gives a non-finite strain, and so does -0.5 V/V (division by 0)
        raw_strain = self.settings.bridge.strain(ratio)
        usable = np.isfinite(raw_strain)
        all_usable = bool(usable.all())  # the usual case, with fewer temporaries
        self.counters.samples += len(segment)
        full_scale = self.settings.full_scale_ratio
        if not all_usable:
            self.counters.non_finite += np.count_nonzero(~usable, axis=0)
        if not (all_usable and -full_scale < ratio.min() and ratio.max() < full_scale):
            at_full_scale = np.isfinite(ratio) & (np.abs(ratio) >= full_scale)
            self.counters.saturated += np.count_nonzero(at_full_scale, axis=0)
        strain = self._filter.process(raw_strain, finite=all_usable)
        kept = self._decimator.rows(len(segment))
        kept_strain = strain[kept]
        with np.errstate(over="ignore", invalid="ignore"):
            force = self.calibration.force(kept_strain)
        # nothing held by the filter or overflowing goes out as a measurement
        valid = usable[kept] & np.isfinite(force) & np.isfinite(kept_strain)
        return ChainOutput(segment.times_ns[kept], kept_strain, force, valid)
