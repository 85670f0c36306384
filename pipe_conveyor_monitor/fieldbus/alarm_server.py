"""The alarm registers served over Modbus TCP (pymodbus) to the PLC or SCADA, read-only.

The server runs an asyncio loop on a thread of its own, so a slow client never blocks the
supervisor. It answers read holding registers (function 3) and read input registers
(function 4) from one table (:mod:`alarm_registers`); every other request that reaches the
table, writes first of all, is answered with exception 01 (illegal function) and changes
nothing. :meth:`AlarmServer.publish` hands in a new table: a read sees one table whole, never
half of two. While the address cannot be bound (in use, not this machine's) the server is
down with the OS's reason and tries again every ``retry_s``.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import ipaddress
import logging
import os
import socket
import threading
from collections.abc import Sequence

from pymodbus.constants import ExcCodes
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from pipe_conveyor_monitor.detection.levels import HealthReport, Level
from pipe_conveyor_monitor.fieldbus.alarm_registers import GAUGE_SLOTS, REGISTER_COUNT, GaugeSlots

__all__ = [
    "READ_CODES",
    "AlarmServer",
    "AlarmServerSettings",
    "AlarmServerSettingsError",
    "AlarmServerStatus",
]

READ_CODES = frozenset({3, 4})
STOP_TIMEOUT_S = 5.0


class AlarmServerSettingsError(ValueError):
    """Settings the alarm server cannot listen with (an address that is not an IP address)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class AlarmServerSettings:
    """Where to listen: an IP address of this machine (127.0.0.1: this machine only), a TCP
    port, and the Modbus unit id that answers.
    """

    address: str = "127.0.0.1"
    port: int = 5020
    unit_id: int = 1
    retry_s: float = 5.0
    """Delay between attempts to listen while the address cannot be bound."""

    def __post_init__(self) -> None:
        try:
            ipaddress.ip_address(self.address)
        except ValueError:
            raise AlarmServerSettingsError(
                f"{self.address!r} is not an IP address (one of this machine's, e.g. 127.0.0.1)"
            ) from None

    @property
    def endpoint(self) -> str:
        """``address:port unit N``, for messages."""
        return f"{self.address}:{self.port} unit {self.unit_id}"


@dataclasses.dataclass(frozen=True, kw_only=True)
class AlarmServerStatus:
    """Listening or not (with why not), and the requests answered since the start."""

    listening: bool
    failure: str | None
    reads: int
    refused: int


class AlarmServer:
    """Serves the latest table handed to :meth:`publish` until :meth:`close`."""

    def __init__(self, settings: AlarmServerSettings, registers: Sequence[int]) -> None:
        self.settings = settings
        # pymodbus logs refused connections and requests at ERROR, with frame dumps; what
        # matters is in the status (and so in diagnostics)
        logging.getLogger("pymodbus.logging").setLevel(logging.CRITICAL)
        self._registers = self._checked(registers)
        self._lock = threading.Lock()
        self._reads = self._refused = 0
        self._listening = False
        self._failure: str | None = None
        self._task: asyncio.Task[None] | None = None
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(
            target=self._loop.run_forever, name="alarm-server", daemon=True
        )
        self._thread.start()
        asyncio.run_coroutine_threadsafe(self._serve(), self._loop)

    def publish(self, registers: Sequence[int]) -> None:
        """The table every read from now on answers from."""
        self._registers = self._checked(registers)

    def status(self) -> AlarmServerStatus:
        """Listening or the reason not, and the counts of reads and refused requests."""
        with self._lock:
            return AlarmServerStatus(
                listening=self._listening,
                failure=self._failure,
                reads=self._reads,
                refused=self._refused,
            )

    def report(self, slots: GaugeSlots) -> HealthReport:
        """ERROR while not listening; WARN with gauges that have no slot; else OK. Values:
        the endpoint, the request counts and each slot's gauge.
        """
        status = self.status()
        settings = self.settings
        values = {
            "address": settings.address,
            "port": str(settings.port),
            "unit_id": str(settings.unit_id),
            "reads": str(status.reads),
            "refused": str(status.refused),
        } | {f"slot_{k}": gauge for k, gauge in enumerate(slots.names)}
        if not status.listening:
            message = f"{status.failure or 'starting'}; trying again every {settings.retry_s:g} s"
            return HealthReport(level=Level.ERROR, message=message, values=values)
        serving = (
            f"serving {settings.endpoint}: {status.reads} reads, "
            f"{status.refused} refused (not reads)"
        )
        if slots.unmapped:
            message = (
                f"{serving}; beyond the {GAUGE_SLOTS} gauge slots, not on the map: "
                + ", ".join(slots.unmapped)
            )
            return HealthReport(level=Level.WARN, message=message, values=values)
        return HealthReport(level=Level.OK, message=serving, values=values)

    def close(self) -> None:
        """Stop listening, close every connection, end the thread."""
        if not self._thread.is_alive():
            return
        asyncio.run_coroutine_threadsafe(self._finish(), self._loop).result(STOP_TIMEOUT_S)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(STOP_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()

    @staticmethod
    def _checked(registers: Sequence[int]) -> list[int]:
        table = list(registers)
        if len(table) != REGISTER_COUNT or not all(0 <= word <= 0xFFFF for word in table):
            raise ValueError(f"an alarm table is {REGISTER_COUNT} words of 0..65535")
        return table

    async def _finish(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        await asyncio.sleep(0)  # the connections' sockets close on the loop's next round

    async def _serve(self) -> None:
        self._task = asyncio.current_task()
        device = SimDevice(
            id=self.settings.unit_id,
            simdata=[SimData(address=0, count=REGISTER_COUNT, datatype=DataType.REGISTERS)],
            action=self._access,
        )
        address = (self.settings.address, self.settings.port)
        while True:
            server = ModbusTcpServer(device, address=address)
            try:
                await server.serve_forever(background=True)
            except RuntimeError:
                self._set_listening(False, f"cannot listen on {self._why_not()}")
                await asyncio.sleep(self.settings.retry_s)
                continue
            self._set_listening(True, None)
            try:
                await server.serving
            finally:
                await server.shutdown()
                self._set_listening(False, "stopped")

    def _set_listening(self, listening: bool, failure: str | None) -> None:
        with self._lock:
            self._listening, self._failure = listening, failure

    def _why_not(self) -> str:
        """The OS's reason the address cannot be bound (pymodbus only logs it)."""
        endpoint = f"{self.settings.address}:{self.settings.port}"
        family = socket.AF_INET6 if ":" in self.settings.address else socket.AF_INET
        try:
            with socket.create_server((self.settings.address, self.settings.port), family=family):
                return f"{endpoint} (it was busy a moment ago)"
        except OSError as error:
            return f"{endpoint}: {os.strerror(error.errno) if error.errno else error}"

    async def _access(  # noqa: PLR0917 (pymodbus calls it with six positional arguments)
        self,
        function_code: int,
        start_address: int,
        address: int,
        count: int,
        current_registers: list[int],
        set_values: list[int] | list[bool] | None,
    ) -> ExcCodes | None:
        """The hook pymodbus calls on every request that reaches the table: reads get the latest
        table, anything else the exception, before pymodbus would store a value.
        """
        if function_code not in READ_CODES or set_values is not None:
            with self._lock:
                self._refused += 1
            return ExcCodes.ILLEGAL_FUNCTION
        current_registers[:] = self._registers
        with self._lock:
            self._reads += 1
        return None
