"""Spinning an executor until something has happened, with a deadline."""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.executors import Executor

__all__ = ["SpinTimeoutError", "spin_until"]


class SpinTimeoutError(TimeoutError):
    """The awaited condition did not hold before the deadline."""


def spin_until(
    executor: Executor,
    predicate: Callable[[], bool],
    *,
    timeout_s: float,
    awaiting: str,
    step_s: float = 0.05,
) -> None:
    """Spin ``executor`` until ``predicate()`` is true.

    Raises:
        SpinTimeoutError: after ``timeout_s`` seconds of wall time, naming ``awaiting``.
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            raise SpinTimeoutError(f"timed out after {timeout_s:g} s awaiting {awaiting}")
        executor.spin_once(timeout_sec=min(step_s, remaining))
