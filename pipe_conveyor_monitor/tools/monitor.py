"""monitor: the whole suite in one process, on a scenario (the demo) or on real inputs.

    monitor [--scenario FILE] [--output DIR] [--until-interrupted] [--params-file FILE]

On a scenario (default: config/scenarios/oversize_lumps.yaml) it runs strain_sensor on the
simulated rig, lateral_force_model, the scenario's feed and supervisor on one executor (rclpy's
EventsExecutor), records to DIR (default recordings/: MCAP files and monitor_<UTC start>.rrd),
stops once the supervisor has judged the rig's readings to the scenario's end (or at Ctrl-C with
--until-interrupted) and prints the incidents detected. A demo publishes a made-up feed: it
refuses to start (status 2) when it sees another supervisor in its ROS domain, a plant's or
another demo's.
With --params-file and no --scenario it starts the suite on the plant's inputs (the file
selects e.g. the Modbus source and the calibration), with plant_feed when the file has a
section for it (else feed/* must come from elsewhere), and runs until Ctrl-C.

It never reports a silent all-clear from a dead suite: if the spinning thread ends with an
exception, or the executor has not turned for ``STALL_S`` (a callback that never returns),
it says so on standard error, still prints what was detected until then, and exits with
status 1 (a service manager restarts it).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.acquisition.sources.scenario import Scenario, load_scenario
from pipe_conveyor_monitor.core.config_files import load_yaml
from pipe_conveyor_monitor.core.exit_status import FAILED, UNUSABLE
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.overload import Incident
from pipe_conveyor_monitor.nodes.executors import node_executor
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNode
from pipe_conveyor_monitor.nodes.process import (
    SPIN_STEP_S,
    StopSignal,
    init_context,
    share_the_interpreter,
)
from pipe_conveyor_monitor.nodes.ros_parameters import ParameterError
from pipe_conveyor_monitor.nodes.scenario_feed import ScenarioFeedNode
from pipe_conveyor_monitor.nodes.spinning import TurnWatch
from pipe_conveyor_monitor.nodes.strain_sensor import StrainSensorNode
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import StrainSensorSettings
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.nodes.topic_contract import contract_path
from pipe_conveyor_monitor.recording.loss_counter import TopicLosses
from pipe_conveyor_monitor.tools.cli import REFUSED, refuse

__all__ = ["main"]

DEFAULT_SCENARIO = contract_path().parents[1] / "config" / "scenarios" / "oversize_lumps.yaml"
WAIT_STEP_S = 0.1
STALL_S = 10.0
"""Longest the executor may go without turning before the monitor gives up on it."""
STOPPED_THERE = "detection stopped there"
DISCOVERY_S = 0.5
"""How long after joining the domain the demo looks for other supervisors before it starts
(the construction of its nodes counts). Discovery on one host takes 0.2-0.35 s or, when
Fast DDS answers only at its next announcement, up to 3 s: the demo keeps looking as it
runs."""
SIMULATED_ZERO_OFFSET = StrainSensorSettings().simulated.zero_offset


class Spinner:
    """Spins ``executor`` on a thread of its own until :meth:`stop` or the context shuts
    down; :attr:`failure` is what ended it otherwise.
    """

    def __init__(self, executor: Executor) -> None:
        self.failure: str | None = None
        self._executor = executor
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, name="spin", daemon=True)
        self.thread.start()

    def stop(self) -> None:
        """End the spinning (within one step)."""
        self._stop.set()

    def _spin(self) -> None:
        executor = self._executor
        try:
            with contextlib.suppress(ExternalShutdownException):
                while not self._stop.is_set() and executor.context.ok():
                    executor.spin_once(timeout_sec=SPIN_STEP_S)
        except Exception as error:  # reported by the main thread, which ends the monitor
            self.failure = f"{type(error).__name__}: {error}"


class SharedDomainError(Exception):
    """Other supervisors run in the demo's ROS domain."""

    def __init__(self, domain: int, supervisors: list[str]) -> None:
        super().__init__(
            f"another supervisor runs in ROS domain {domain} ({', '.join(supervisors)}): the "
            "demo would publish its scenario's feed into it. Run the demo in a domain of its "
            "own: make run ROS_DOMAIN_ID=N, or ROS_DOMAIN_ID=N monitor (0 < N <= 101, not the "
            "plant's)"
        )


