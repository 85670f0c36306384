"""What every bridge source offers the strain_sensor node."""

from __future__ import annotations

import dataclasses
from typing import Protocol

from pipe_conveyor_monitor.acquisition.samples import SampleBlock

__all__ = ["BridgeSource", "SourceStatus"]


@dataclasses.dataclass(frozen=True)
class SourceStatus:
    """Whether the source delivers samples, and a one-line reason or state."""

    up: bool
    message: str


class BridgeSource(Protocol):
    """A non-blocking supplier of bridge samples; ``read`` never waits on hardware."""

    @property
    def channels(self) -> int:
        """Number of gauge channels in every block."""
        ...

    @property
    def sample_rate_hz(self) -> float:
        """Rate of the rows, Hz (the filter is designed for it)."""
        ...

    def read(self, now_ns: int) -> SampleBlock:
        """The samples acquired since the previous call, up to ``now_ns`` (ROS time, ns)."""
        ...

    def status(self) -> SourceStatus:
        """Up, or down with the reason."""
        ...

    def close(self) -> None:
        """Release connections, threads and files."""
        ...
