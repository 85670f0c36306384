"""A node's process from start to exit, as a service manager runs it.

- SIGINT and SIGTERM, at any moment from the start of :func:`run_node` on (also while the
  node is being built), ask for a clean stop: spinning ends, the node is destroyed (the
  supervisor finishes its MCAP file and the .rrd), the context shuts down, exit status 0.
  rclpy's own signal handlers are not installed: they shut the context down under a running
  node, whose timers then fail to publish. A second signal during the stop ends the process
  at once (status 128 + the signal's number), still without a traceback.
- A start-up the node cannot make (a parameters file that is missing or not YAML, ROS
  arguments rcl refuses, a parameter value the node cannot use, an argument that is
  neither ROS's nor the command's) is one line on standard error naming the program and
  the reason, exit status 2.
- ``--help`` prints the usage and the declared parameters and exits 0; no ROS starts.
- Under systemd (``Type=notify``, ``WatchdogSec=``) it says when it is ready, keeps the
  watchdog fed from the spinning loop (a hung callback starves it: systemd restarts the
  service) and when it stops (:mod:`systemd_notify`).
- Threads take turns at the interpreter every millisecond (:func:`share_the_interpreter`).
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import RCLError

from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml
from pipe_conveyor_monitor.core.exit_status import UNUSABLE, StartupError
from pipe_conveyor_monitor.core.stop_signal import StopSignal
from pipe_conveyor_monitor.nodes.executors import node_executor
from pipe_conveyor_monitor.nodes.ros_parameters import (
    NodeParameter,
    ParameterError,
    parameter_table,
)
from pipe_conveyor_monitor.nodes.systemd_notify import SystemdNotifier

__all__ = [
    "NodeCommand",
    "StopSignal",
    "check_parameters_files",
    "init_context",
    "run_command",
    "run_node",
    "share_the_interpreter",
]

SPIN_STEP_S = 0.1
CLEANUP_S = 10.0
"""Longest a node's clean-up may take once it stops spinning. rclpy can spin for good in
``Node.destroy_node`` (``destroy_when_not_in_use``; seen with the EventsExecutor on
use_sim_time once its /clock had stopped): the process then ends anyway, with its status."""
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


def check_parameters_files(arguments: Sequence[str]) -> None:
    """Every ``--params-file`` among the ROS arguments is a readable YAML mapping, read by
    the rules of :mod:`~pipe_conveyor_monitor.core.config_files` (a regular file of at most
    1 MiB, no deep nesting, aliases, repeated keys or NULs).

    Raises:
        StartupError: naming the file and, for YAML, the line and column.
    """
    for flag, path in itertools.pairwise(arguments):
        if flag != "--params-file":
            continue
        try:
            document = load_yaml(path)
        except ConfigFileError as error:
            raise StartupError(f"parameters file {error}") from None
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


@dataclasses.dataclass(frozen=True)
class NodeCommand:
    """A node's command: its name, how to build the node, its declared parameters, and what
    it does (the first paragraph of the node module's docstring).
    """

    program: str
    make_node: Callable[..., Node]
    parameters: dict[str, NodeParameter]
    summary: str

    def usage(self) -> str:
        """What ``--help`` prints."""
        return (
            f"usage: {self.program} [--help] [--ros-args [-p NAME:=VALUE] "
            "[--params-file FILE] [-r __ns:=NAMESPACE] ...]\n\n"
            f"{self.summary.strip()}\n\n"
            "parameters (SI units; -p NAME:=VALUE, or a parameters file keyed by the node):\n"
            f"{parameter_table(self.parameters)}\n"
        )


def run_command(
    command: NodeCommand, args: Sequence[str] | None = None, stop: StopSignal | None = None
) -> int:
    """A node command's life: ``--help``, or build the node, spin it until SIGINT or SIGTERM,
    clean up. ``stop``: one installed already (by the entry point, before the imports).

    Returns the exit status: 0 after ``--help`` or a requested stop, 2 when the start-up
    failed.
    """
    arguments = list(sys.argv if args is None else args)
    own = (
        arguments[1 : arguments.index("--ros-args")]
        if "--ros-args" in arguments
        else (arguments[1:])
    )
    if own in (["-h"], ["--help"]):
        print(command.usage(), end="")
        return 0
    if own:
        print(
            f"{command.program}: error: unknown argument {own[0]!r} (ROS arguments follow "
            "--ros-args; --help lists the parameters)",
            file=sys.stderr,
        )
        return UNUSABLE
    share_the_interpreter()
    if stop is not None:
        return _run(command, arguments, stop)
    with StopSignal() as installed:
        return _run(command, arguments, installed)


def run_node(
    make_node: Callable[..., Node], program: str, args: Sequence[str] | None = None
) -> int:
    """:func:`run_command` of a node without a command of its own (tests' nodes)."""
    return run_command(NodeCommand(program, make_node, {}, ""), args)


def _run(command: NodeCommand, arguments: list[str], stop: StopSignal) -> int:
    program = command.program
    if stop.requested.is_set():  # asked to stop while its modules were imported
        return 0
    try:
        context = init_context(arguments)
    except StartupError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        return UNUSABLE
    executor = node_executor(context)
    node: Node | None = None
    status = 0
    systemd = SystemdNotifier()
    try:
        node = command.make_node(context=context)
        executor.add_node(node)
        executor.spin_once(timeout_sec=0.0)
        systemd.ready()
        while not stop.requested.is_set():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
            systemd.keep_alive()
    except ParameterError as error:
        print(f"{program}: error: {error}", file=sys.stderr)
        status = UNUSABLE
    finally:
        systemd.stopping()
        deadline = _exit_after(CLEANUP_S, program, status)
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        deadline.cancel()
    return status


def _exit_after(seconds: float, program: str, status: int) -> threading.Timer:
    """A timer that ends the process with ``status`` after ``seconds``, saying why."""

    def exit_now() -> None:
        print(
            f"{program}: its clean-up did not finish within {seconds:g} s; exiting",
            file=sys.stderr,
            flush=True,
        )
        os._exit(status)

    timer = threading.Timer(seconds, exit_now)
    timer.daemon = True
    timer.start()
    return timer
