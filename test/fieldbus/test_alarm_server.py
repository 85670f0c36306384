"""The alarm server on loopback, read and written by a real pymodbus client as a PLC would."""

from __future__ import annotations

import dataclasses
import socket
import struct
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from loopback import HOST, free_port
from modbus_frames import answer, request
from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ConnectionException
from waiting import wait_until

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.fieldbus.alarm_registers import REGISTER_COUNT, Slots
from pipe_conveyor_monitor.fieldbus.alarm_server import (
    AlarmServer,
    AlarmServerSettings,
    AlarmServerSettingsError,
)

pytestmark = pytest.mark.unit

ILLEGAL_FUNCTION, ILLEGAL_ADDRESS, ILLEGAL_VALUE, GATEWAY_TARGET_FAILED = 1, 2, 3, 0x0B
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
    assert read(client, 4, 200, 88) == TABLE[200:288]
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
            report = alarms.report(Slots(["gauge_0"]))
            assert report.level is Level.ERROR
            assert report.message == (
                f"cannot listen on {HOST}:{settings.port}: Address already in use; "
                "trying again every 0.1 s"
            )
            squatter.close()
            wait_until(lambda: alarms.status().listening, awaiting="listening once it is free")
            assert alarms.report(Slots(["gauge_0"])).values["slot_0"] == "gauge_0"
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
    slots = Slots([f"g{k}" for k in range(33)])
    report = server.report(slots)
    assert report.level is Level.WARN
    assert report.message.endswith("beyond the 32 gauge slots, not on the map: g32")


def test_an_address_that_is_not_an_ip_address_is_refused_by_name() -> None:
    with pytest.raises(AlarmServerSettingsError, match=r"'plc\.local' is not an IP address"):
        AlarmServerSettings(address="plc.local")


@pytest.fixture
def raw(settings: AlarmServerSettings, server: AlarmServer) -> Iterator[socket.socket]:
    """A client speaking the protocol byte by byte, as an odd or hostile one would."""
    with socket.create_connection((HOST, settings.port), timeout=2.0) as connection:
        yield connection


def test_every_function_code_but_the_register_reads_gets_illegal_function_and_is_counted(
    server: AlarmServer, raw: socket.socket
) -> None:
    """Diagnostics (8: restart communications, clear counters, listen-only), event counters
    (11, 12), report server id (17), file records (20), FIFO (24), device identification
    (43) and every other code: exception 01, nothing else.
    """
    codes = [code for code in range(1, 128) if code not in (3, 4)]
    for code in codes:
        raw.sendall(request(3, bytes([code, 0, 0, 0, 1])))
        assert answer(raw) == request(3, bytes([code | 0x80, ILLEGAL_FUNCTION]))
    assert server.status().refused == len(codes)
    assert server.status().reads == 0
    raw.sendall(request(3, bytes([3, 0, 0, 0, 2])))  # and the connection still reads
    assert answer(raw) == request(3, bytes([3, 4, *struct.pack(">HH", *TABLE[:2])]))


@pytest.mark.parametrize(
    ("pdu", "exception"),
    [
        (bytes([3, 0, 0, 0, 0]), ILLEGAL_VALUE),  # a count of 0
        (bytes([4, 0, 0, 0, 126]), ILLEGAL_VALUE),  # above the 125 of one read
        (bytes([4, 0, 0, 0xFF, 0xFF]), ILLEGAL_VALUE),
        (bytes([3, 0, 0]), ILLEGAL_VALUE),  # a read without its count
        (struct.pack(">BHH", 3, REGISTER_COUNT - 1, 2), ILLEGAL_ADDRESS),  # past the end
        (struct.pack(">BHH", 4, 65535, 1), ILLEGAL_ADDRESS),
    ],
)
def test_a_read_outside_the_protocol_or_the_table_gets_its_exception(
    server: AlarmServer, raw: socket.socket, pdu: bytes, exception: int
) -> None:
    raw.sendall(request(3, pdu))
    assert answer(raw) == request(3, bytes([pdu[0] | 0x80, exception]))
    assert server.status().refused == 1


def test_another_unit_gets_gateway_target_failed_and_a_broadcast_no_answer(
    server: AlarmServer, raw: socket.socket
) -> None:
    raw.sendall(request(4, bytes([3, 0, 0, 0, 1])))
    assert answer(raw) == request(4, bytes([0x83, GATEWAY_TARGET_FAILED]))
    raw.sendall(request(0, bytes([6, 0, 2, 0, 0])))  # a broadcast write of the level
    raw.sendall(request(3, bytes([3, 0, 2, 0, 1]), transaction=8))
    # the first answer is the read's: the broadcast got none, and changed nothing
    assert answer(raw) == request(3, bytes([3, 2, *struct.pack(">H", TABLE[2])]), transaction=8)
    assert server.status().refused == 2


def test_idle_clients_never_lock_the_plc_out(settings: AlarmServerSettings) -> None:
    capped = dataclasses.replace(settings, max_connections=4, idle_timeout_s=1.0)
    alarms = AlarmServer(capped, TABLE)
    idle: list[socket.socket] = []
    try:
        wait_until(lambda: alarms.status().listening, awaiting="the alarm server listening")
        idle = [socket.create_connection((HOST, capped.port), timeout=5.0) for _ in range(10)]
        wait_until(lambda: alarms.status().closed_by_cap == 6, awaiting="the cap enforced")
        plc = ModbusTcpClient(HOST, port=capped.port, timeout=2.0, retries=0)
        assert plc.connect()
        assert list(plc.read_input_registers(0, count=3, device_id=3).registers) == TABLE[:3]
        status = alarms.status()
        assert (status.connections, status.closed_by_cap) == (4, 7)  # the idlest went
        assert idle[0].recv(1) == b""  # the server closed the one idle the longest
        # a client silent for the idle timeout is disconnected
        wait_until(lambda: alarms.status().connections == 0, awaiting="idle clients closed")
        assert alarms.status().closed_idle == 4
        plc.close()
    finally:
        for connection in idle:
            connection.close()
        alarms.close()
