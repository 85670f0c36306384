"""The Modbus TCP client's parameters, shared by the nodes that poll the plant (strain_sensor
with ``source: modbus``, plant_feed): server, device, register table and encoding, timeouts.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipe_conveyor_monitor.acquisition.sources.modbus_poller import (
    ModbusConnection,
    RegisterDataType,
    RegisterType,
)
from pipe_conveyor_monitor.nodes.ros_parameters import NodeParameter, node_parameter

__all__ = ["MODBUS_PARAMETERS", "modbus_connection_from"]

MODBUS_PARAMETERS: dict[str, NodeParameter] = {
    "modbus.host": node_parameter("127.0.0.1", "address of the transmitter or PLC", read_only=True),
    "modbus.port": node_parameter(502, "TCP port", "1", 1, 65535, read_only=True),
    "modbus.unit_id": node_parameter(1, "Modbus unit (device) id", "1", 0, 255, read_only=True),
    "modbus.register_type": node_parameter(
        "input",
        "register table read (input: code 4, holding: code 3)",
        choices=tuple(t.value for t in RegisterType),
        read_only=True,
    ),
    "modbus.data_type": node_parameter(
        "int16",
        "encoding of a reading",
        choices=tuple(t.value for t in RegisterDataType),
        read_only=True,
    ),
    "modbus.timeout": node_parameter(0.5, "request timeout", "s", 0.01, 30.0, read_only=True),
    "modbus.max_backoff": node_parameter(
        5.0, "longest delay between reconnection attempts", "s", 0.1, 600.0, read_only=True
    ),
}


def modbus_connection_from(values: Mapping[str, Any]) -> ModbusConnection:
    """Server, device and timeouts from the parameter values."""
    return ModbusConnection(
        host=str(values["modbus.host"]),
        port=int(values["modbus.port"]),
        unit_id=int(values["modbus.unit_id"]),
        timeout_s=float(values["modbus.timeout"]),
        max_backoff_s=float(values["modbus.max_backoff"]),
    )
