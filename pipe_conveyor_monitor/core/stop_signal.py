"""SIGINT and SIGTERM as a request to stop, from a command's first line on.

Standard library only: the commands' entry points (:mod:`pipe_conveyor_monitor.commands`)
install it before anything heavy is imported (rclpy, numpy, scipy take most of a second to
load, longer on a busy machine), so a signal at any moment is a clean stop, never a
``KeyboardInterrupt`` traceback.
"""

from __future__ import annotations

import os
import signal
import threading
from types import FrameType
from typing import Any

__all__ = ["STOP_SIGNALS", "StopSignal"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignal:
    """While entered, SIGINT and SIGTERM are a request to stop; a second one ends the
    process at once (status 128 + its number). The previous handlers come back on exit.
    """

    def __init__(self) -> None:
        self.requested = threading.Event()
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignal:
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        # the command's script blocks them until now (setup.py): one that came while the
        # interpreter started is delivered here, to this handler
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested.is_set():
            os._exit(128 + signum)
        self.requested.set()
