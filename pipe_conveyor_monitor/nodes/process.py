"""A node's process from start to exit, as a service manager runs it.

- SIGINT and SIGTERM, at any moment from the start of :func:`run_node` on (also while the
  node is being built), ask for a clean stop: spinning ends, the node is destroyed (the
  supervisor finishes its MCAP file and the .rrd), the context shuts down, exit status 0.
  rclpy's own signal handlers are not installed: they shut the context down under a running
  node, whose timers then fail to publish. A second signal during the stop ends the process
  at once (status 128 + the signal's number), still without a traceback.
- A start-up the node cannot make (a parameters file that is missing or not YAML, ROS
  arguments rcl refuses, a parameter value the node cannot use) is one line on standard
  error naming the program and the reason, exit status 2.
- Threads take turns at the interpreter every millisecond (:func:`share_the_interpreter`).
"""

from __future__ import annotations

import itertools
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
import yaml
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import RCLError

from pipe_conveyor_monitor.nodes.executors import node_executor
from pipe_conveyor_monitor.nodes.ros_parameters import ParameterError

__all__ = [
    "STARTUP_FAILED",
    "StartupError",
    "StopSignal",
    "check_parameters_files",
    "init_context",
    "run_node",
    "share_the_interpreter",
]

STARTUP_FAILED = 2
SPIN_STEP_S = 0.1
"""Longest a requested stop waits for the spin to notice it."""
THREAD_SWITCH_INTERVAL_S = 0.001
"""How long a thread may keep the interpreter while another waits for it (CPython's default
is 5 ms)."""


def share_the_interpreter() -> None:
    """Let a thread that waits for the interpreter have it within 1 ms: the recorder's
    thread (and the alarm server's, the Modbus pollers') share it with the executor, and
    a message must not wait 5 ms behind them at each of its turns (the README's
    Performance section has the warning latency both ways).
    """
    sys.setswitchinterval(THREAD_SWITCH_INTERVAL_S)


class StartupError(ValueError):
    """The process cannot start from its arguments; the message says why."""


class StopSignal:
    """While entered, SIGINT and SIGTERM are a request to stop; a second one ends the
    process at once. The previous handlers come back on exit.
    """

    def __init__(self) -> None:
        self.requested = threading.Event()
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignal:
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested.is_set():
            os._exit(128 + signum)
        self.requested.set()


def check_parameters_files(arguments: Sequence[str]) -> None:
    """Every ``--params-file`` among the ROS arguments is a readable YAML mapping.

    Raises:
        StartupError: naming the file and, for YAML, the line and column.
    """
    for flag, path in itertools.pairwise(arguments):
        if flag != "--params-file":
            continue
        try:
            document = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
        except OSError as error:
            raise StartupError(f"parameters file {path}: {error.strerror}") from None
        except UnicodeDecodeError as error:
            raise StartupError(f"parameters file {path}: not UTF-8 (byte {error.start})") from None
        except yaml.YAMLError as error:
            where = getattr(error, "problem_mark", None)
            place = f"line {where.line + 1}, column {where.column + 1}: " if where else ""
            problem = getattr(error, "problem", None) or str(error)
            raise StartupError(f"parameters file {path}: {place}{problem}") from None
        if not isinstance(document, dict):
            raise StartupError(
                f"parameters file {path}: expected a mapping of node names to ros__parameters"
            )


def init_context(arguments: Sequence[str]) -> Context:
    """An rclpy context of ``arguments``, without rclpy's signal handlers.

    Raises:
        StartupError: a parameters file or an argument rcl refuses.
    """
    check_parameters_files(arguments)
    context = Context()
    try:
        rclpy.init(
            args=list(arguments), context=context, signal_handler_options=SignalHandlerOptions.NO
        )
    except RCLError as error:  # its message is a multi-line trace; the first line says it
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise StartupError(f"ROS arguments refused: {first}") from None
    return context


def run_node(
    make_node: Callable[..., Node], program: str, args: Sequence[str] | None = None
) -> int:
    """A console script's life: build the node, spin it until SIGINT or SIGTERM, clean up.

    Returns the exit status: 0 after a requested stop, 2 when the start-up failed.
    """
    share_the_interpreter()
    with StopSignal() as stop:
        return _run(make_node, program, list(sys.argv if args is None else args), stop)


def _run(
    make_node: Callable[..., Node], program: str, arguments: list[str], stop: StopSignal
) -> int:
    try:
        context = init_context(arguments)
    except StartupError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        return STARTUP_FAILED
    executor = node_executor(context)
    node: Node | None = None
    status = 0
    try:
        node = make_node(context=context)
        executor.add_node(node)
        while not stop.requested.is_set():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
    except ParameterError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        status = STARTUP_FAILED
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return status
