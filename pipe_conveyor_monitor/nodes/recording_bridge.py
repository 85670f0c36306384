"""The supervisor's subscriptions as serialized bytes, each message recorded as it arrived.

Subscribes to every contract topic in the node's namespace (and, on request, to every other
topic that appears in the graph, with a QoS matched to its publishers), registers each topic
with the recorder at its first message (definition and the publishers' offered QoS, as
rosbag2 does), writes the bytes with their receive and source times, and hands them on.
It also records ``/rosout`` (the log lines are the operator's account of an incident) and
``/parameter_events`` (every parameter change of every node, a tare's offsets among them:
the settings in force at each moment).
Times: the receive time as DDS stamped it, or, when the node runs on ``use_sim_time`` (a
replay), its ROS time, so that a recording of a replay carries the replayed times (file
names too); DDS's stamp is never earlier than the topic's message delivered before it
(``LogTimes``).
It counts, per topic, what was lost before the supervisor took it (gaps in the publishers'
sequence numbers, and DDS's message_lost events), and keeps the recorder's health: logs a
failure once when it starts and once when it ends, and reports both on ``/diagnostics``.

Each topic's messages are taken one at a time, in the order DDS delivered them (a callback
group of its own per topic: on a multi-threaded executor, topics run side by side, one
topic's messages never overtake each other), and are handed on at once: the recorder
writes on a thread of its own (:class:`~..recording.recording_queue.RecordingQueue`), so
detection never waits for the disk.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.event_handler import QoSMessageLostInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import MessageInfo

from pipe_conveyor_monitor.core.levels import HealthReport
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.nodes.executors import with_message_info
from pipe_conveyor_monitor.nodes.messages import message_class
from pipe_conveyor_monitor.nodes.qos import CONTRACT_QOS
from pipe_conveyor_monitor.nodes.topic_contract import contract_topics
from pipe_conveyor_monitor.recording.log_times import LogTimes
from pipe_conveyor_monitor.recording.loss_counter import LossCounter, TopicLosses
from pipe_conveyor_monitor.recording.mcap_file import ChannelSpec, Metadata
from pipe_conveyor_monitor.recording.mcap_recorder import (
    McapRecorder,
    RecorderStatus,
    RecordingSettings,
)
from pipe_conveyor_monitor.recording.message_definitions import (
    MessageDefinitionError,
    ros2msg_definition,
)
from pipe_conveyor_monitor.recording.qos_metadata import OfferedQos, offered_qos_profiles
from pipe_conveyor_monitor.recording.recording_queue import RecordingQueue
from pipe_conveyor_monitor.recording.recording_report import recording_report

__all__ = ["RECORDING_DEPTH", "RecordingBridge"]

RECORDING_DEPTH = 1000
"""History of the recording subscriptions: room for a burst while a callback is slow (a
reliable reader with a full history drops the oldest messages)."""
INFINITE_NS = 2147483647 * NS_PER_S
"""rmw's infinite duration; anything at or beyond it is infinite too."""
ROSOUT = "/rosout"
PARAMETER_EVENTS = "/parameter_events"
GRAPH_INFRASTRUCTURE = (ROSOUT, PARAMETER_EVENTS)

MessageHandler = Callable[[str, bytes, int], None]
"""Called with the resolved topic, the serialized message and its receive time (ns; the
node's ROS time on ``use_sim_time``), after it was recorded."""


def _policy_name(policy: Any) -> str:  # noqa: ANN401 (an rclpy QoS policy enum)
    return str(policy.name).lower()


def _duration_ns(duration: Any) -> int | None:  # noqa: ANN401 (rclpy Duration)
    """A QoS duration in ns, None for infinite. rmw reports an unset deadline, lifespan or
    lease as 0 ("default"), which for these policies means no limit: infinite too.
    """
    ns = int(duration.nanoseconds)
    return None if ns >= INFINITE_NS or ns == 0 else ns


