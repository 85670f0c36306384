"""A real pymodbus TCP server on 127.0.0.1 for the acquisition tests, on a thread of its own.

Serves 16 registers by default (the same table for holding and input reads) and records the function
code of every request it receives, so a test can check that the client only reads. It can
be told to answer the next reads badly, as a faulty PLC or transmitter does
(:meth:`LoopbackModbusServer.answer_badly`): pymodbus itself sends the mangled replies.
"""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from types import TracebackType
from typing import Literal

from loopback import HOST
from pymodbus.pdu import ModbusPDU
from pymodbus.pdu.register_message import (
    ReadHoldingRegistersResponse,
    ReadInputRegistersResponse,
)
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

WRITE_REGISTERS = 16
Fault = Literal["short", "wrong_function"]
"""``short``: one register fewer than asked; ``wrong_function``: the reply of the other
register read (4 for 3, 3 for 4)."""


class LoopbackModbusServer:
    """Context manager: a Modbus TCP server on ``HOST:port`` until exit (or :meth:`stop`)."""

    def __init__(self, port: int, unit_id: int = 1, registers: int = 16) -> None:
        self.port = port
        self.unit_id = unit_id
        self.registers = registers
        self.request_codes: list[int] = []
        self.faulty_replies_sent = 0
        self._faults: deque[Fault] = deque()
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._server: ModbusTcpServer | None = None

    def __enter__(self) -> LoopbackModbusServer:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.stop()
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join()
        self._loop.close()

    def start(self) -> None:
        """Listen (again) on the port."""
        if not self._thread.is_alive():
            self._thread.start()
        asyncio.run_coroutine_threadsafe(self._start(), self._loop).result(timeout=5.0)

    def stop(self) -> None:
        """Close the listener and every connection; the port is free afterwards."""
        if self._server is not None:
            asyncio.run_coroutine_threadsafe(self._server.shutdown(), self._loop).result(5.0)
            self._server = None

    def set_registers(self, address: int, values: list[int]) -> None:
        """Store raw register values (0..65535) from ``address`` on."""
        if self._server is None:
            raise RuntimeError("the server is stopped")
        asyncio.run_coroutine_threadsafe(
            self._server.async_setValues(self.unit_id, WRITE_REGISTERS, address, values),
            self._loop,
        ).result(timeout=5.0)

    def answer_badly(self, *faults: Fault) -> None:
        """Answer the next reads with these faults, one read each, then properly again."""
        self._faults.extend(faults)

    async def _start(self) -> None:
        device = SimDevice(
            id=self.unit_id,
            simdata=[
                SimData(address=0, count=self.registers, values=0, datatype=DataType.REGISTERS)
            ],
        )
        self._server = ModbusTcpServer(device, address=(HOST, self.port), trace_pdu=self._trace)
        await self._server.serve_forever(background=True)

    def _trace(self, sending: bool, pdu: ModbusPDU) -> ModbusPDU:
        if not sending:
            self.request_codes.append(pdu.function_code)
            return pdu
        if not self._faults or not isinstance(pdu, ReadHoldingRegistersResponse):
            return pdu
        fault = self._faults.popleft()
        self.faulty_replies_sent += 1
        if fault == "short":
            pdu.registers = pdu.registers[:-1]
            return pdu
        other = (
            ReadHoldingRegistersResponse if pdu.function_code == 4 else ReadInputRegistersResponse
        )
        return other(registers=pdu.registers, dev_id=pdu.dev_id, transaction_id=pdu.transaction_id)
