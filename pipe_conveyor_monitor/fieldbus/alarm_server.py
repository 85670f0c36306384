"""The alarm registers served over Modbus TCP (pymodbus) to the PLC or SCADA, read-only.

The server runs an asyncio loop on a thread of its own, so a slow client never blocks the
supervisor. Each request is screened from its frame before pymodbus decodes it
(:func:`screen_request`): read holding registers (function 3) and read input registers
(function 4) of the served unit id, 1 to 125 registers inside the table, are answered from
the latest table (:mod:`alarm_registers`); any other function code gets exception 01
(illegal function), a count outside 1-125 exception 03 (illegal data value), a range beyond
the table exception 02 (illegal data address), another unit id exception 0B (gateway target
device failed to respond: nothing behind this server answers for it), and a broadcast (unit
0) no answer at all, as the Modbus application protocol has it. Nothing is ever written;
every refusal is counted. :meth:`AlarmServer.publish` hands in a new table: a read sees one
table whole, never half of two.

It holds under abuse: at most ``max_connections`` clients at once (a new one closes the
connection idle the longest, so idle or hostile clients never lock the PLC out), a client
silent for ``idle_timeout`` is closed, and a failure to accept (no file descriptors left) is
one notice per episode, never a flood. While the address cannot be bound (in use, not this
machine's) the server is down with the OS's reason and tries again every ``retry_s``.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import enum
import logging
import os
import socket
import struct
import threading
from collections.abc import Sequence
from typing import Any

from pymodbus.constants import ExcCodes
from pymodbus.server import ModbusTcpServer
from pymodbus.server.requesthandler import ServerRequestHandler
from pymodbus.simulator import DataType, SimData, SimDevice

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.fieldbus.alarm_registers import REGISTER_COUNT, Slots
from pipe_conveyor_monitor.fieldbus.alarm_settings import (
    AlarmServerSettings,
    AlarmServerSettingsError,
)

__all__ = [
    "READ_CODES",
    "AlarmServer",
    "AlarmServerSettings",
    "AlarmServerSettingsError",
    "AlarmServerStatus",
    "Verdict",
    "screen_request",
]

READ_CODES = frozenset({3, 4})
MAX_READ = 125
BROADCAST_UNIT = 0
STOP_TIMEOUT_S = 5.0
MBAP = struct.Struct(">HHHB")  # transaction, protocol (0), length (unit id on), unit id
MAX_FRAME_LENGTH = 254  # the MBAP length of the longest Modbus PDU plus the unit id
IDLE_CHECK_S = 1.0


class Verdict(enum.Enum):
    """What the server does with one request: serve it, refuse it with an exception code,
    or not answer.
    """

    SERVE = "serve"
    ILLEGAL_FUNCTION = "exception 01"
    ILLEGAL_ADDRESS = "exception 02"
    ILLEGAL_VALUE = "exception 03"
    NO_SUCH_UNIT = "exception 0B"
    NO_ANSWER = "no answer"

    @property
    def exception_code(self) -> int:
        """The Modbus exception code of a refusal."""
        return {
            Verdict.ILLEGAL_FUNCTION: ExcCodes.ILLEGAL_FUNCTION,
            Verdict.ILLEGAL_ADDRESS: ExcCodes.ILLEGAL_ADDRESS,
            Verdict.ILLEGAL_VALUE: ExcCodes.ILLEGAL_VALUE,
            Verdict.NO_SUCH_UNIT: ExcCodes.GATEWAY_NO_RESPONSE,
        }[self]


def screen_request(
    unit_id: int, pdu: bytes, *, served_unit: int, table_size: int = REGISTER_COUNT
) -> Verdict:
    """The verdict on a request to ``unit_id`` whose PDU (function code first) is ``pdu``:
    only a well-formed read of 1 to 125 registers of the table (``table_size`` registers
    from 0), to ``served_unit``, is served.
    """
    if unit_id == BROADCAST_UNIT:
        return Verdict.NO_ANSWER
    if unit_id != served_unit:
        return Verdict.NO_SUCH_UNIT
    if not pdu or pdu[0] not in READ_CODES:
        return Verdict.ILLEGAL_FUNCTION
    return _read_verdict(pdu, table_size)


def _read_verdict(pdu: bytes, table_size: int) -> Verdict:
    """A register read's verdict: 1 to 125 registers inside the table."""
    if len(pdu) != 5:
        return Verdict.ILLEGAL_VALUE
    address, count = struct.unpack_from(">HH", pdu, 1)
    if not 1 <= count <= MAX_READ:
        return Verdict.ILLEGAL_VALUE
    if address + count > table_size:
        return Verdict.ILLEGAL_ADDRESS
    return Verdict.SERVE


