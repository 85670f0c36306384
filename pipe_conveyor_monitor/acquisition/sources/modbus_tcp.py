"""Bridge samples polled from a strain transmitter or PLC over Modbus TCP.

A :class:`ModbusTcpSource` is a :class:`~.source.BridgeSource` on a
:class:`~pipe_conveyor_monitor.acquisition.sources.modbus_poller.ModbusPoller`: each poll is one row
of readings, one per gauge channel, converted from their unit to Vout / Vex.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.sources.modbus_poller import (
    ModbusConnection,
    ModbusPoller,
    RegisterMap,
)
from pipe_conveyor_monitor.acquisition.sources.source import SourceStatus

__all__ = ["ModbusSettings", "ModbusTcpSource"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModbusSettings:
    """Server and device, register map and the unit of its readings, poll rate (Hz), and
    the bridge excitation (V) for readings in volts.
    """

    connection: ModbusConnection
    registers: RegisterMap
    unit: ReadingUnit
    poll_rate_hz: float = 200.0
    excitation: float = 5.0


class ModbusTcpSource:
    """A polling Modbus TCP client as a :class:`~.source.BridgeSource`."""

    def __init__(self, settings: ModbusSettings, clock_ns: Callable[[], int]) -> None:
        self.settings = settings
        self._poller = ModbusPoller(
            settings.connection, settings.registers, settings.poll_rate_hz, clock_ns
        )

    @property
    def channels(self) -> int:
        """Number of gauge channels."""
        return len(self.settings.registers.addresses)

    @property
    def sample_rate_hz(self) -> float:
        """The poll rate."""
        return self.settings.poll_rate_hz

    def read(self, now_ns: int) -> SampleBlock:
        """The rows polled since the previous read, as Vout / Vex."""
        times, rows = self._poller.take()
        if not rows:
            return SampleBlock.empty(self.channels)
        ratios = self.settings.unit.to_ratio(np.vstack(rows), self.settings.excitation)
        return SampleBlock(np.asarray(times, dtype=np.int64), ratios)

    def status(self) -> SourceStatus:
        """Up while polls succeed; down with the reason while they fail."""
        return self._poller.status()

    def close(self) -> None:
        """Stop polling and close the connection."""
        self._poller.close()
