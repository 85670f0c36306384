"""supervisor node: measured against predicted force, overload warnings, MCAP, rerun.

Subscribes, as serialized bytes, to every topic of the contract in its namespace (and, with
``recording.all_topics``, every other topic that appears in the graph). Each message is
recorded as it arrived; those the detection and the viewer need are also decoded:
``belt/lateral_force`` (measured, per gauge), ``model/lateral_force`` (predicted),
``model/fill_ratio``, ``feed/particle_size``, ``feed/mass_flow`` and ``belt/strain``.
Publishes ``/diagnostics`` (overload, recording, rerun) every ``diagnostic_period`` and at
once on each transition, and ``supervisor/overload`` (DiagnosticStatus, reliable, transient
local) on each transition, with a log line. See msg_schemas/topics.yaml.
"""

from __future__ import annotations

import importlib
import threading
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.subscription import MessageInfo

from pipe_conveyor_monitor.detection.levels import Level
from pipe_conveyor_monitor.detection.overload import (
    Incident,
    OverloadDetector,
    Transition,
)
from pipe_conveyor_monitor.nodes.qos import CONTRACT_QOS, EVENT_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.ros_parameters import declare_node_parameters
from pipe_conveyor_monitor.nodes.spinning import run_node
from pipe_conveyor_monitor.nodes.supervisor_parameters import (
    SUPERVISOR_PARAMETERS,
    detection_limits_from,
    recording_settings_from,
    rerun_settings_from,
)
from pipe_conveyor_monitor.nodes.topic_contract import contract_topics
from pipe_conveyor_monitor.recording.mcap_recorder import (
    ChannelSpec,
    McapRecorder,
    RecorderStatus,
)
from pipe_conveyor_monitor.recording.message_definitions import (
    MessageDefinitionError,
    ros2msg_definition,
)
from pipe_conveyor_monitor.recording.qos_metadata import OfferedQos, offered_qos_profiles
from pipe_conveyor_monitor.visualisation.rerun_sink import RerunSink

__all__ = ["NS_PER_S", "SupervisorNode", "main", "message_class", "stamp_ns"]

NS_PER_S = 1_000_000_000
INFINITE_NS = 2147483647 * NS_PER_S  # rmw's infinite duration, and beyond
RECORDING_DEPTH = 1000
"""History of the recording subscriptions: room for a burst while a callback is slow (a
reliable reader with a full history drops the oldest messages)."""
RERUN_LEVELS = {Level.OK: "INFO", Level.WARN: "WARN", Level.ERROR: "ERROR", Level.STALE: "WARN"}


def stamp_ns(message: Any) -> int:  # noqa: ANN401 (any stamped message)
    """A message's header stamp in ns."""
    return int(message.header.stamp.sec) * NS_PER_S + int(message.header.stamp.nanosec)


def message_class(type_name: str) -> type[Any]:
    """The Python class of ``package/msg/Name``."""
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)  # type: ignore[no-any-return]


def _policy_name(policy: Any) -> str:  # noqa: ANN401 (an rclpy QoS policy enum)
    return str(policy.name).lower()


def _duration_ns(duration: Any) -> int | None:  # noqa: ANN401 (rclpy Duration)
    ns = int(duration.nanoseconds)
    return None if ns >= INFINITE_NS or ns == 0 else ns


