"""The executor the suite runs on, and a fix for its defect in rclpy 9.1.2.

:func:`node_executor` is rclpy's EventsExecutor, for a node in a process of its own and for
the monitor's one process alike: it waits and dispatches in C++. rclpy's Python executors
rebuild their wait set from every entity of every node at each callback: with the monitor's
five nodes that took over half of its interpreter time and the supervisor fell seconds
behind its 100 Hz forces (measured with py-spy on the feed_steps demo; the EventsExecutor
took the same run in 26 s of CPU instead of 41 and kept up).

Its defects that matter here:
- a subscription callback that takes the message info gets ``(message, info)`` as one tuple
  instead of two arguments; :func:`with_message_info` makes a callback that takes both ways;
- off the main thread its ``spin()`` and ``spin_until_future_complete()`` run no timer
  (measured: none of 100 due in 1 s); ``spin_once`` does, so the suite spins with that.
"""

from __future__ import annotations

import contextlib
import inspect
import sys
from collections.abc import Callable
from typing import Any

from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.subscription import MessageInfo

__all__ = ["node_executor", "with_message_info"]


def node_executor(context: Context) -> Executor:
    """The executor of a node's process or the monitor's: rclpy's EventsExecutor. It turns on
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
