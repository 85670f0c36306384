"""Waiting for another thread's or process's work in tests: a predicate with a deadline.

For what has no ROS entity to spin on and no event to wait for (a Modbus source's poll
thread, a subprocess's files, a viewer's listening socket) the predicate is polled every
``POLL_S``; ROS work waits through ``RosHarness.spin_until`` instead.
"""

from __future__ import annotations

import time
from collections.abc import Callable

POLL_S = 0.01


def wait_until(predicate: Callable[[], bool], *, awaiting: str, timeout_s: float = 10.0) -> None:
    """Return once ``predicate()`` holds; fail naming ``awaiting`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout_s} s awaiting {awaiting}")
        time.sleep(POLL_S)
