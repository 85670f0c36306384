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
import os
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from rclpy.context import Context
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    ShutdownException,
    TimeoutException,
    TimeoutObject,
)
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.subscription import MessageInfo
from rclpy.task import Future, Task

__all__ = ["MonitorExecutor", "node_executor", "with_message_info"]

HANDOVER_TIMEOUT_S = 0.1


class MonitorExecutor(Executor):
    """A multi-threaded executor whose dispatch waits for a worker to take each task.

    Built on rclpy's public executor API (``wait_for_ready_callbacks``, ``spin_once``,
    ``spin_once_until_future_complete``; callback groups are honoured there), with a thread
    pool of its own. ``spin_until_future_complete`` is its own as well: rclpy's calls a
    private hook.
    """

    def __init__(self, num_threads: int | None = None, *, context: Context | None = None) -> None:
        super().__init__(context=context)
        self._pool = ThreadPoolExecutor(num_threads or len(os.sched_getaffinity(0)))
        self._running: list[Task[None]] = []
        self._stopped = False

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._dispatch(timeout_sec, _never)

    def spin_once_until_future_complete(
        self, future: Future[Any], timeout_sec: float | TimeoutObject | None = None
    ) -> None:
        future.add_done_callback(lambda _: self.wake())
        self._dispatch(timeout_sec, future.done)

    def spin_until_future_complete(
        self, future: Future[Any], timeout_sec: float | None = None
    ) -> None:
        future.add_done_callback(lambda _: self.wake())
        end = None if timeout_sec is None or timeout_sec < 0 else time.monotonic() + timeout_sec
        left = None if end is None else TimeoutObject(end - time.monotonic())
        while self.context.ok() and not self._stopped and not future.done():
            if left is not None and end is not None:
                left.timeout = end - time.monotonic()
                if left.timeout <= 0:
                    return
            self._dispatch(left, future.done)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._stopped = True
        finished = super().shutdown(timeout_sec)
        self._pool.shutdown(wait=True)
        return finished

    def _dispatch(
        self, timeout_sec: float | TimeoutObject | None, condition: Callable[[], bool]
    ) -> None:
        try:
            task, _, _ = self.wait_for_ready_callbacks(timeout_sec=timeout_sec, condition=condition)
        except (
            ExternalShutdownException,
            ShutdownException,
            TimeoutException,
            ConditionReachedException,
        ):
            return
        started = threading.Event()

        def run() -> None:
            started.set()
            task()

        self._pool.submit(run)
        self._running.append(task)
        started.wait(HANDOVER_TIMEOUT_S)
        for running in self._running[:]:
            if running.done():
                self._running.remove(running)
                running.result()  # raise any exceptions


def _never() -> bool:
    return False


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
