"""A multi-threaded executor that does not starve its own workers.

rclpy 9.1's MultiThreadedExecutor hands a ready callback to its thread pool and waits again
at once; until a worker has started the task, the wait yields the same task again and
returns without blocking, so the spinning thread loops holding the GIL and the workers
barely run (ros2/rclpy#1452, fixed upstream by ros2/rclpy#1547 after 9.1.2). Measured here:
a 200 Hz publisher and a subscriber in one process delivered 16 of 600 messages in 3 s.
This executor waits, briefly, for each handed-over task to start before waiting for more.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
    TimeoutObject,
)

__all__ = ["MonitorExecutor"]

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
