"""The alarm server on loopback, read and written by a real pymodbus client as a PLC would."""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from loopback import HOST, free_port
from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ConnectionException
from waiting import wait_until

from pipe_conveyor_monitor.detection.levels import Level
from pipe_conveyor_monitor.fieldbus.alarm_registers import REGISTER_COUNT, GaugeSlots
from pipe_conveyor_monitor.fieldbus.alarm_server import (
    AlarmServer,
    AlarmServerSettings,
    AlarmServerSettingsError,
)

ILLEGAL_FUNCTION = 1
TABLE = [k % 65536 for k in range(1000, 1000 + REGISTER_COUNT)]


@pytest.fixture
def settings() -> AlarmServerSettings:
    return AlarmServerSettings(address=HOST, port=free_port(), unit_id=3, retry_s=0.1)


@pytest.fixture
def server(settings: AlarmServerSettings) -> Iterator[AlarmServer]:
    alarms = AlarmServer(settings, TABLE)
    wait_until(lambda: alarms.status().listening, awaiting="the alarm server listening")
    yield alarms
    alarms.close()


@pytest.fixture
def client(settings: AlarmServerSettings, server: AlarmServer) -> Iterator[ModbusTcpClient]:
    plc = ModbusTcpClient(HOST, port=settings.port, timeout=2.0, retries=0)
    assert plc.connect()
    yield plc
    plc.close()


def read(client: ModbusTcpClient, code: int, address: int = 0, count: int = 125) -> list[int]:
    reader = client.read_holding_registers if code == 3 else client.read_input_registers
    response = reader(address, count=count, device_id=3)
    assert not response.isError(), response
    return list(response.registers)


def test_holding_and_input_reads_answer_the_latest_table(
    server: AlarmServer, client: ModbusTcpClient
) -> None:
    assert read(client, 3) == TABLE[:125]
    assert read(client, 4, 200, 88) == TABLE[200:]
    server.publish([5] * REGISTER_COUNT)
    assert read(client, 4, 100, 3) == [5, 5, 5]
    assert server.status().reads == 3


WRITES: dict[str, Callable[[ModbusTcpClient], Any]] = {
    "write single register (6)": lambda c: c.write_register(0, 99, device_id=3),
    "write multiple registers (16)": lambda c: c.write_registers(0, [99, 98], device_id=3),
    "write single coil (5)": lambda c: c.write_coil(0, True, device_id=3),
    "write multiple coils (15)": lambda c: c.write_coils(0, [True] * 8, device_id=3),
    "mask write register (22)": lambda c: c.mask_write_register(
        address=0, and_mask=0, or_mask=0xFFFF, device_id=3
    ),
    "read/write multiple registers (23)": lambda c: c.readwrite_registers(
        read_address=0, read_count=1, write_address=0, values=[99], device_id=3
    ),
    "read coils (1)": lambda c: c.read_coils(0, count=8, device_id=3),
}


@pytest.mark.parametrize("request_name", sorted(WRITES))
def test_every_request_but_a_register_read_gets_illegal_function_and_changes_nothing(
    server: AlarmServer, client: ModbusTcpClient, request_name: str
) -> None:
    response = WRITES[request_name](client)
    assert response.isError()
    assert response.exception_code == ILLEGAL_FUNCTION
    assert read(client, 3, 0, 4) == TABLE[:4]
    assert server.status().refused == 1


def test_an_address_in_use_is_an_error_with_the_reason_until_it_frees(
    settings: AlarmServerSettings,
) -> None:
    with socket.create_server((HOST, settings.port)) as squatter:
        alarms = AlarmServer(settings, TABLE)
        try:
            wait_until(lambda: alarms.status().failure is not None, awaiting="the failure")
            report = alarms.report(GaugeSlots(["gauge_0"]))
            assert report.level is Level.ERROR
            assert report.message == (
                f"cannot listen on {HOST}:{settings.port}: Address already in use; "
                "trying again every 0.1 s"
            )
            squatter.close()
            wait_until(lambda: alarms.status().listening, awaiting="listening once it is free")
            assert alarms.report(GaugeSlots(["gauge_0"])).values["slot_0"] == "gauge_0"
        finally:
            alarms.close()


def test_closing_closes_the_connections_and_frees_the_port(
    settings: AlarmServerSettings, server: AlarmServer, client: ModbusTcpClient
) -> None:
    assert read(client, 4, 0, 1) == TABLE[:1]
    server.close()
    with pytest.raises(ConnectionException, match="Connection unexpectedly closed"):
        client.read_input_registers(0, count=1, device_id=3)
    with socket.create_server((HOST, settings.port)):  # would raise if the port were bound
        pass


def test_gauges_without_a_slot_are_a_warning_naming_them(server: AlarmServer) -> None:
    slots = GaugeSlots([f"g{k}" for k in range(33)])
    report = server.report(slots)
    assert report.level is Level.WARN
    assert report.message.endswith("beyond the 32 gauge slots, not on the map: g32")


def test_an_address_that_is_not_an_ip_address_is_refused_by_name() -> None:
    with pytest.raises(AlarmServerSettingsError, match=r"'plc\.local' is not an IP address"):
        AlarmServerSettings(address="plc.local")