def supervisors_seen(observer: Node, own: str | None = None) -> list[str]:
    """The supervisors in ``observer``'s graph (fully qualified names), but ``own``."""
    found = [
        f"{namespace.rstrip('/')}/{name}"
        for name, namespace in observer.get_node_names_and_namespaces()
        if name == "supervisor"
    ]
    if own in found:  # its own entry, once
        found.remove(own)
    return found


def look_for_supervisors(observer: Node, joined_at: float) -> None:
    """Look through ``observer``'s graph for supervisors until ``DISCOVERY_S`` after
    ``joined_at`` (monotonic s).

    Raises:
        SharedDomainError: one was seen.
    """
    time.sleep(max(0.0, joined_at + DISCOVERY_S - time.monotonic()))
    if found := supervisors_seen(observer):
        raise SharedDomainError(observer.context.get_domain_id(), found)


def build_nodes(
    context: Context,
    scenario: Scenario | None,
    scenario_path: Path | None,
    output: Path,
    supervisor_overrides: Sequence[Parameter[Any]] = (),
    *,
    plant_feed: bool = False,
    demo_joined_at: float | None = None,
    offsets_given: bool = False,
) -> tuple[SupervisorNode, list[Node]]:
    """The suite's nodes in ``context``: the supervisor, and the others (plant_feed too if
    asked). For a demo, ``demo_joined_at`` (monotonic s) is when it joined the domain: before
    its supervisor is built (the recording's start), other supervisors are looked for. On a
    scenario the simulated gauges are tared at their true zero unless ``offsets_given`` (the
    parameters file's strain_offsets: a station's, each with its forming force).

    Raises:
        ParameterError: a node's parameters cannot be used.
        SharedDomainError: a demo beside other supervisors.
    """
    # on a scenario the demo also saves what the viewer shows; on the plant's inputs the
    # parameters file says whether and where to stream (an .rrd there would grow unbounded)
    viewer = (
        []
        if scenario_path is None
        else [
            Parameter("rerun.mode", value="save"),
            Parameter("rerun.path", value=str(fresh_path(output, "monitor", ".rrd"))),
        ]
    )
    sensor_overrides: list[Parameter[Any]] = (
        []
        if scenario_path is None
        else [
            Parameter("simulated.scenario", value=_shown(scenario_path)),  # as recorded
            Parameter("state_directory", value=""),  # no kept tare of a plant for the demo
        ]
    )
    if scenario_path is not None and not offsets_given:
        # as if tared at commissioning: the simulated gauges' true zero
        sensor_overrides.append(Parameter("strain_offsets", value=[SIMULATED_ZERO_OFFSET]))
    nodes: list[Node] = [
        StrainSensorNode(context=context, parameter_overrides=sensor_overrides),
        LateralForceModelNode(context=context),
    ]
    if scenario is not None:
        nodes.append(ScenarioFeedNode(scenario, feed_period=0.1, context=context))
    if plant_feed:
        nodes.append(PlantFeedNode(context=context))
    if demo_joined_at is not None:
        look_for_supervisors(nodes[0], demo_joined_at)
    # last: its detection's clock starts when it is built, and building the others loads
    # what they need (scipy's filters take a second); none publishes before the executor spins
    supervisor = SupervisorNode(
        context=context,
        parameter_overrides=[
            Parameter("recording.directory", value=str(output)),
            *viewer,
            *supervisor_overrides,
        ],
    )
    return supervisor, nodes


def fresh_path(directory: Path, stem: str, suffix: str) -> Path:
    """``directory/<stem>_<UTC now><suffix>`` (``_2``, ``_3``... after it if taken): each run
    its own file, never one overwritten.
    """
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    path = directory / f"{stem}_{stamp}{suffix}"
    number = 1
    while path.exists():
        number += 1
        path = directory / f"{stem}_{stamp}_{number}{suffix}"
    return path


