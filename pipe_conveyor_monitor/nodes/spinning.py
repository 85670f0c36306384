"""Spinning an executor until something has happened, with a deadline; and a watch on
whether an executor still turns.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.executors import Executor
from rclpy.node import Node

__all__ = ["SpinTimeoutError", "TurnWatch", "spin_until"]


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


class TurnWatch:
    """Whether the executor spinning ``node`` still turns: a timer of ``node`` on the steady
    clock (whatever ``use_sim_time`` says) notes each turn; :meth:`stalled_for` is how long
    (s, monotonic) since the last. A callback that never returns, or a spin thread that
    ended, stops the turns.
    """

    def __init__(self, node: Node, period_s: float = 0.25) -> None:
        self._last_turn = time.monotonic()
        node.create_timer(period_s, self._turned, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _turned(self) -> None:
        self._last_turn = time.monotonic()

    def stalled_for(self) -> float:
        """Seconds since the executor last ran this watch's timer."""
        return time.monotonic() - self._last_turn
