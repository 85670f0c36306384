"""Bridge samples replayed from a LabVIEW TDMS recording (npTDMS), for incident review.

The file is opened for streaming, so only the replayed stretch is in memory. Rows are the
chosen channels of one group, scaled by ``scale`` into ``unit``. The sample rate comes from
the channels' ``wf_increment`` (else from the settings). Stamps are the recorded acquisition
times (``wf_start_time`` plus k / rate) when the file has them, else the replay start plus
k / rate. Real time replays at the recorded pace; otherwise each read takes the next
``chunk_s`` of recording, as fast as the node asks.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from nptdms import TdmsChannel, TdmsFile

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.sources.source import SourceStatus
from pipe_conveyor_monitor.core.units import NS_PER_S

__all__ = ["TdmsReplay", "TdmsReplaySettings"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class TdmsReplaySettings:
    """File, group, channels (empty: all of the group), scaling (value = raw x scale in
    ``unit``), excitation (V, for readings in volts), pace, and the sample rate (Hz) used
    when the file states none.
    """

    path: Path
    group: str
    channels: tuple[str, ...] = ()
    unit: ReadingUnit = ReadingUnit.MILLIVOLT_PER_VOLT
    scale: float = 1.0
    excitation: float = 5.0
    realtime: bool = True
    sample_rate_hz: float | None = None
    chunk_s: float = 0.5


class TdmsReplay:
    """A TDMS recording as a :class:`~.source.BridgeSource`."""

    def __init__(self, settings: TdmsReplaySettings) -> None:
        self.settings = settings
        try:
            self._file = TdmsFile.open(settings.path)
        except (OSError, ValueError) as error:
            raise SourceConfigError(f"cannot open TDMS file {settings.path}: {error}") from error
        try:
            self._channels = self._select_channels()
            self._rate = self._sample_rate()
        except SourceConfigError:
            self._file.close()
            raise
        self._length = len(self._channels[0])
        self._start_ns = self._recorded_start_ns()
        self._replay_start_ns: int | None = None
        self._next = 0

    @property
    def channels(self) -> int:
        """Number of replayed channels."""
        return len(self._channels)

    @property
    def sample_rate_hz(self) -> float:
        """The recording's sample rate."""
        return self._rate

    def read(self, now_ns: int) -> SampleBlock:
        """The recorded rows due by ``now_ns`` (real time) or the next chunk."""
        if self._replay_start_ns is None:
            self._replay_start_ns = now_ns
        if self.settings.realtime:
            # rows 0 .. floor(elapsed x rate) are due: row 0 is replayed at the start itself
            due = int((now_ns - self._replay_start_ns) * self._rate // NS_PER_S) + 1
        else:
            due = self._next + max(1, round(self.settings.chunk_s * self._rate))
        due = min(due, self._length)
        if due <= self._next:
            return SampleBlock.empty(self.channels)
        raw = np.column_stack([channel[self._next : due] for channel in self._channels])
        ratio = self.settings.unit.to_ratio(raw * self.settings.scale, self.settings.excitation)
        start_ns = self._replay_start_ns if self._start_ns is None else self._start_ns
        indices = np.arange(self._next, due, dtype=np.int64)
        self._next = due
        return SampleBlock(
            start_ns + np.round(indices * (NS_PER_S / self._rate)).astype(np.int64), ratio
        )

    def status(self) -> SourceStatus:
        """Up; the message says how far the replay is."""
        name = self.settings.path.name
        if self._next >= self._length:
            return SourceStatus(
                up=True, message=f"replay of {name} finished ({self._length} samples)"
            )
        return SourceStatus(
            up=True, message=f"replaying {name}: sample {self._next} of {self._length}"
        )

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def _select_channels(self) -> list[TdmsChannel]:
        groups = [group.name for group in self._file.groups()]
        if self.settings.group not in groups:
            raise SourceConfigError(
                f"{self.settings.path} has no group {self.settings.group!r}; groups: {groups}"
            )
        group = self._file[self.settings.group]
        available = [channel.name for channel in group.channels()]
        wanted = list(self.settings.channels) or available
        missing = [name for name in wanted if name not in available]
        if missing or not wanted:
            raise SourceConfigError(
                f"group {self.settings.group!r} lacks channel(s) {missing}; it has {available}"
            )
        channels = [group[name] for name in wanted]
        lengths = {len(channel) for channel in channels}
        if len(lengths) != 1 or 0 in lengths:
            raise SourceConfigError(
                f"channels {wanted} must be non-empty and of one length, "
                f"got lengths {sorted(lengths)}"
            )
        return channels

    def _sample_rate(self) -> float:
        increments = {channel.properties.get("wf_increment") for channel in self._channels}
        if increments == {None}:
            if self.settings.sample_rate_hz is None or not self.settings.sample_rate_hz > 0.0:
                raise SourceConfigError(
                    f"{self.settings.path} states no wf_increment; set the sample rate"
                )
            return self.settings.sample_rate_hz
        if len(increments) != 1 or None in increments:
            raise SourceConfigError(f"the channels disagree on wf_increment: {increments}")
        increment = float(increments.pop())
        if not increment > 0.0:
            raise SourceConfigError(f"wf_increment must be > 0 s, got {increment!r}")
        return 1.0 / increment

    def _recorded_start_ns(self) -> int | None:
        start = self._channels[0].properties.get("wf_start_time")
        if start is None:
            return None
        return int(np.datetime64(start, "ns").astype(np.int64))