@dataclasses.dataclass(frozen=True, kw_only=True)
class AlarmServerStatus:
    """Listening or not (with why not), the requests answered since the start, the clients
    connected now, those closed by the cap or for idling, and failures to accept.
    """

    listening: bool
    failure: str | None
    reads: int
    refused: int
    connections: int = 0
    closed_by_cap: int = 0
    closed_idle: int = 0
    accept_failures: int = 0


class _ScreeningHandler(ServerRequestHandler):
    """One client's connection: each complete frame is screened before pymodbus sees it."""

    def __init__(self, owner: _AlarmModbusServer) -> None:
        super().__init__(owner, owner.trace_packet, owner.trace_pdu, owner.trace_connect)
        self.alarms = owner.alarms
        self.last_activity = owner.loop.time()

    def callback_connected(self) -> None:
        super().callback_connected()
        self.last_activity = self.server.loop.time()
        self.server.connected(self)

    def callback_data(self, data: bytes, addr: tuple[Any, ...] | None = None) -> int:
        self.last_activity = self.server.loop.time()
        if len(data) < MBAP.size:
            return 0
        transaction, protocol, length, unit = (int(v) for v in MBAP.unpack_from(data))
        if protocol != 0 or not 2 <= length <= MAX_FRAME_LENGTH:
            self.alarms.count_refused()  # not Modbus TCP: nothing to answer, nothing to keep
            self.close()
            return len(data)
        end = MBAP.size - 1 + length
        if len(data) < end:
            return 0  # the rest of the frame is on its way
        pdu = data[MBAP.size : end]
        verdict = screen_request(
            unit, pdu, served_unit=self.alarms.settings.unit_id, table_size=self.alarms.size
        )
        if verdict is Verdict.SERVE:
            return int(super().callback_data(data[:end], addr))
        self.alarms.count_refused()
        if verdict is not Verdict.NO_ANSWER:
            refusal = bytes([(pdu[0] if pdu else 0) | 0x80, verdict.exception_code])
            self.send(MBAP.pack(transaction, 0, 1 + len(refusal), unit) + refusal)
        return end


class _AlarmModbusServer(ModbusTcpServer):
    """pymodbus's TCP server with every connection screened, capped and timed out."""

    def __init__(self, alarms: AlarmServer, device: SimDevice, address: tuple[str, int]) -> None:
        self.alarms = alarms
        super().__init__(device, address=address)

    def callback_new_connection(self) -> _ScreeningHandler:
        return _ScreeningHandler(self)

    def connected(self, newcomer: _ScreeningHandler) -> None:
        """A client's connection is up: beyond the cap, close the one idle the longest (a
        handler is only counted once its socket is there to close).
        """
        self.alarms.accepted()
        handlers = [h for h in self.handlers() if h.transport is not None]
        if len(handlers) > self.alarms.settings.max_connections:
            idlest = min((h for h in handlers if h is not newcomer), key=lambda h: h.last_activity)
            idlest.close()
            self.alarms.closed(by_cap=True)

    def handlers(self) -> list[_ScreeningHandler]:
        """The clients connected now."""
        return [h for h in self.active_connections.values() if isinstance(h, _ScreeningHandler)]

    def close_idle(self, idle_timeout_s: float) -> None:
        """Close every client silent for longer than ``idle_timeout_s``."""
        now = self.loop.time()
        for handler in self.handlers():
            if now - handler.last_activity > idle_timeout_s:
                handler.close()
                self.alarms.closed(by_cap=False)


