"""Spinning: a node's process from start to Ctrl-C, and an executor until something has
happened, with a deadline.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

__all__ = ["SpinTimeoutError", "run_node", "spin_until"]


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


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> None:
    """A console script's life: init, spin the node until Ctrl-C or shutdown, clean up."""
    rclpy.init(args=args)
    node: Node | None = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
