"""Launch-free rclpy harness: one context, one executor, the test's nodes, and a deadline
spin. Everything it creates is destroyed on exit, also when the test fails.
"""

from __future__ import annotations

from collections.abc import Callable
from types import TracebackType
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node

from pipe_conveyor_monitor.nodes.executors import node_executor
from pipe_conveyor_monitor.nodes.spinning import spin_until

N = TypeVar("N", bound=Node)

DEFAULT_TIMEOUT_S = 10.0


class RosHarness:
    """Context manager owning an rclpy context, its executor and the nodes added to it."""

    def __init__(self, executor: Callable[..., Executor] = node_executor) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = executor(context=self.context)
        self._nodes: list[Node] = []

    def __enter__(self) -> RosHarness:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.executor.shutdown()
        for node in self._nodes:
            node.destroy_node()
        rclpy.shutdown(context=self.context)

    def add(self, node: N) -> N:
        """Spin ``node`` with the harness's executor and destroy it at the end."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str, **kwargs: Any) -> Node:
        """A plain helper node (publishers and listeners of the test) in this context."""
        return self.add(Node(name, context=self.context, **kwargs))

    def spin_until(
        self,
        predicate: Callable[[], bool],
        *,
        awaiting: str,
        timeout_s: float = DEFAULT_TIMEOUT_S,
    ) -> None:
        """Spin until ``predicate()`` holds; fail naming ``awaiting`` after ``timeout_s``."""
        spin_until(self.executor, predicate, timeout_s=timeout_s, awaiting=awaiting)