def has_section(parameters_file: Path, node: str) -> bool:
    """Whether a ROS parameters file has a section for ``node`` (in any namespace)."""
    document = load_yaml(parameters_file)
    return isinstance(document, dict) and any(
        str(key).rsplit("/", 1)[-1] == node for key in document
    )


def sets_parameter(parameters_file: Path | None, node: str, name: str) -> bool:
    """Whether a ROS parameters file sets ``name`` (top level) for ``node``."""
    if parameters_file is None:
        return False
    document = load_yaml(parameters_file)
    if not isinstance(document, dict):
        return False
    return any(
        str(key).rsplit("/", 1)[-1] == node
        and isinstance(section, dict)
        and isinstance(section.get("ros__parameters"), dict)
        and name in section["ros__parameters"]
        for key, section in document.items()
    )


def describe(incident: Incident, origin: float) -> str:
    """One line: when (s from the start), how long, and what."""
    end = "open" if incident.end is None else f"{incident.end - origin:6.2f} s"
    start = f"{incident.start - origin:6.2f} s"
    return f"  {start} .. {end}  {incident.level.name:5}  {incident.describe()}"


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it."""
    resolved = path.resolve()
    return (
        str(resolved.relative_to(Path.cwd())) if resolved.is_relative_to(Path.cwd()) else str(path)
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the suite; 0 after the scenario or a signal, 2 when it cannot start, 1 when the
    executor stopped or stalled.
    """
    share_the_interpreter()
    with StopSignal() as stop:  # from here on, SIGINT and SIGTERM stop the suite cleanly
        return _run(argv, stop)


def _arguments(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="monitor", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--scenario", type=Path, help=f"scenario file (default {DEFAULT_SCENARIO.name})"
    )
    parser.add_argument(
        "--output", type=Path, default=Path("recordings"), help="recordings directory"
    )
    parser.add_argument("--until-interrupted", action="store_true", help="run until Ctrl-C")
    parser.add_argument("--params-file", type=Path, help="ROS parameters file for every node")
    return parser.parse_args(argv)


def _run(argv: Sequence[str] | None, stop: StopSignal) -> int:
    arguments = _arguments(argv)

    real_inputs = arguments.params_file is not None and arguments.scenario is None
    scenario_path = None if real_inputs else (arguments.scenario or DEFAULT_SCENARIO)
    ros_args = (
        []
        if arguments.params_file is None
        else ["--ros-args", "--params-file", str(arguments.params_file)]
    )
    try:
        scenario = None if scenario_path is None else load_scenario(scenario_path)
        context = init_context(["monitor", *ros_args])
        joined_at = time.monotonic()
    except REFUSED as error:
        return refuse("monitor", error)
    try:
        supervisor, others = build_nodes(
            context,
            scenario,
            scenario_path,
            arguments.output,
            plant_feed=real_inputs and has_section(arguments.params_file, "plant_feed"),
            demo_joined_at=None if scenario is None else joined_at,
            offsets_given=sets_parameter(arguments.params_file, "strain_sensor", "strain_offsets"),
        )
    except (ParameterError, SharedDomainError) as error:
        where = f"{error.node}: " if isinstance(error, ParameterError) else ""
        print(f"monitor: error: {where}{error}", file=sys.stderr)
        rclpy.try_shutdown(context=context)  # destroys whatever nodes were built
        return UNUSABLE
    executor = node_executor(context)
    for node in (supervisor, *others):
        executor.add_node(node)
    origin = supervisor.get_clock().now().nanoseconds / NS_PER_S
    inputs = "the plant's inputs" if scenario_path is None else _shown(scenario_path)
    print(f"monitor: {inputs}, recording to {arguments.output}/", flush=True)
    turns = TurnWatch(supervisor)
    spinner = Spinner(executor)
    played = (
        None
        if scenario is None or arguments.until_interrupted
        else ScenarioEnd(supervisor, next(n for n in others if isinstance(n, ScenarioFeedNode)))
    )
    try:
        failure, sharing = _watch(stop, spinner, turns, played, supervisor, demo=bool(scenario))
    finally:
        # the spinning thread leaves first: shutting the executor down under it would destroy
        # the guard conditions its wait set is using
        spinner.stop()
        spinner.thread.join(timeout=10.0)
        executor.shutdown(timeout_sec=10.0)
        for node in others:
            node.destroy_node()
        incidents = supervisor.incidents
        losses = supervisor.losses()
        viewer = supervisor.viewer_path()
        supervisor.destroy_node()  # finishes the files (and names those holding an incident)
        files = supervisor.recorder_status().files
        rclpy.try_shutdown(context=context)

    _print_outcome(incidents, origin, [*files, *([viewer] if viewer is not None else [])], losses)
    if failure is not None:
        print(f"monitor: error: {failure}", file=sys.stderr)
        return FAILED
    if sharing is not None:
        print(f"monitor: error: {sharing}", file=sys.stderr)
        return UNUSABLE
    return 0