class SupervisorNode(Node):
    """Thin shell around :class:`OverloadDetector`, :class:`McapRecorder`, :class:`RerunSink`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("supervisor", **kwargs)
        declare_node_parameters(self, SUPERVISOR_PARAMETERS)
        values = self._values()
        self._detector = OverloadDetector(detection_limits_from(values), self._now())
        self._conveyor_id = str(values["conveyor_id"])
        self._recorder = (
            McapRecorder(recording_settings_from(values), time.time_ns)
            if values["recording.enabled"]
            else None
        )
        self._rerun = RerunSink(rerun_settings_from(values))
        self._measured: dict[str, float] = {}
        self._predicted: float | None = None
        self._types: dict[str, str] = {}
        self._classes: dict[str, type[Any]] = {}
        self._definitions: dict[str, str] = {}
        self._registered: set[str] = set()
        self._reported_health: tuple[str | None, str | None] = (None, None)
        self._decoders: dict[str, Callable[[Any, int], None]] = {
            self._resolve("belt/lateral_force"): self._on_measured,
            self._resolve("model/lateral_force"): self._on_predicted,
            self._resolve("model/fill_ratio"): self._on_fill_ratio,
            self._resolve("feed/particle_size"): self._on_particle_size,
            self._resolve("feed/mass_flow"): self._on_mass_flow,
            self._resolve("belt/strain"): self._on_strain,
        }
        # On a multi-threaded executor every message gets a worker at once (a mutually exclusive
        # group would leave the executor spinning on ready subscriptions it may not take);
        # the recorder locks itself, the lock below guards detection and the viewer.
        self._subscriptions_group = ReentrantCallbackGroup()
        self._lock = threading.RLock()
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._overload_pub = self.create_publisher(
            DiagnosticStatus, "supervisor/overload", EVENT_QOS
        )
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", STREAM_QOS)
        for topic in contract_topics():
            profile = CONTRACT_QOS[topic.qos]
            self._subscribe(
                self._resolve(topic.name),
                topic.type_name,
                QoSProfile(
                    depth=RECORDING_DEPTH,
                    reliability=profile.reliability,
                    durability=profile.durability,
                ),
            )
        if values["recording.all_topics"]:
            self.create_timer(1.0, self._discover_topics)
        self.create_timer(float(values["recording.flush_period"]), self._housekeeping)
        self.create_timer(float(values["diagnostic_period"]), self._tick)

    @property
    def incidents(self) -> list[Incident]:
        """Every incident so far, in opening order."""
        return list(self._detector.incidents)

    def recorder_status(self) -> RecorderStatus:
        """The recorder's state (files, counts, failure)."""
        if self._recorder is None:
            return RecorderStatus(
                ok=True, message="recording disabled", path=None, files=(), written=0, not_written=0
            )
        return self._recorder.status

    # --- parameters ---------------------------------------------------------------------

    def _values(self) -> dict[str, Any]:
        return {name: self.get_parameter(name).value for name in SUPERVISOR_PARAMETERS}

    def _apply_parameters(self, parameters: list[Parameter[Any]]) -> None:
        """New thresholds take effect at once (their ranges are the descriptors')."""
        self._detector.limits = detection_limits_from(self._values())

    # --- subscriptions ------------------------------------------------------------------

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds / NS_PER_S

    def _resolve(self, name: str) -> str:
        return self.resolve_topic_name(name)

    def _subscribe(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        self._types[topic] = type_name
        try:
            self._definitions[topic] = ros2msg_definition(type_name)
        except MessageDefinitionError as error:
            self.get_logger().warning(f"recording {topic} without its definition: {error}")
            self._definitions[topic] = ""

        def callback(data: bytes, info: MessageInfo) -> None:
            self._on_message(topic, data, info)

        self._classes[topic] = message_class(type_name)
        self.create_subscription(
            self._classes[topic],
            topic,
            callback,
            qos,
            raw=True,
            callback_group=self._subscriptions_group,
        )

    def _discover_topics(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._types or len(types) != 1 or topic in ("/rosout", "/parameter_events"):
                continue
            self._subscribe(topic, types[0], self._matching_qos(topic))

    def _matching_qos(self, topic: str) -> QoSProfile:
        """What a recorder must ask for to hear every publisher of ``topic``."""
        offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
        reliable = bool(offered) and all(
            q.reliability == ReliabilityPolicy.RELIABLE for q in offered
        )
        latched = bool(offered) and all(
            q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered
        )
        return QoSProfile(
            depth=RECORDING_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

    def _on_message(self, topic: str, data: bytes, info: MessageInfo) -> None:
        if self._recorder is not None:
            with self._lock:
                if topic not in self._registered:
                    self._register(topic)
            self._recorder.write(
                topic, data, int(info["received_timestamp"]), int(info["source_timestamp"])
            )
        decode = self._decoders.get(topic)
        if decode is not None:
            message = deserialize_message(data, self._classes[topic])
            with self._lock:
                decode(message, self._clock_ns())

    def _register(self, topic: str) -> None:
        if self._recorder is None:
            return
        type_name = self._types[topic]
        offered = [
            OfferedQos(
                history=_policy_name(q.history),
                depth=int(q.depth),
                reliability=_policy_name(q.reliability),
                durability=_policy_name(q.durability),
                deadline_ns=_duration_ns(q.deadline),
                lifespan_ns=_duration_ns(q.lifespan),
                liveliness=_policy_name(q.liveliness),
                liveliness_lease_duration_ns=_duration_ns(q.liveliness_lease_duration),
            )
            for q in (info.qos_profile for info in self.get_publishers_info_by_topic(topic))
        ]
        self._recorder.add_channel(
            ChannelSpec(
                topic=topic,
                type_name=type_name,
                definition=self._definitions[topic],
                offered_qos=offered_qos_profiles(offered),
            )
        )
        self._registered.add(topic)

    def _clock_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    # --- decoded inputs -----------------------------------------------------------------

    def _on_measured(self, message: Any, arrival_ns: int) -> None:  # noqa: ANN401
        gauge, force, stamp = message.header.frame_id, message.wrench.force.x, stamp_ns(message)
        self._measured[gauge] = force
        self._rerun.measured_force(gauge, stamp, force)
        self._handle(self._detector.measure(gauge, force, stamp / NS_PER_S, arrival_ns / NS_PER_S))

    def _on_predicted(self, message: Any, arrival_ns: int) -> None:  # noqa: ANN401
        self._predicted = message.wrench.force.x
        self._rerun.predicted_force(
            stamp_ns(message), message.wrench.force.x, self._detector.limits.absolute_limit
        )
        self._handle(self._detector.predict(message.wrench.force.x, arrival_ns / NS_PER_S))

    def _on_fill_ratio(self, message: Any, arrival_ns: int) -> None:  # noqa: ANN401
        self._rerun.scalar("/conveyor/feed/fill_ratio", arrival_ns, message.data)
        self._handle(self._detector.fill_ratio(message.data, arrival_ns / NS_PER_S))

    def _on_particle_size(self, message: Any, arrival_ns: int) -> None:  # noqa: ANN401
        self._rerun.scalar("/conveyor/feed/particle_size", arrival_ns, message.data)
        self._handle(self._detector.particle_size(message.data, arrival_ns / NS_PER_S))

    def _on_mass_flow(self, message: Any, arrival_ns: int) -> None:  # noqa: ANN401
        self._rerun.scalar("/conveyor/feed/mass_flow", arrival_ns, message.data)

    def _on_strain(self, message: Any, arrival_ns: int) -> None:  # noqa: ANN401
        gauge = message.header.frame_id
        self._rerun.scalar(f"/conveyor/strain/{gauge}", stamp_ns(message), message.vector.x)

    # --- transitions and diagnostics ----------------------------------------------------

    def _housekeeping(self) -> None:
        """Write out the recorder's chunk; log and report a change of its health or the
        viewer's.
        """
        if self._recorder is not None:
            self._recorder.flush()
        recording = self.recorder_status()
        health = (None if recording.ok else recording.message, self._rerun.failure)
        if health == self._reported_health:
            return
        (recording_was, viewer_was), self._reported_health = self._reported_health, health
        log = self.get_logger()
        if health[0] != recording_was:
            if health[0] is None:
                log.info(f"recording again: {recording.message}")
            else:
                log.error(f"recording failed, monitoring goes on: {health[0]}")
        if health[1] is not None and health[1] != viewer_was:
            log.warning(f"viewer stopped, monitoring goes on: {health[1]}")
        with self._lock:
            self._publish_diagnostics()

    def _tick(self) -> None:
        with self._lock:
            self._handle(self._detector.tick(self._now()))
            self._publish_diagnostics()

    def _handle(self, transitions: list[Transition]) -> None:
        for transition in transitions:
            self._announce(transition)
        if transitions:
            self._publish_diagnostics()

    def _announce(self, transition: Transition) -> None:
        incident = transition.incident
        level = incident.level if transition.opened else Level.OK
        state = "opened" if transition.opened else "cleared"
        if transition.opened:
            text = f"opened: {incident.describe()}"
        else:
            lasted = (incident.end or transition.time) - incident.start
            text = f"cleared after {lasted:.2f} s (peak: {incident.describe()})"
        values = {
            "rule": incident.rule.value,
            "subject": incident.subject,
            "state": state,
            "time_s": f"{transition.time:.3f}",
            "start_s": f"{incident.start:.3f}",
            "end_s": "" if incident.end is None else f"{incident.end:.3f}",
            "peak": f"{incident.peak:.6g}",
            "limit": f"{incident.limit:.6g}",
            "measured_force_n": "" if incident.measured is None else f"{incident.measured:.6g}",
            "predicted_force_n": "" if incident.predicted is None else f"{incident.predicted:.6g}",
        }
        if incident.measured is not None and incident.predicted:
            values["ratio"] = f"{incident.measured / incident.predicted:.4g}"
        subject = f"{incident.rule.value} on {incident.subject}"
        self._overload_pub.publish(self._status(subject, level, text, values))
        log = self.get_logger()
        if not transition.opened:
            log.info(text)
        elif incident.level is Level.ERROR:
            log.error(text)
        else:
            log.warning(text)
        self._rerun.warning(int(transition.time * NS_PER_S), text, RERUN_LEVELS[level])

    def _publish_diagnostics(self) -> None:
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [self._overload_status(), self._recording_status(), self._rerun_status()]
        self._diagnostics_pub.publish(array)

    def _status(
        self, part: str, level: Level, message: str, values: dict[str, str]
    ) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([int(level)]),
            name=f"{self.get_fully_qualified_name()}: {part}",
            message=message,
            hardware_id=self._conveyor_id,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )

    def _overload_status(self) -> DiagnosticStatus:
        open_incidents = self._detector.open_incidents()
        limits = self._detector.limits
        values = {
            "open_incidents": str(len(open_incidents)),
            "incidents": str(len(self._detector.incidents)),
            "predicted_force_n": "none" if self._predicted is None else f"{self._predicted:.6g}",
            "absolute_limit_n": f"{limits.absolute_limit:g}",
            "prediction_tolerance": f"{limits.prediction_tolerance:g}",
        } | {f"measured_force_n.{g}": f"{f:.6g}" for g, f in self._measured.items()}
        message = "; ".join(i.describe() for i in open_incidents) or "no overload"
        return self._status("overload", self._detector.level(), message, values)

    def _recording_status(self) -> DiagnosticStatus:
        status = self.recorder_status()
        values = {
            "file": "" if status.path is None else str(status.path),
            "files": str(len(status.files)),
            "written": str(status.written),
            "not_written": str(status.not_written),
        }
        return self._status(
            "recording", Level.OK if status.ok else Level.ERROR, status.message, values
        )

    def _rerun_status(self) -> DiagnosticStatus:
        settings = self._rerun.settings
        values = {"mode": settings.mode.value, "failure": self._rerun.failure or ""}
        if self._rerun.failure is not None:
            return self._status("rerun", Level.WARN, self._rerun.failure, values)
        return self._status("rerun", Level.OK, f"rerun {settings.mode.value}", values)

    def destroy_node(self) -> None:
        """Finish the MCAP file (summary, index) and the rerun stream with the node."""
        if self._recorder is not None:
            self._recorder.close()
        self._rerun.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until Ctrl-C or SIGTERM."""
    run_node(SupervisorNode, args)


if __name__ == "__main__":
    main()
