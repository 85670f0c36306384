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
    """Spin ``executor`` until ``predicate()`` is true, asking it every ``step_s`` seconds
    and running callbacks in between: a predicate that costs (a scan of what arrived, a
    Modbus read) is not asked after every callback, which would starve them on a slow
    machine.

    Raises:
        SpinTimeoutError: after ``timeout_s`` seconds of wall time, naming ``awaiting``.
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        now = time.monotonic()
        if now >= deadline:
            raise SpinTimeoutError(f"timed out after {timeout_s:g} s awaiting {awaiting}")
        ask_again = min(now + step_s, deadline)
        while time.monotonic() < ask_again:
            # always the same timeout: rclpy's executors keep the ready callbacks of one
            # wait across spin_once calls only while its arguments stay the same; new ones
            # wait afresh, and the first ready entity would starve the others
            executor.spin_once(timeout_sec=step_s)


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
