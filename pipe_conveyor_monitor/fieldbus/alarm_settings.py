"""Where and how the alarm server listens (no pymodbus here: a supervisor without the alarm
server never loads it).
"""

from __future__ import annotations

import dataclasses
import ipaddress

__all__ = ["AlarmServerSettings", "AlarmServerSettingsError"]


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
    max_connections: int = 16
    """Clients at once; one more closes the connection idle the longest."""
    idle_timeout_s: float = 30.0
    """A client that sends nothing for this long is closed."""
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