class AlarmServer:
    """Serves the latest table handed to :meth:`publish` until :meth:`close`."""

    def __init__(self, settings: AlarmServerSettings, registers: Sequence[int]) -> None:
        self.settings = settings
        self.size = len(registers)
        """Registers in the table (the first one handed in sets it)."""
        # pymodbus logs refused connections and requests at ERROR, with frame dumps; what
        # matters is in the status (and so in diagnostics)
        logging.getLogger("pymodbus.logging").setLevel(logging.CRITICAL)
        self._registers = self._checked(registers)
        self._lock = threading.Lock()
        self._reads = self._refused = 0
        self._closed_by_cap = self._closed_idle = self._accept_failures = 0
        self._accepting = True
        self._listening = False
        self._failure: str | None = None
        self._server: _AlarmModbusServer | None = None
        self._task: asyncio.Task[None] | None = None
        self._notices: list[str] = []
        """Lines for the log (accepting failed, accepting again): :meth:`take_notices`."""
        self._loop = asyncio.new_event_loop()
        self._loop.set_exception_handler(self._loop_error)
        self._thread = threading.Thread(
            target=self._loop.run_forever, name="alarm-server", daemon=True
        )
        self._thread.start()
        asyncio.run_coroutine_threadsafe(self._serve(), self._loop)

    def publish(self, registers: Sequence[int]) -> None:
        """The table every read from now on answers from."""
        self._registers = self._checked(registers)

    def status(self) -> AlarmServerStatus:
        """Listening or the reason not, and the counts of requests and connections."""
        server = self._server
        with self._lock:
            return AlarmServerStatus(
                listening=self._listening,
                failure=self._failure,
                reads=self._reads,
                refused=self._refused,
                connections=len(server.handlers()) if server is not None else 0,
                closed_by_cap=self._closed_by_cap,
                closed_idle=self._closed_idle,
                accept_failures=self._accept_failures,
            )

    def report(self, slots: Slots) -> HealthReport:
        """ERROR while not listening; WARN while accepting clients fails or with gauges that
        have no slot; else OK. Values: the endpoint, the counts and each slot's gauge.
        """
        status = self.status()
        settings = self.settings
        values = {
            "address": settings.address,
            "port": str(settings.port),
            "unit_id": str(settings.unit_id),
            "reads": str(status.reads),
            "refused": str(status.refused),
            "connections": str(status.connections),
            "max_connections": str(settings.max_connections),
            "closed_by_cap": str(status.closed_by_cap),
            "closed_idle": str(status.closed_idle),
            "accept_failures": str(status.accept_failures),
        } | {f"slot_{k}": gauge for k, gauge in enumerate(slots.names)}
        if not status.listening:
            message = f"{status.failure or 'starting'}; trying again every {settings.retry_s:g} s"
            return HealthReport(level=Level.ERROR, message=message, values=values)
        serving = (
            f"serving {settings.endpoint}: {status.reads} reads, "
            f"{status.refused} refused (not reads)"
        )
        problems = []
        if not self._accepting:
            problems.append(f"accepting clients fails ({status.accept_failures} times)")
        if slots.unmapped:
            problems.append(
                f"beyond the {slots.capacity} {slots.kind} slots, not on the map: "
                + ", ".join(slots.unmapped)
            )
        if problems:
            return HealthReport(
                level=Level.WARN, message="; ".join([serving, *problems]), values=values
            )
        return HealthReport(level=Level.OK, message=serving, values=values)

    def take_notices(self) -> list[str]:
        """The lines for the log since the previous call."""
        with self._lock:
            notices, self._notices = self._notices, []
        return notices

    def close(self) -> None:
        """Stop listening, close every connection, end the thread."""
        if not self._thread.is_alive():
            return
        asyncio.run_coroutine_threadsafe(self._finish(), self._loop).result(STOP_TIMEOUT_S)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(STOP_TIMEOUT_S)
        if not self._thread.is_alive():
            self._loop.close()

    # --- called on the server's loop ------------------------------------------------------

    def count_refused(self) -> None:
        with self._lock:
            self._refused += 1

    def accepted(self) -> None:
        """A client was accepted: accepting works (again)."""
        if not self._accepting:
            with self._lock:
                self._accepting = True
                self._notices.append("alarm server: accepting clients again")

    def closed(self, *, by_cap: bool) -> None:
        with self._lock:
            if by_cap:
                self._closed_by_cap += 1
            else:
                self._closed_idle += 1

    def _loop_error(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        """An error asyncio reports on the loop (an accept out of file descriptors,
        above all): counted, and one notice per episode instead of a traceback each time.
        """
        error = context.get("exception")
        reason = (
            os.strerror(error.errno)
            if isinstance(error, OSError) and error.errno
            else (str(error or context.get("message", "unknown")))
        )
        with self._lock:
            self._accept_failures += 1
            if self._accepting:
                self._accepting = False
                self._notices.append(
                    f"alarm server: {context.get('message', 'error')}: {reason} "
                    "(counted from now on, not logged each time)"
                )

    def _checked(self, registers: Sequence[int]) -> list[int]:
        table = list(registers)
        if len(table) != self.size or not all(0 <= word <= 0xFFFF for word in table):
            raise ValueError(f"this alarm table is {self.size} words of 0..65535")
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
            simdata=[SimData(address=0, count=self.size, datatype=DataType.REGISTERS)],
            action=self._access,
        )
        address = (self.settings.address, self.settings.port)
        while True:
            server = _AlarmModbusServer(self, device, address)
            try:
                await server.serve_forever(background=True)
            except RuntimeError:
                self._set_listening(False, f"cannot listen on {self._why_not()}")
                await asyncio.sleep(self.settings.retry_s)
                continue
            self._server = server
            self._set_listening(True, None)
            try:
                while not server.serving.done():
                    await asyncio.wait([server.serving], timeout=IDLE_CHECK_S)
                    server.close_idle(self.settings.idle_timeout_s)
            finally:
                self._server = None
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
        """The hook pymodbus calls on each screened read that reaches the table: it answers
        from the latest table (only reads pass the screen; a write is refused here too).
        """
        if function_code not in READ_CODES or set_values is not None:
            self.count_refused()
            return ExcCodes.ILLEGAL_FUNCTION
        current_registers[:] = self._registers
        with self._lock:
            self._reads += 1
        return None
