"""The feed as the plant knows it: particle size, mass flow and belt speed, each fixed by a
setting (e.g. the crusher's closed-side setting) or polled from the PLC over Modbus TCP
(belt scale, drive), read-only, converted to SI units (m, kg/s, m/s).

A polled value that is not finite, or that no feed can have (a negative flow, speed or
size; a size of 0: what a signed register of 0x8000 or 0xFFFF read as a value gives), is
dropped and counted with its reason; nothing is published for a quantity whose source is
down. Nothing here is ever written to the PLC.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.sources.modbus_poller import (
    ModbusConnection,
    ModbusPoller,
    RegisterDataType,
    RegisterMap,
    RegisterType,
)
from pipe_conveyor_monitor.acquisition.sources.source import SourceStatus
from pipe_conveyor_monitor.core.feed import FeedQuantity

__all__ = [
    "UNITS",
    "FeedChannel",
    "FeedOrigin",
    "FeedQuantity",
    "FeedReading",
    "PlantFeed",
    "PlantFeedSettings",
]


UNITS: dict[FeedQuantity, dict[str, float]] = {
    FeedQuantity.PARTICLE_SIZE: {"m": 1.0, "mm": 1.0e-3},
    FeedQuantity.MASS_FLOW: {"kg/s": 1.0, "t/h": 1000.0 / 3600.0},
    FeedQuantity.BELT_SPEED: {"m/s": 1.0, "m/min": 1.0 / 60.0},
}
"""The units a register may be in, and the factor to the SI unit."""


class FeedOrigin(enum.Enum):
    """Where a quantity comes from."""

    PARAMETER = "parameter"
    MODBUS = "modbus"
    NONE = "none"


@dataclasses.dataclass(frozen=True, kw_only=True)
class FeedChannel:
    """One quantity: its origin; a fixed value (SI, origin parameter); or the register, its
    scale (unit per raw count) and unit (origin modbus).
    """

    quantity: FeedQuantity
    origin: FeedOrigin
    value: float = 0.0
    address: int = 0
    scale: float = 1.0
    unit: str = ""

    def __post_init__(self) -> None:
        name = self.quantity.value
        if self.origin is FeedOrigin.PARAMETER and not (
            math.isfinite(self.value) and self.value > 0
        ):
            raise SourceConfigError(
                f"{name}.source is parameter: {name}.value must be set above 0, got {self.value}"
            )
        if self.origin is FeedOrigin.MODBUS:
            units = UNITS[self.quantity]
            if self.unit not in units:
                raise SourceConfigError(
                    f"{name}.unit must be one of {', '.join(units)}, got {self.unit!r}"
                )
            if not (math.isfinite(self.scale) and self.scale != 0):
                raise SourceConfigError(f"{name}.scale must be finite and not 0, got {self.scale}")

    def implausible(self, value: float) -> str | None:
        """Why ``value`` (SI) cannot be this quantity's (None: it can)."""
        if not math.isfinite(value):
            return f"non-finite {self.quantity.value} readings"
        if value < 0 or (value == 0 and self.quantity is FeedQuantity.PARTICLE_SIZE):
            return (
                f"implausible {self.quantity.value} {value:.6g} {self.quantity.unit} "
                "(check modbus.data_type and the scale)"
            )
        return None

    @property
    def to_si(self) -> float:
        """SI units per raw count."""
        return self.scale * UNITS[self.quantity][self.unit]


@dataclasses.dataclass(frozen=True, kw_only=True)
class PlantFeedSettings:
    """The quantities, and the PLC's connection, register table and encoding; the period
    (s) of the fixed values and of the polls.
    """

    channels: tuple[FeedChannel, ...]
    connection: ModbusConnection
    register_type: RegisterType = RegisterType.HOLDING
    data_type: RegisterDataType = RegisterDataType.INT16
    period_s: float = 0.1

    def __post_init__(self) -> None:
        if all(c.origin is FeedOrigin.NONE for c in self.channels):
            raise SourceConfigError(
                "nothing to publish: set particle_size.source, mass_flow.source or "
                "belt_speed.source to parameter or modbus"
            )

    def polled(self) -> tuple[FeedChannel, ...]:
        return tuple(c for c in self.channels if c.origin is FeedOrigin.MODBUS)

    def describe(self, channel: FeedChannel) -> str:
        """Where ``channel`` comes from, in words."""
        if channel.origin is FeedOrigin.PARAMETER:
            return f"parameter {channel.quantity.value}.value"
        if channel.origin is FeedOrigin.NONE:
            return "none"
        return (
            f"modbus {self.connection.address} {self.register_type.value} register "
            f"{channel.address} ({self.data_type.value} x {channel.scale:g} {channel.unit})"
        )


@dataclasses.dataclass(frozen=True)
class FeedReading:
    """One value of a quantity (SI) and when it was read (ns)."""

    quantity: FeedQuantity
    value: float
    stamp_ns: int


class PlantFeed:
    """The fixed values and the polled registers of :class:`PlantFeedSettings`."""

    def __init__(self, settings: PlantFeedSettings, clock_ns: Callable[[], int]) -> None:
        self.settings = settings
        self.dropped = dict.fromkeys(FeedQuantity, 0)
        """Polled values dropped so far (not finite, implausible), per quantity."""
        self.last_dropped: dict[FeedQuantity, str] = {}
        """Why the latest value of each quantity was dropped."""
        polled = settings.polled()
        self._poller = (
            ModbusPoller(
                settings.connection,
                RegisterMap(
                    register_type=settings.register_type,
                    addresses=tuple(c.address for c in polled),
                    data_type=settings.data_type,
                    scales=tuple(c.to_si for c in polled),
                ),
                1.0 / settings.period_s,
                clock_ns,
            )
            if polled
            else None
        )

    def read(self, now_ns: int) -> list[FeedReading]:
        """The fixed values at ``now_ns``, and every poll since the previous read."""
        readings = [
            FeedReading(c.quantity, c.value, now_ns)
            for c in self.settings.channels
            if c.origin is FeedOrigin.PARAMETER
        ]
        if self._poller is None:
            return readings
        times, rows = self._poller.take()
        for stamp, row in zip(times, rows, strict=True):
            for channel, value in zip(self.settings.polled(), row.tolist(), strict=True):
                reason = channel.implausible(value)
                if reason is None:
                    readings.append(FeedReading(channel.quantity, value, stamp))
                else:
                    self.dropped[channel.quantity] += 1
                    self.last_dropped[channel.quantity] = reason
        return readings

    def status(self) -> SourceStatus:
        """The PLC's poller's (up with nothing to poll)."""
        if self._poller is None:
            return SourceStatus(up=True, message="fixed values")
        return self._poller.status()

    def close(self) -> None:
        if self._poller is not None:
            self._poller.close()
