"""The Modbus TCP source against a real pymodbus server on loopback."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from loopback import HOST, free_port
from modbus_server import LoopbackModbusServer
from pymodbus.client import ModbusTcpClient
from waiting import wait_until

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.sources.modbus_poller import (
    ModbusConnection,
    RegisterDataType,
    RegisterMap,
    RegisterType,
)
from pipe_conveyor_monitor.acquisition.sources.modbus_tcp import ModbusSettings, ModbusTcpSource

pytestmark = pytest.mark.unit

READ_HOLDING, READ_INPUT = 3, 4


def register_map(data_type: RegisterDataType, addresses: tuple[int, ...]) -> RegisterMap:
    return RegisterMap(
        register_type=RegisterType.INPUT,
        addresses=addresses,
        data_type=data_type,
        scales=(1.0,) * len(addresses),
    )


@pytest.mark.parametrize(
    ("data_type", "value"),
    [
        (RegisterDataType.INT16, -1234),
        (RegisterDataType.UINT16, 54321),
        (RegisterDataType.INT32, -7654321),
        (RegisterDataType.FLOAT32, -1.25),
    ],
)
def test_registers_decode_as_pymodbus_encodes_them(
    data_type: RegisterDataType, value: float
) -> None:
    registers = ModbusTcpClient.convert_to_registers(
        value, ModbusTcpClient.DATATYPE[data_type.name]
    )
    width = len(registers)
    decoded = register_map(data_type, (0, width)).values([0] * width + registers)
    assert decoded.tolist() == [0.0, value]


def test_one_read_spans_every_channel() -> None:
    registers = register_map(RegisterDataType.INT32, (10, 4, 6))
    assert (registers.start, registers.count) == (4, 8)


def test_a_map_wider_than_one_read_is_refused() -> None:
    with pytest.raises(SourceConfigError, match="one read takes at most 125"):
        register_map(RegisterDataType.INT16, (0, 200))


def test_a_map_needs_one_scale_per_address() -> None:
    with pytest.raises(SourceConfigError, match="one scale per address"):
        RegisterMap(
            register_type=RegisterType.HOLDING,
            addresses=(0, 1),
            data_type=RegisterDataType.INT16,
            scales=(1.0,),
        )


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture
def source(port: int) -> Iterator[ModbusTcpSource]:
    registers = RegisterMap(
        register_type=RegisterType.INPUT,
        addresses=(0, 1),
        data_type=RegisterDataType.INT16,
        scales=(1.0e-3, 1.0e-3),  # transmitter counts of 1 uV/V
    )
    settings = ModbusSettings(
        connection=ModbusConnection(host=HOST, port=port, max_backoff_s=0.4),
        registers=registers,
        unit=ReadingUnit.MILLIVOLT_PER_VOLT,
        poll_rate_hz=200.0,
    )
    polling = ModbusTcpSource(settings, time.monotonic_ns)
    yield polling
    polling.close()


def rows(source: ModbusTcpSource, at_least: int) -> SampleBlock:
    blocks: list[SampleBlock] = []

    def enough() -> bool:
        blocks.append(source.read(0))
        return sum(len(b) for b in blocks) >= at_least

    wait_until(enough, awaiting=f"{at_least} polled rows")
    return SampleBlock(
        np.concatenate([b.times_ns for b in blocks]), np.vstack([b.ratio for b in blocks])
    )


def test_it_polls_scaled_readings_and_only_ever_reads(port: int, source: ModbusTcpSource) -> None:
    with LoopbackModbusServer(port) as server:
        server.set_registers(0, [1500, 65536 - 250])  # +1.5 mV/V and -0.25 mV/V
        wait_until(lambda: source.status().up, awaiting="the source up")
        source.read(0)  # drop rows polled before the values were set
        block = rows(source, at_least=20)
        np.testing.assert_allclose(block.ratio, np.tile([1.5e-3, -0.25e-3], (len(block), 1)))
        assert np.all(np.diff(block.times_ns) > 0)
        assert set(server.request_codes) == {READ_INPUT}


def test_it_reports_the_server_down_and_recovers_when_it_returns(
    port: int, source: ModbusTcpSource
) -> None:
    wait_until(lambda: "retrying" in source.status().message, awaiting="a failed connect")
    assert not source.status().up
    with LoopbackModbusServer(port) as server:
        server.set_registers(0, [100, 200])
        wait_until(lambda: source.status().up, awaiting="recovery")
        rows(source, at_least=5)
        server.stop()
        wait_until(lambda: not source.status().up, awaiting="the loss noticed")
        assert f"{HOST}:{port}" in source.status().message
        source.read(0)
        server.start()
        server.set_registers(0, [300, 400])
        wait_until(lambda: source.status().up, awaiting="recovery after the server returned")
        block = rows(source, at_least=5)
        np.testing.assert_allclose(block.ratio[-1], [0.3e-3, 0.4e-3])


def statuses_until(source: ModbusTcpSource, done: Callable[[], bool]) -> list[str]:
    """Every distinct status message the source reports until ``done()``."""
    seen: list[str] = []

    def watch() -> bool:
        message = source.status().message
        if not seen or seen[-1] != message:
            seen.append(message)
        return done()

    wait_until(watch, awaiting="the statuses to settle")
    return seen


def test_a_reply_of_the_wrong_length_or_function_is_a_failed_read_never_data(
    port: int, source: ModbusTcpSource
) -> None:
    with LoopbackModbusServer(port) as server:
        server.set_registers(0, [1500, 2500])
        wait_until(lambda: source.status().up, awaiting="the source up")
        source.read(0)
        server.answer_badly("short", "wrong_function")
        seen = statuses_until(
            source, lambda: server.faulty_replies_sent == 2 and source.status().up
        )
        block = rows(source, at_least=10)
    address = f"{HOST}:{port} unit 1"
    assert f"{address}: reply of 1 registers to a read of 2; retrying in 0.1 s" in seen
    assert f"{address}: reply with function code 3 to a read with 4; retrying in 0.2 s" in seen
    assert seen[-1] == f"polling {address}"
    np.testing.assert_allclose(block.ratio, np.tile([1.5e-3, 2.5e-3], (len(block), 1)))


def test_a_polling_thread_that_ends_is_started_again_and_says_so(port: int) -> None:
    failures = [RuntimeError("clock unavailable")]

    def clock_ns() -> int:
        if failures:
            raise failures.pop()
        return time.monotonic_ns()

    registers = RegisterMap(
        register_type=RegisterType.INPUT,
        addresses=(0,),
        data_type=RegisterDataType.INT16,
        scales=(1.0e-3,),
    )
    settings = ModbusSettings(
        connection=ModbusConnection(host=HOST, port=port, max_backoff_s=0.4),
        registers=registers,
        unit=ReadingUnit.MILLIVOLT_PER_VOLT,
    )
    with LoopbackModbusServer(port) as server:
        server.set_registers(0, [700])
        source = ModbusTcpSource(settings, clock_ns)
        try:
            seen = statuses_until(source, lambda: source.status().up)
            block = rows(source, at_least=5)
        finally:
            source.close()
    assert (
        f"{HOST}:{port} unit 1: polling stopped (RuntimeError: clock unavailable); "
        "restarted (1 so far)"
    ) in seen
    np.testing.assert_allclose(block.ratio[:, 0], 0.7e-3)
