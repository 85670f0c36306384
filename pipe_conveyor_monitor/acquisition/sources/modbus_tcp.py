"""Bridge samples polled from a strain transmitter or PLC over Modbus TCP (pymodbus).

Read function codes only (3, read holding registers; 4, read input registers): the monitor
never writes to plant equipment. One poll reads every channel in one request and is one row,
stamped with the time the answer arrived. Polling runs on a thread of its own so that a slow
or dead server never blocks the node; :meth:`ModbusTcpSource.read` only takes the rows that
have arrived. When the server is unreachable the source is down with the reason, and it
retries with a delay that doubles up to ``max_backoff_s``; it comes back up by itself.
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
from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ModbusException

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.sources.source import SourceStatus

__all__ = ["ModbusSettings", "ModbusTcpSource", "RegisterDataType", "RegisterMap", "RegisterType"]

MAX_REGISTERS_PER_READ = 125  # the Modbus limit of one read request
INITIAL_BACKOFF_S = 0.1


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
    """Where each channel's reading is and how it scales: value = raw x scale, in ``unit``."""

    register_type: RegisterType
    addresses: tuple[int, ...]
    """First register of each channel (0-based protocol address)."""
    data_type: RegisterDataType
    scales: tuple[float, ...]
    """Per channel, ``unit`` per raw count."""
    unit: ReadingUnit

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
        """First register of the one read that covers every channel."""
        return min(self.addresses)

    @property
    def count(self) -> int:
        """Registers in that read."""
        return max(self.addresses) + self.data_type.width - self.start

    def values(self, registers: list[int]) -> npt.NDArray[np.float64]:
        """The scaled reading of each channel from the registers of one read."""
        raw = np.asarray(registers, dtype=">u2").tobytes()
        readings = [
            np.frombuffer(
                raw, dtype=self.data_type.numpy_dtype, count=1, offset=2 * (a - self.start)
            )[0]
            for a in self.addresses
        ]
        return np.asarray(readings, dtype=np.float64) * np.asarray(self.scales, dtype=np.float64)


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModbusSettings:
    """Server, device, register map, poll rate (Hz), request timeout (s), longest retry
    delay (s), and the bridge excitation (V) for readings in volts.
    """

    host: str
    port: int = 502
    unit_id: int = 1
    registers: RegisterMap
    poll_rate_hz: float = 200.0
    timeout_s: float = 0.5
    max_backoff_s: float = 5.0
    excitation: float = 5.0


class ModbusTcpSource:
    """A polling Modbus TCP client as a :class:`~.source.BridgeSource`."""

    def __init__(self, settings: ModbusSettings, clock_ns: Callable[[], int]) -> None:
        self.settings = settings
        self._clock_ns = clock_ns
        # pymodbus logs each failed attempt with a dump of recent frames at ERROR; the
        # failure is reported here once, as the source's status (and so in diagnostics)
        logging.getLogger("pymodbus.logging").setLevel(logging.CRITICAL)
        self._lock = threading.Lock()
        self._times: list[int] = []
        self._rows: list[npt.NDArray[np.float64]] = []
        self._status = SourceStatus(up=False, message=f"connecting to {self._address}")
        self._stop = threading.Event()
        self._client = ModbusTcpClient(
            settings.host, port=settings.port, timeout=settings.timeout_s, retries=0
        )
        self._thread = threading.Thread(target=self._poll, name="modbus-poll", daemon=True)
        self._thread.start()

    @property
    def _address(self) -> str:
        return f"{self.settings.host}:{self.settings.port} unit {self.settings.unit_id}"

    @property
    def channels(self) -> int:
        """Number of gauge channels."""
        return len(self.settings.registers.addresses)

    @property
    def sample_rate_hz(self) -> float:
        """The poll rate."""
        return self.settings.poll_rate_hz

    def read(self, now_ns: int) -> SampleBlock:
        """The rows polled since the previous read."""
        with self._lock:
            times, rows = self._times, self._rows
            self._times, self._rows = [], []
        if not rows:
            return SampleBlock.empty(self.channels)
        return SampleBlock(np.asarray(times, dtype=np.int64), np.vstack(rows))

    def status(self) -> SourceStatus:
        """Up while polls succeed; down with the reason while they fail."""
        with self._lock:
            return self._status

    def close(self) -> None:
        """Stop polling and close the connection."""
        self._stop.set()
        self._thread.join()
        self._client.close()

    def _set_status(self, up: bool, message: str) -> None:
        with self._lock:
            self._status = SourceStatus(up=up, message=message)

    def _poll(self) -> None:
        period = 1.0 / self.settings.poll_rate_hz
        backoff = INITIAL_BACKOFF_S
        next_poll = time.monotonic()
        while not self._stop.is_set():
            try:
                row = self._read_row()
            except (ModbusException, OSError) as error:
                self._client.close()
                self._set_status(False, f"{self._address}: {error}; retrying in {backoff:.2g} s")
                self._stop.wait(backoff)
                backoff = min(2.0 * backoff, self.settings.max_backoff_s)
                next_poll = time.monotonic()
                continue
            backoff = INITIAL_BACKOFF_S
            stamp = self._clock_ns()
            with self._lock:
                self._times.append(stamp)
                self._rows.append(row)
                self._status = SourceStatus(up=True, message=f"polling {self._address}")
            next_poll = max(next_poll + period, time.monotonic())
            self._stop.wait(next_poll - time.monotonic())

    def _read_row(self) -> npt.NDArray[np.float64]:
        registers = self.settings.registers
        if not self._client.connected and not self._client.connect():
            raise ConnectionError("connection refused or timed out")
        read = (
            self._client.read_holding_registers
            if registers.register_type is RegisterType.HOLDING
            else self._client.read_input_registers
        )
        response = read(registers.start, count=registers.count, device_id=self.settings.unit_id)
        if response.isError():
            raise ModbusException(f"exception response {response}")
        values = registers.values(list(response.registers))
        return registers.unit.to_ratio(values, self.settings.excitation)