class ScenarioEnd:
    """Whether the supervisor has judged the scenario to its end: its feed has played out (its
    last step holds from then on) and detection has taken a measured force stamped at or
    after the scenario's end. A loaded
    machine delays the messages, not the verdict: the demo waits for them, up to
    ``scenario.duration + STALL_S`` from its start.
    """

    def __init__(self, supervisor: SupervisorNode, feed: ScenarioFeedNode) -> None:
        self._supervisor = supervisor
        self._feed = feed
        self.duration_s = feed.scenario.duration
        self.deadline = time.monotonic() + self.duration_s + STALL_S

    def reached(self) -> bool:
        """The scenario's end has been judged."""
        end, judged = self._feed.end_ns, self._supervisor.judged_until_ns
        return self._feed.finished and end is not None and judged is not None and judged >= end

    def shortfall(self) -> str:
        """What was judged of the scenario when the deadline passed."""
        end, judged = self._feed.end_ns, self._supervisor.judged_until_ns
        until = (
            "no measured force"
            if end is None or judged is None
            else f"the measured forces to {self.duration_s - (end - judged) / NS_PER_S:.2f} s"
        )
        return (
            f"the supervisor judged {until} of the {self.duration_s:g} s scenario within "
            f"{self.duration_s + STALL_S:g} s; {STOPPED_THERE}"
        )


def _watch(
    stop: StopSignal,
    spinner: Spinner,
    turns: TurnWatch,
    played: ScenarioEnd | None,
    supervisor: SupervisorNode,
    *,
    demo: bool,
) -> tuple[str | None, SharedDomainError | None]:
    """Until the scenario has been ``played`` (never without one), a stop request, the
    executor's failure or, for a ``demo``, another supervisor seen (discovery may take
    seconds: a demo keeps looking).
    """
    own = supervisor.get_fully_qualified_name()
    while supervisor.context.ok() and (played is None or not played.reached()):
        if stop.requested.wait(WAIT_STEP_S):
            break
        if (failure := _executor_failure(spinner, turns)) is not None:
            return failure, None
        if played is not None and time.monotonic() > played.deadline and not played.reached():
            return played.shortfall(), None
        if demo and (seen := supervisors_seen(supervisor, own)):
            return None, SharedDomainError(supervisor.context.get_domain_id(), seen)
    return None, None


def _print_outcome(
    incidents: list[Incident],
    origin: float,
    recorded: Sequence[Path],
    losses: Mapping[str, TopicLosses],
) -> None:
    print(f"incidents ({len(incidents)}), times from the start:")
    for incident in incidents:
        print(describe(incident, origin))
    print("recorded: " + (", ".join(str(f) for f in recorded) or "nothing"))
    lost = [
        f"{topic} {entry.missed} of {entry.missed + entry.taken}"
        for topic, entry in sorted(losses.items())
        if entry.missed
    ]
    print("lost before the supervisor took them: " + ("; ".join(lost) or "none"))


def _executor_failure(spinner: Spinner, turns: TurnWatch) -> str | None:
    """Why the suite no longer runs, if it does not."""
    if not spinner.thread.is_alive():
        return f"the executor stopped: {spinner.failure or 'its thread ended'}; {STOPPED_THERE}"
    stalled = turns.stalled_for()
    if stalled > STALL_S:
        return (
            f"the executor has not turned for {stalled:.1f} s (a callback that never returns); "
            + STOPPED_THERE
        )
    return None


if __name__ == "__main__":
    raise SystemExit(main())
