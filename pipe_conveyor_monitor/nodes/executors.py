"""The executors the suite runs on, and a fix for each one's defect in rclpy 9.1.2.

- :class:`MonitorExecutor`: a multi-threaded executor that does not starve its own workers
  (the monitor's single process).
- :func:`node_executor`: rclpy's EventsExecutor, for a node in a process of its own: it
  waits and dispatches in C++, with far less overhead per callback than the Python
  executors. Its one defect that matters here: a subscription callback that takes the
  message info gets ``(message, info)`` as one tuple instead of two arguments;
  :func:`with_message_info` makes a callback that takes both ways.

MonitorExecutor:

rclpy 9.1's MultiThreadedExecutor hands a ready callback to its thread pool and waits again
at once; until a worker has started the task, the wait yields the same task again and
returns without blocking, so the spinning thread loops holding the GIL and the workers
barely run (ros2/rclpy#1452, fixed upstream by ros2/rclpy#1547 after 9.1.2). Measured here:
a 200 Hz publisher and a subscriber in one process delivered 16 of 600 messages in 3 s.
This executor waits, briefly, for each handed-over task to start before waiting for more.
"""

from __future__ import annotations

import contextlib
import inspect
import sys
import threading
from collections.abc import Callable
from typing import Any

from rclpy.context import Context
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
    TimeoutObject,
)
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.subscription import MessageInfo

__all__ = ["MonitorExecutor", "node_executor", "with_message_info"]

HANDOVER_TIMEOUT_S = 0.1


class MonitorExecutor(MultiThreadedExecutor):
    """MultiThreadedExecutor whose dispatch waits for a worker to take each task."""

    def _spin_once_impl(
        self,
        timeout_sec: float | TimeoutObject | None = None,
        wait_condition: Callable[[], bool] = lambda: False,
    ) -> None:
        try:
            handler, _, _ = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (
            ExternalShutdownException,
            ShutdownException,
            TimeoutException,
            ConditionReachedException,
        ):
            return
        started = threading.Event()

        def run() -> Any:  # noqa: ANN401 (the task's result)
            started.set()
            return handler()

        self._executor.submit(run)
        self._futures.append(handler)
        started.wait(HANDOVER_TIMEOUT_S)
        for future in self._futures[:]:
            if future.done():
                self._futures.remove(future)
                future.result()  # raise any exceptions


def node_executor(context: Context) -> Executor:
    """The executor of a node run as its own process: rclpy's EventsExecutor. It turns on
    :mod:`faulthandler` on ``sys.stderr``, which must then be a real file (under a test's
    captured output it is not): the process's own standard error serves.
    """
    with contextlib.redirect_stderr(sys.__stderr__):
        return EventsExecutor(context=context)


def with_message_info(handler: Callable[[Any, MessageInfo], None]) -> Callable[..., None]:
    """``handler(message, info)`` as a subscription callback that every executor here calls
    right: rclpy's own executors call it with two arguments, the EventsExecutor with one
    tuple. rclpy tells the kinds of callback apart by the signature, so the callback
    declares two parameters.
    """

    def callback(*arguments: Any) -> None:  # noqa: ANN401 (a message of any type)
        message, info = arguments[0] if len(arguments) == 1 else arguments
        handler(message, info)

    callback.__signature__ = inspect.signature(handler)  # type: ignore[attr-defined]
    return callback
