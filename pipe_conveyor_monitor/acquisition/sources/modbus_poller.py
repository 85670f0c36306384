"""Polling a PLC or transmitter over Modbus TCP (pymodbus), read-only.

Read function codes only (3, read holding registers; 4, read input registers): the suite
never writes to plant equipment. One poll reads every register of the map in one request and
is one row of scaled readings, stamped with the time the answer arrived. Polling runs on a
thread of its own so that a slow or dead server never blocks a node; :meth:`ModbusPoller.take`
only takes the rows that have arrived. While the server is unreachable, or answers with
anything but the registers asked for (an exception, fewer or more registers, another
function code: a failed read, never data), the poller is down with the reason and retries
with a delay that doubles up to ``max_backoff_s``; it comes back up by itself. Whatever a
poll raises is that poll's failure; should the thread end all the same, the next
:meth:`ModbusPoller.take` or :meth:`ModbusPoller.status` starts it again and says so. The
strain_sensor's Modbus source and the plant_feed node both poll with it.
"""

from __future__ import annotations

import dataclasses
import enum
import logging
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.sources.source import SourceStatus
from pipe_conveyor_monitor.core.settings import setting

__all__ = [
    "BadReplyError",
    "ModbusConnection",
    "ModbusPoller",
    "RegisterDataType",
    "RegisterMap",
    "RegisterType",
]

MAX_REGISTERS_PER_READ = 125  # the Modbus limit of one read request
INITIAL_BACKOFF_S = 0.1


class BadReplyError(ValueError):
    """A reply that is not the registers a read asked for."""


class RegisterType(enum.Enum):
    """Which register table holds the readings (and so which read function code is used)."""

    HOLDING = "holding"  # function code 3
    INPUT = "input"  # function code 4


class RegisterDataType(enum.Enum):
    """Encoding of one reading: big-endian words, big word order for 32-bit values."""

    INT16 = "int16"
    UINT16 = "uint16"
    INT32 = "int32"
    FLOAT32 = "float32"

    @property
    def width(self) -> int:
        """Registers per reading."""
        return 1 if self in (RegisterDataType.INT16, RegisterDataType.UINT16) else 2

    @property
    def numpy_dtype(self) -> str:
        """The big-endian numpy type of one reading."""
        return {"int16": ">i2", "uint16": ">u2", "int32": ">i4", "float32": ">f4"}[self.value]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RegisterMap:
    """Where each reading is and how it scales: value = raw x scale."""

    register_type: RegisterType
    addresses: tuple[int, ...]
    """First register of each reading (0-based protocol address)."""
    data_type: RegisterDataType
    scales: tuple[float, ...]
    """Per reading, its unit per raw count."""

    def __post_init__(self) -> None:
        if not self.addresses or len(self.scales) != len(self.addresses):
            raise SourceConfigError(
                f"register map needs one scale per address, got addresses {self.addresses} "
                f"and scales {self.scales}"
            )
        if min(self.addresses) < 0:
            raise SourceConfigError(f"register addresses must be >= 0, got {self.addresses}")
        if self.count > MAX_REGISTERS_PER_READ:
            raise SourceConfigError(
                f"addresses {self.addresses} span {self.count} registers; one read takes at "
                f"most {MAX_REGISTERS_PER_READ}"
            )

    @property
    def start(self) -> int:
        """First register of the one read that covers every reading."""
        return min(self.addresses)

    @property
    def count(self) -> int:
        """Registers in that read."""
        return max(self.addresses) + self.data_type.width - self.start

    def values(self, registers: list[int]) -> npt.NDArray[np.float64]:
        """The scaled reading of each reading from the registers of one read."""
        raw = np.asarray(registers, dtype=">u2").tobytes()
        readings = [
            np.frombuffer(
                raw, dtype=self.data_type.numpy_dtype, count=1, offset=2 * (a - self.start)
            )[0]
            for a in self.addresses
        ]
        return np.asarray(readings, dtype=np.float64) * np.asarray(self.scales, dtype=np.float64)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModbusConnection:
    """Server and device, request timeout (s), longest retry delay (s)."""

    host: str = setting("127.0.0.1", "address of the transmitter or PLC", read_only=True)
    port: int = setting(502, "TCP port", "1", 1, 65535, read_only=True)
    unit_id: int = setting(1, "Modbus unit (device) id", "1", 0, 255, read_only=True)
    timeout_s: float = setting(
        0.5, "request timeout", "s", 0.01, 30.0, name="timeout", read_only=True
    )
    max_backoff_s: float = setting(
        5.0,
        "longest delay between reconnection attempts",
        "s",
        0.1,
        600.0,
        name="max_backoff",
        read_only=True,
    )

    @property
    def address(self) -> str:
        """``host:port unit N``, for messages."""
        return f"{self.host}:{self.port} unit {self.unit_id}"


