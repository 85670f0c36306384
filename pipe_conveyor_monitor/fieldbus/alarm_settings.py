"""Where and how the alarm server listens (no pymodbus here: a supervisor without the alarm
server never loads it).
"""

from __future__ import annotations

import dataclasses
import ipaddress

from pipe_conveyor_monitor.core.settings import group, setting

__all__ = ["AlarmParameters", "AlarmServerSettings", "AlarmServerSettingsError"]


class AlarmServerSettingsError(ValueError):
    """Settings the alarm server cannot listen with (an address that is not an IP address)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class AlarmServerSettings:
    """Where to listen: an IP address of this machine (127.0.0.1: this machine only), a TCP
    port, and the Modbus unit id that answers.
    """

    address: str = setting(
        "127.0.0.1",
        "IP address to listen on (127.0.0.1: this machine only; the plant network "
        "interface's address lets the PLC in)",
        read_only=True,
    )
    port: int = setting(
        5020, "TCP port (502, the Modbus port, needs privileges)", "1", 1, 65535, read_only=True
    )
    unit_id: int = setting(
        1,
        "Modbus unit (device) id that answers (others get exception 0B, broadcasts to 0 no answer)",
        "1",
        1,
        255,
        read_only=True,
    )
    max_connections: int = setting(
        16,
        "clients at once; one more closes the connection idle the longest",
        "1",
        1,
        256,
        read_only=True,
    )
    idle_timeout_s: float = setting(
        30.0,
        "a client that sends nothing for this long is disconnected",
        "s",
        1.0,
        86400.0,
        name="idle_timeout",
        read_only=True,
    )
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
class AlarmParameters:
    """Whether to serve the alarm registers, where, and how long a held level lasts (s)."""

    enabled: bool = setting(
        False, "serve the alarm registers to a PLC or SCADA over Modbus TCP", read_only=True
    )
    server: AlarmServerSettings = group(AlarmServerSettings)
    hold: float = setting(
        5.0,
        "how long each held level register keeps the most severe level it saw (at least "
        "twice the PLC's poll; 0: held = live)",
        "s",
        0.0,
        60.0,
        read_only=True,
    )
