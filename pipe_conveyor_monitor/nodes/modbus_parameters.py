"""The Modbus TCP client's settings, shared by the nodes that poll the plant (strain_sensor
with ``source: modbus``, plant_feed): server, device and timeouts, register table and
encoding.
"""

from __future__ import annotations

import dataclasses

from pipe_conveyor_monitor.acquisition.sources.modbus_poller import (
    ModbusConnection,
    RegisterDataType,
    RegisterType,
)
from pipe_conveyor_monitor.core.settings import group, setting

__all__ = ["ModbusClientParameters"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModbusClientParameters:
    """Where the client connects, the register table it reads and how a reading is encoded."""

    connection: ModbusConnection = group(ModbusConnection)
    register_type: RegisterType = setting(
        RegisterType.INPUT, "register table read (input: code 4, holding: code 3)", read_only=True
    )
    data_type: RegisterDataType = setting(
        RegisterDataType.INT16, "encoding of a reading", read_only=True
    )