class ModbusPoller:
    """Polls one register map at ``poll_rate_hz`` on a thread of its own."""

    def __init__(
        self,
        connection: ModbusConnection,
        registers: RegisterMap,
        poll_rate_hz: float,
        clock_ns: Callable[[], int],
    ) -> None:
        self.connection = connection
        self.registers = registers
        self.poll_rate_hz = poll_rate_hz
        self._clock_ns = clock_ns
        # pymodbus logs each failed attempt with a dump of recent frames at ERROR; the
        # failure is reported once, as the poller's status (and so in diagnostics)
        logging.getLogger("pymodbus.logging").setLevel(logging.CRITICAL)
        self._lock = threading.Lock()
        self._times: list[int] = []
        self._rows: list[npt.NDArray[np.float64]] = []
        self._status = SourceStatus(up=False, message=f"connecting to {connection.address}")
        self._stop = threading.Event()
        from pymodbus.client import ModbusTcpClient  # noqa: PLC0415 (only where a device is polled)

        self._client = ModbusTcpClient(
            connection.host, port=connection.port, timeout=connection.timeout_s, retries=0
        )
        self.restarts = 0
        """How often the polling thread ended unexpectedly and was started again."""
        self._ended: str | None = None
        self._thread = self._start_thread()

    def _start_thread(self) -> threading.Thread:
        thread = threading.Thread(target=self._run, name="modbus-poll", daemon=True)
        thread.start()
        return thread

    def take(self) -> tuple[list[int], list[npt.NDArray[np.float64]]]:
        """The stamps (ns) and rows of scaled readings polled since the previous take."""
        self._keep_polling()
        with self._lock:
            times, rows = self._times, self._rows
            self._times, self._rows = [], []
        return times, rows

    def status(self) -> SourceStatus:
        """Up while polls succeed; down with the reason while they fail."""
        self._keep_polling()
        with self._lock:
            return self._status

    def close(self) -> None:
        """Stop polling and close the connection."""
        self._stop.set()
        self._thread.join()
        self._client.close()

    def _keep_polling(self) -> None:
        """Start the polling thread again if it ended while it should poll."""
        if self._thread.is_alive() or self._stop.is_set():
            return
        with self._lock:
            self.restarts += 1
            reason = self._ended or "it ended"
            self._status = SourceStatus(
                up=False,
                message=f"{self.connection.address}: polling stopped ({reason}); restarted "
                f"({self.restarts} so far)",
            )
        self._thread = self._start_thread()

    def _run(self) -> None:
        try:
            self._poll()
        except Exception as error:  # reported as the poller's state, then restarted
            with self._lock:
                self._ended = f"{type(error).__name__}: {error}"

    def _set_status(self, up: bool, message: str) -> None:
        with self._lock:
            self._status = SourceStatus(up=up, message=message)

    def _poll(self) -> None:
        from pymodbus.exceptions import ModbusException  # noqa: PLC0415 (as in __init__)

        period = 1.0 / self.poll_rate_hz
        backoff = INITIAL_BACKOFF_S
        next_poll = time.monotonic()
        address = self.connection.address
        while not self._stop.is_set():
            try:
                row = self._read_row()
            except Exception as error:  # any failure is this poll's: reported, retried
                self._client.close()
                known = isinstance(error, ModbusException | BadReplyError | OSError)
                reason = str(error) if known else f"{type(error).__name__}: {error}"
                self._set_status(False, f"{address}: {reason}; retrying in {backoff:.2g} s")
                self._stop.wait(backoff)
                backoff = min(2.0 * backoff, self.connection.max_backoff_s)
                next_poll = time.monotonic()
                continue
            backoff = INITIAL_BACKOFF_S
            stamp = self._clock_ns()
            with self._lock:
                self._times.append(stamp)
                self._rows.append(row)
                self._status = SourceStatus(up=True, message=f"polling {address}")
            next_poll = max(next_poll + period, time.monotonic())
            self._stop.wait(next_poll - time.monotonic())

    def _read_row(self) -> npt.NDArray[np.float64]:
        from pymodbus.exceptions import ModbusException  # noqa: PLC0415 (as in __init__)

        registers = self.registers
        if not self._client.connected and not self._client.connect():
            raise ConnectionError("connection refused or timed out")
        read = (
            self._client.read_holding_registers
            if registers.register_type is RegisterType.HOLDING
            else self._client.read_input_registers
        )
        response = read(registers.start, count=registers.count, device_id=self.connection.unit_id)
        if response.isError():
            raise ModbusException(f"exception response {response}")
        asked = 3 if registers.register_type is RegisterType.HOLDING else 4
        if response.function_code != asked:
            raise BadReplyError(
                f"reply with function code {response.function_code} to a read with {asked}"
            )
        got = list(response.registers)
        if len(got) != registers.count:
            raise BadReplyError(f"reply of {len(got)} registers to a read of {registers.count}")
        return registers.values(got)