class RecordingBridge:
    """Raw subscriptions of ``node``; each message is queued for the recorder (None: not
    recording), then goes to ``on_message``.
    """

    def __init__(
        self,
        node: Node,
        settings: RecordingSettings | None,
        on_message: MessageHandler,
        *,
        max_lost_fraction: float,
        closing_metadata: Callable[[], Metadata] = dict,
    ) -> None:
        self._node = node
        self._sim_time = bool(node.get_parameter("use_sim_time").value)
        self._recorder = (
            None
            if settings is None
            else RecordingQueue(
                McapRecorder(settings, self._now_ns, closing_metadata=closing_metadata)
            )
        )
        self._on_message = on_message
        self.max_lost_fraction = max_lost_fraction
        self._types: dict[str, str] = {}
        self._definitions: dict[str, str] = {}
        self._registered: set[str] = set()
        self._lock = threading.Lock()
        self._losses = LossCounter()
        self._log_times = LogTimes()
        self._reported_losses: dict[str, TopicLosses] = {}
        self._recording_ok = True

    def status(self) -> RecorderStatus:
        """The recorder's state (files, counts, failure)."""
        if self._recorder is None:
            return RecorderStatus(
                ok=True, message="recording disabled", path=None, files=(), written=0, not_written=0
            )
        return self._recorder.status

    def losses(self) -> dict[str, TopicLosses]:
        """Per topic: taken, missed before it was taken, and reported lost."""
        with self._lock:
            return self._losses.totals()

    def report(self) -> HealthReport:
        """The recording status; the loss window closes here."""
        losses = self.losses()
        report = recording_report(
            self.status(), losses, self._reported_losses, max_lost_fraction=self.max_lost_fraction
        )
        self._reported_losses = losses
        return report

    def _now_ns(self) -> int:
        """Wall time, or the node's ROS time on ``use_sim_time`` once it has one."""
        if self._sim_time:
            ros = self._node.get_clock().now().nanoseconds
            if ros > 0:
                return int(ros)
        return time.time_ns()

    def set_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record for every file from now on (nothing without recording)."""
        if self._recorder is not None:
            self._recorder.set_metadata(name, data)

    def close(self) -> None:
        """Finish the current file (summary, index), and log what finishing did (the
        rename, retention's deletions).
        """
        if self._recorder is not None:
            self._recorder.close()
            self._log_notices()

    def note_incident(self, open_now: bool) -> None:
        """Whether an incident is open (the files written meanwhile are kept longer)."""
        if self._recorder is not None:
            self._recorder.note_incident(open_now)

    def housekeeping(self) -> bool:
        """Log what the recorder did, and a change of its health once; True when the health
        changed. Never waits for the disk.
        """
        if self._recorder is None:
            return False
        self._log_notices()
        log = self._node.get_logger()
        status = self._recorder.status
        if status.ok == self._recording_ok:
            return False
        self._recording_ok = status.ok
        if status.ok:
            log.info(f"recording again: {status.message} ({status.not_written} not written)")
        else:
            log.error(f"recording failed, monitoring goes on: {status.message}")
        return True

    def _log_notices(self) -> None:
        assert self._recorder is not None
        for notice in self._recorder.recorder.take_notices():
            self._node.get_logger().info(notice)

    def subscribe_contract(self) -> None:
        """Every contract topic, with the contract's reliability and durability, the log and
        the parameter events.
        """
        self.subscribe(
            ROSOUT,
            "rcl_interfaces/msg/Log",
            QoSProfile(
                depth=RECORDING_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )
        self.subscribe(
            PARAMETER_EVENTS,
            "rcl_interfaces/msg/ParameterEvent",
            QoSProfile(depth=RECORDING_DEPTH, reliability=ReliabilityPolicy.RELIABLE),
        )
        for topic in contract_topics():
            profile = CONTRACT_QOS[topic.qos]
            self.subscribe(
                self._node.resolve_topic_name(topic.name),
                topic.type_name,
                QoSProfile(
                    depth=RECORDING_DEPTH,
                    reliability=profile.reliability,
                    durability=profile.durability,
                ),
            )

    def discover(self) -> None:
        """Every topic of the graph not subscribed yet (one type only), with matched QoS."""
        for topic, types in self._node.get_topic_names_and_types():
            if topic in self._types or len(types) != 1 or topic in GRAPH_INFRASTRUCTURE:
                continue
            self.subscribe(topic, types[0], self._matching_qos(topic))

    def subscribe(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        """Record ``topic`` (resolved) of ``type_name`` (``package/msg/Name``)."""
        self._types[topic] = type_name
        try:
            self._definitions[topic] = ros2msg_definition(type_name)
        except MessageDefinitionError as error:
            self._node.get_logger().warning(f"recording {topic} without its definition: {error}")
            self._definitions[topic] = ""

        def received(data: bytes, info: MessageInfo) -> None:
            self._receive(topic, data, info)

        def lost(info: QoSMessageLostInfo) -> None:
            with self._lock:
                self._losses.reported_lost(topic, int(info.total_count_change))

        self._node.create_subscription(
            message_class(type_name),
            topic,
            with_message_info(received),
            qos,
            raw=True,
            callback_group=MutuallyExclusiveCallbackGroup(),
            event_callbacks=SubscriptionEventCallbacks(message_lost=lost),
        )

    def _matching_qos(self, topic: str) -> QoSProfile:
        """What a recorder must ask for to hear every publisher of ``topic``."""
        offered = [info.qos_profile for info in self._node.get_publishers_info_by_topic(topic)]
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

    def _receive(self, topic: str, data: bytes, info: MessageInfo) -> None:
        gid = info.get("publisher_gid")
        with self._lock:
            self._losses.taken(
                topic,
                bytes(gid["data"]) if gid else b"",
                info.get("publication_sequence_number"),
            )
            if self._recorder is not None and topic not in self._registered:
                self._register(self._recorder, topic)
            if self._sim_time:  # the replayed time, taken as delivered; it goes back on a rerun
                received = self._now_ns()
            else:  # DDS's receive stamp (an rmw without one gives 0)
                stamp = int(info["received_timestamp"]) or self._now_ns()
                received = self._log_times.stamp(topic, stamp)
        if self._recorder is not None:
            self._recorder.write(topic, data, received, int(info["source_timestamp"]))
        self._on_message(topic, data, received)

    def _register(self, recorder: RecordingQueue, topic: str) -> None:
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
            for q in (info.qos_profile for info in self._node.get_publishers_info_by_topic(topic))
        ]
        recorder.add_channel(
            ChannelSpec(
                topic=topic,
                type_name=self._types[topic],
                definition=self._definitions[topic],
                offered_qos=offered_qos_profiles(offered),
            )
        )
        self._registered.add(topic)
