"""systemd's notification protocol (sd_notify), for ``Type=notify`` units with
``WatchdogSec=``: a datagram per state to the socket named by ``NOTIFY_SOCKET``.

- ``READY=1`` once the node is built and its executor turns;
- ``WATCHDOG=1`` from the spinning loop at half the period systemd asks for
  (``WATCHDOG_USEC``, for this process when ``WATCHDOG_PID`` says so), so that an executor
  stuck in a callback stops them and systemd kills and restarts the service;
- ``STOPPING=1`` when the stop begins.

Without ``NOTIFY_SOCKET`` (not under systemd) every call does nothing. An abstract socket
name (``@...``) is taken as Linux writes it, with a leading NUL.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Mapping

__all__ = ["SystemdNotifier"]

US_PER_S = 1_000_000


class SystemdNotifier:
    """Notifications to systemd, if this process runs under it."""

    def __init__(self, environ: Mapping[str, str] = os.environ) -> None:
        address = environ.get("NOTIFY_SOCKET", "")
        self._address = "\0" + address[1:] if address.startswith("@") else address
        watchdog_us = environ.get("WATCHDOG_USEC", "")
        for_us = environ.get("WATCHDOG_PID", str(os.getpid())) == str(os.getpid())
        self.watchdog_period_s = (
            int(watchdog_us) / US_PER_S / 2.0 if watchdog_us.isdigit() and for_us else None
        )
        """Half the period systemd's watchdog allows (s); None without a watchdog."""
        self._last_watchdog = float("-inf")

    @property
    def active(self) -> bool:
        """Whether a service manager listens."""
        return bool(self._address)

    def ready(self) -> None:
        """The node is built and spinning."""
        self._send("READY=1")

    def stopping(self) -> None:
        """The stop has begun."""
        self._send("STOPPING=1")

    def keep_alive(self) -> None:
        """``WATCHDOG=1`` if half the watchdog's period has passed since the last one."""
        if self.watchdog_period_s is None:
            return
        now = time.monotonic()
        if now - self._last_watchdog >= self.watchdog_period_s:
            self._last_watchdog = now
            self._send("WATCHDOG=1")

    def _send(self, state: str) -> None:
        if not self._address:
            return
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as connection:
            try:
                connection.sendto(state.encode("ascii"), self._address)
            except OSError:  # the manager went away: nothing to tell, nothing to fail
                return
