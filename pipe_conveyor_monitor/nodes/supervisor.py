"""supervisor node: measured against predicted force, overload warnings, MCAP, rerun.

Subscribes, as serialized bytes, to every topic of the contract in its namespace (and, with
``recording.all_topics``, every other topic that appears in the graph); each message is
recorded as it arrived (:mod:`recording_bridge`). Those the detection and the viewer need are
also decoded: ``belt/lateral_force`` (measured, per gauge), ``model/lateral_force``
(predicted), ``model/fill_ratio``, ``feed/particle_size``, ``feed/mass_flow`` and
``belt/strain``. Publishes ``/diagnostics`` (overload, recording, rerun) every
``diagnostic_period`` and at once on each transition, and ``supervisor/overload``
(DiagnosticStatus, reliable, transient local) on each transition, with a log line. See
msg_schemas/topics.yaml. With ``alarm_server.enabled`` the same state is served to the PLC
or SCADA as Modbus registers, read-only (msg_schemas/alarm_registers.yaml), refreshed with
each transition and each diagnostic period (which also advances the heartbeat register).
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.core.levels import Level, rolled_up
from pipe_conveyor_monitor.core.topics import (
    BELT_SPEED,
    FILL_RATIO,
    MASS_FLOW,
    MEASURED_FORCE,
    OVERLOAD,
    PARTICLE_SIZE,
    PREDICTED_FORCE,
    PREDICTION_INTERVAL,
    STATION_NET_FORCE,
    STATION_PATTERN,
    STRAIN,
)
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.activity import Activity
from pipe_conveyor_monitor.detection.overload import (
    STATION_RULES,
    Incident,
    Judgement,
    OverloadDetector,
    Rule,
    Transition,
)
from pipe_conveyor_monitor.detection.overload_report import (
    incident_record,
    overload_report,
    transition_report,
)
from pipe_conveyor_monitor.detection.roller_band import FeedPoint
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor, station_report
from pipe_conveyor_monitor.detection.station_pattern import (
    StationGeometry,
    StationGeometryError,
    StationPattern,
    angle_difference,
)
from pipe_conveyor_monitor.detection.suite_liveness import SuiteLiveness
from pipe_conveyor_monitor.fieldbus.alarm_registers import (
    HealthBit,
    LevelHold,
    Slots,
    StationSnapshot,
    alarm_snapshot,
    encode,
)
from pipe_conveyor_monitor.fieldbus.alarm_settings import AlarmServerSettingsError
from pipe_conveyor_monitor.nodes.diagnostics import Reports
from pipe_conveyor_monitor.nodes.messages import (
    MalformedMessageError,
    decoded,
    float64_of,
    stamp_from_ns,
    stamp_ns,
    stamped_value,
)
from pipe_conveyor_monitor.nodes.process import NodeCommand, run_command
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.recorded_context import RecordedContext
from pipe_conveyor_monitor.nodes.recording_bridge import RecordingBridge
from pipe_conveyor_monitor.nodes.ros_parameters import (
    ParameterError,
)
from pipe_conveyor_monitor.nodes.suite_node import SuiteNode
from pipe_conveyor_monitor.nodes.supervisor_parameters import (
    SUPERVISOR_PARAMETERS,
    SupervisorSettings,
)
from pipe_conveyor_monitor.recording.loss_counter import TopicLosses
from pipe_conveyor_monitor.recording.mcap_recorder import RecorderStatus
from pipe_conveyor_monitor.visualisation.rerun_sink import RerunSink, SinkMode

if TYPE_CHECKING:  # imported where the alarm server runs: it loads pymodbus
    from pipe_conveyor_monitor.fieldbus.alarm_server import AlarmServer

__all__ = ["COMMAND", "SupervisorNode", "main"]

RERUN_LEVELS = {Level.OK: "INFO", Level.WARN: "WARN", Level.ERROR: "ERROR", Level.STALE: "WARN"}
DISCOVERY_PERIOD_S = 1.0


class SupervisorNode(SuiteNode[SupervisorSettings]):
    """Thin shell around :class:`OverloadDetector`, :class:`McapRecorder`, :class:`RerunSink`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("supervisor", SupervisorSettings, **kwargs)
        try:
            settings = self.settings()
            geometry = settings.station.geometry()
        except AlarmServerSettingsError as error:
            raise ParameterError(self.get_name(), f"alarm_server.address = {error}") from None
        except StationGeometryError as error:
            raise ParameterError(
                self.get_name(), f"station.gauges, station.angles: {error}"
            ) from None
        self._detector = OverloadDetector(
            settings.detection,
            self._now_s(),
            settings.screen,
            tick_period=settings.diagnostics.diagnostic_period,
        )
        self._input_fault_hold = settings.input_fault_hold
        self._rerun = RerunSink(
            settings.rerun, (settings.station.name,) * bool(settings.station.name)
        )
        self._measured: dict[str, float] = {}
        self._judged_until_ns: int | None = None
        self._predicted: float | None = None
        self._reported_viewer_failure: str | None = None
        self._heartbeat = 0
        self._alarm_slots = Slots(self._detector.screen.limits.gauges)
        self._alarm_hold = LevelHold(settings.alarm_server.hold)
        self._alarms: AlarmServer | None = None  # imported when enabled
        self._liveness_since = self._detector.started_at
        self._liveness = SuiteLiveness(
            list(settings.suite_nodes),
            settings.node_timeout,
            self._liveness_since,
        )
        self._feed_source_down = False
        self._activity = Activity()
        # detection and the viewer see one message at a time (the recorder locks itself)
        self._lock = threading.RLock()

        self._overload_pub = self.create_publisher(DiagnosticStatus, OVERLOAD.name, EVENT_QOS)
        self._pattern: StationPattern | None = None
        self._band_on = False
        self._feed: dict[str, tuple[float, float]] = {}
        """The latest fill ratio and belt speed detection took, with when (s)."""
        self._station = self._station_monitor(settings, geometry)
        # its transitions are logged as incidents, not as its statuses' changes
        self._diagnostics = self.diagnostics_reporter(self._reports, log_changes=False)
        self._decoders: dict[str, Callable[[bytes, int, float], None]] = {
            self.resolve_topic_name(name): handler
            for name, handler in (
                (MEASURED_FORCE.name, self._on_measured),
                (PREDICTED_FORCE.name, self._on_predicted),
                (PREDICTION_INTERVAL.name, self._on_interval),
                (FILL_RATIO.name, self._on_fill_ratio),
                (PARTICLE_SIZE.name, self._on_particle_size),
                (MASS_FLOW.name, self._on_mass_flow),
                (BELT_SPEED.name, self._on_belt_speed),
                (STRAIN.name, self._on_strain),
                ("/diagnostics", self._on_diagnostics),
            )
        }
        identity = self.get_fully_qualified_name()[1:].replace("/", "_")
        recording = settings.recording
        self._bridge = RecordingBridge(
            self,
            dataclasses.replace(recording.files, identity=identity) if recording.enabled else None,
            self._decode,
            max_lost_fraction=recording.max_lost_fraction,
            closing_metadata=self._incidents_metadata,
        )
        self._run_id = uuid.uuid4().hex[:16]
        """This run's id: in every overload event and the recording's ``conveyor`` record,
        so that a review tells its own events from another supervisor's."""
        RecordedContext(
            self, settings.diagnostics.hardware_id, self._bridge.set_metadata, run_id=self._run_id
        )
        self._bridge.subscribe_contract()
        if recording.all_topics:
            self.create_timer(DISCOVERY_PERIOD_S, self._bridge.discover)
        self.create_timer(recording.files.flush_period_s, self._housekeeping)
        self.create_timer(settings.diagnostics.diagnostic_period, self._tick)
        if settings.alarm_server.enabled:
            from pipe_conveyor_monitor.fieldbus.alarm_server import (  # noqa: PLC0415
                AlarmServer,
            )

            self._alarms = AlarmServer(settings.alarm_server.server, self._alarm_table())

    @property
    def incidents(self) -> list[Incident]:
        """Every incident so far, in opening order."""
        return list(self._detector.incidents)

    @property
    def judged_until_ns(self) -> int | None:
        """The latest stamp (ns) of a measured force detection has judged (None before one)."""
        return self._judged_until_ns

    def recorder_status(self) -> RecorderStatus:
        """The recorder's state (files, counts, failure)."""
        return self._bridge.status()

    def losses(self) -> dict[str, TopicLosses]:
        """Per topic: messages taken, and lost before the supervisor took them."""
        return self._bridge.losses()

    def viewer_path(self) -> Path | None:
        """The .rrd file the viewer stream is saved to (None unless ``rerun.mode`` is save)."""
        settings = self._rerun.settings
        return settings.path if settings.mode is SinkMode.SAVE else None

    def apply_parameters(self, parameters: list[Parameter[Any]]) -> None:
        """New thresholds take effect at once (their ranges are the descriptors')."""
        settings = self.settings()
        with self._lock:
            self._detector.limits = settings.detection
            self._detector.screen.limits = settings.screen
            self._input_fault_hold = settings.input_fault_hold
            self._bridge.max_lost_fraction = settings.recording.max_lost_fraction

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds / NS_PER_S

    # --- decoded inputs (times in s) ----------------------------------------------------

    def _decode(self, topic: str, data: bytes, arrival_ns: int) -> None:
        """Hand a message detection or the viewer needs to its handler, with its receipt
        time (ns) and the time it is handled (s: detection's clock, which a backlog of late
        messages must not move back); only the fields they read are decoded
        (:func:`stamped_value`, :func:`float64_of`).
        """
        handler = self._decoders.get(topic)
        if handler is None:
            return
        with self._lock:
            now = self._now_s()
            self._activity.took(now)
            try:
                handler(data, arrival_ns, now)
            except MalformedMessageError as error:  # recorded as it came, refused here
                self._handle(self._detector.malformed(topic, now, str(error)))

    def refuse_clock(self, reason: str) -> None:
        """A /clock message that is no time: counted on the inputs status."""
        with self._lock:
            self._handle(self._detector.malformed("/clock", self._now_s(), reason))

    def _on_measured(self, data: bytes, arrival_ns: int, now: float) -> None:
        stamp, gauge, force = stamped_value(data, WrenchStamped)
        judged = self._detector.measure(gauge, force, stamp / NS_PER_S, arrival_ns / NS_PER_S, now)
        if judged.used:  # the viewer and the alarms show what detection used
            self._measured[gauge] = force
            if self._station is not None:
                self._station.take(gauge, force, stamp / NS_PER_S)
            self._judged_until_ns = max(stamp, self._judged_until_ns or stamp)
            self._rerun.measured_force(gauge, stamp, force)
        self._handle(judged)

    def _on_predicted(self, data: bytes, arrival_ns: int, now: float) -> None:
        stamp, _, force = stamped_value(data, WrenchStamped)
        judged = self._detector.predict(force, now, stamp / NS_PER_S)
        if judged.used:
            self._predicted = force
            limit = self._detector.limits.absolute_limit
            self._rerun.predicted_force(stamp, force, limit)
        self._handle(judged)

    def _on_interval(self, data: bytes, arrival_ns: int, now: float) -> None:
        message = decoded(data, WrenchStamped)
        half_width = float(message.wrench.force.y)  # a measurement's: what auto takes
        self._handle(
            self._detector.prediction_interval(half_width, stamp_ns(message) / NS_PER_S, now)
        )

    def _on_fill_ratio(self, data: bytes, arrival_ns: int, now: float) -> None:
        value = float64_of(data)
        judged = self._detector.fill_ratio(value, now)
        self._handle(judged)
        if judged.used:
            self._feed["fill_ratio"] = (value, now)
            self._rerun.feed("fill_ratio", arrival_ns, value)

    def _on_belt_speed(self, data: bytes, arrival_ns: int, now: float) -> None:
        value = float64_of(data)
        if math.isfinite(value) and value > 0.0:  # the model counts what it drops
            self._feed["belt_speed"] = (value, now)

    def _on_particle_size(self, data: bytes, arrival_ns: int, now: float) -> None:
        value = float64_of(data)
        judged = self._detector.particle_size(value, now)
        self._handle(judged)
        if judged.used:
            self._rerun.feed("particle_size", arrival_ns, value)

    def _on_mass_flow(self, data: bytes, arrival_ns: int, now: float) -> None:
        value = float64_of(data)
        if math.isfinite(value):
            self._rerun.feed("mass_flow", arrival_ns, value)

    def _on_diagnostics(self, data: bytes, arrival_ns: int, now: float) -> None:
        """The suite's nodes in this namespace report here: each one heard is alive; the
        strain_sensor's gauge statuses say which readings are at full scale; plant_feed's
        says whether its PLC answers.
        """
        message = decoded(data, DiagnosticArray)
        namespace = f"{self.get_namespace().rstrip('/')}/"
        for status in message.status:
            fqn, _, part = status.name.partition(": ")
            node = fqn[len(namespace) :] if fqn.startswith(namespace) else ""
            if not node or "/" in node or node == self.get_name():
                continue
            self._liveness.heard(node, now)
            level = status.level[0] if status.level else 0
            if node == "plant_feed" and part == "feed":
                self._feed_source_down = level == Level.ERROR
            elif node == "strain_sensor" and part.startswith("gauge "):
                counts = {kv.key: kv.value for kv in status.values}
                saturated = counts.get("saturated_samples", "0") not in ("", "0")
                self._detector.mark_saturated(part[len("gauge ") :], saturated)

    def _on_strain(self, data: bytes, arrival_ns: int, now: float) -> None:
        stamp, gauge, strain = stamped_value(data, Vector3Stamped)
        if gauge in self._detector.screen.supervised() and math.isfinite(strain):
            self._rerun.strain(gauge, stamp, strain)

    # --- transitions and diagnostics ----------------------------------------------------

    def _housekeeping(self) -> None:
        """Write out the recorder's chunk; log and report a change of its health or the
        viewer's, once.
        """
        changed = self._bridge.housekeeping()
        if self._alarms is not None:
            for notice in self._alarms.take_notices():
                self.get_logger().warning(notice)
        failure = self._rerun.failure
        if failure is not None and failure != self._reported_viewer_failure:
            self.get_logger().warning(f"viewer stopped, monitoring goes on: {failure}")
            changed = True
        self._reported_viewer_failure = failure
        if changed:
            with self._lock:
                self._diagnostics.publish()

    def _station_monitor(
        self, settings: SupervisorSettings, geometry: StationGeometry | None
    ) -> StationMonitor | None:
        """The station's monitor, its publishers and its timer (None: no station)."""
        if geometry is None:
            return None
        supervised = self._detector.screen.limits.gauges
        foreign = [g for g in geometry.gauges if supervised and g not in supervised]
        try:
            if foreign:
                raise ValueError(f"station {geometry.name!r}: {', '.join(foreign)} not in gauges")
            monitor = StationMonitor(settings.station, geometry)
        except ValueError as error:
            raise ParameterError(self.get_name(), f"station: {error}") from None
        self._pattern_pub = self.create_publisher(
            DiagnosticStatus, STATION_PATTERN.name, STREAM_QOS
        )
        self._net_force_pub = self.create_publisher(
            Vector3Stamped, STATION_NET_FORCE.name, STREAM_QOS
        )
        self.create_timer(settings.station.period, self._station_tick)
        return monitor

    def _station_tick(self) -> None:
        """The station's pattern over its window: published, and judged with load on."""
        monitor = self._station
        now = self._now_s()
        if monitor is None or now <= 0.0:
            return
        with self._lock:
            reading = monitor.judge(self._detector, now, self._feed_point(now))
            pattern = self._pattern = reading.pattern
            self._band_on = reading.band is not None
            if reading.judgement is not None:
                self._handle(reading.judgement)
            name = monitor.geometry.name
            level = self._station_level(monitor)
            report = station_report(monitor, pattern, level, reading.band, reading.band_state)
        self._pattern_pub.publish(self._diagnostics.status(f"station {name}", report))
        if pattern is not None:
            offset = None
            if pattern.overlap_angle is not None:
                offset = angle_difference(pattern.overlap_angle, monitor.geometry.overlap_angle)
            self._rerun.station(
                name,
                int(now * NS_PER_S),
                overlap_offset=offset,
                imbalance=pattern.net_magnitude / pattern.mean_force
                if pattern.mean_force
                else None,
                rollers=pattern.forces,
            )
            stamp = stamp_from_ns(round(now * NS_PER_S))  # the moment the pattern is of
            net = Vector3Stamped()
            net.header.stamp, net.header.frame_id = stamp, name
            net.vector.x, net.vector.y = pattern.net_force
            self._net_force_pub.publish(net)

    def _feed_point(self, now: float) -> FeedPoint | None:
        """The feed the station's band is read at: the fill ratio and belt speed heard
        within ``stale_timeout`` (None: no fill ratio).
        """
        timeout = self._detector.limits.stale_timeout
        fresh = {k: v for k, (v, t) in self._feed.items() if now - t <= timeout}
        if "fill_ratio" not in fresh:
            return None
        return FeedPoint(fresh["fill_ratio"], fresh.get("belt_speed"))

    def _tick(self) -> None:
        now = self._now_s()
        if now <= 0.0:  # use_sim_time before the first /clock: no time yet
            return
        with self._lock:
            self._handle(self._detector.tick(now))
            if self._detector.started_at != self._liveness_since:  # the clock began or jumped
                self._liveness_since = self._detector.started_at
                self._liveness.restart(self._liveness_since)
            self._heartbeat += 1
            self._publish_alarms()

    def _incidents_metadata(self) -> dict[str, dict[str, str]]:
        """The ``incidents`` record of a finished file: each incident so far, as JSON."""
        with self._lock:
            incidents = list(self._detector.incidents)
        records = [json.dumps(incident_record(incident)) for incident in incidents]
        return {"incidents": {f"{k:04d}": record for k, record in enumerate(records)}}

    def _handle(self, judged: Judgement) -> None:
        for notice in judged.notices:
            self.get_logger().warning(notice)
        transitions = judged.transitions
        if transitions:  # the PLC's registers first: it may act on them alone
            self._publish_alarms()
        for transition in transitions:
            self._announce(transition)
        if transitions:
            self._bridge.note_incident(bool(self._detector.open_incidents()))
            self._diagnostics.publish()

    def _alarm_table(self) -> list[int]:
        """The alarm registers now, their held levels included
        (msg_schemas/alarm_registers.yaml).
        """
        snapshot = alarm_snapshot(
            heartbeat=self._heartbeat,
            level=self._detector.level(),
            open_incidents=self._detector.open_incidents(),
            incident_count=len(self._detector.incidents),
            predicted=self._predicted,
            measured=self._measured,
            slots=self._alarm_slots,
            saturated=self._detector.saturated_gauges,
            health=self._health(),
            hold_s=self._alarm_hold.hold_s,
            station=self._station_snapshot(),
        )
        return self._alarm_hold.apply(encode(snapshot), self._now_s())

    def _station_snapshot(self) -> StationSnapshot | None:
        """The station's block of the registers (None: no station)."""
        monitor = self._station
        if monitor is None:
            return None
        pattern = self._pattern
        level = self._station_level(monitor)
        if pattern is None:
            return StationSnapshot(
                judged=False,
                strongest=0,
                overlap_offset=None,
                imbalance=None,
                mean_force=None,
                net_force=None,
                level=level,
            )
        return StationSnapshot(
            judged=monitor.judged(pattern),
            strongest=pattern.strongest + 1,
            overlap_offset=pattern.overlap_offset(monitor.geometry),
            imbalance=pattern.imbalance,
            mean_force=pattern.mean_force,
            net_force=pattern.net_magnitude,
            level=level,
            band_on=self._band_on,
        )

    def _station_level(self, monitor: StationMonitor) -> Level:
        """The station rules' incidents on the station and its rollers, rolled up."""
        subjects = {monitor.geometry.name, *monitor.geometry.gauges}
        return rolled_up(
            i.level
            for i in self._detector.open_incidents()
            if i.subject in subjects and i.rule in STATION_RULES
        )

    def _health(self) -> list[HealthBit]:
        """What keeps the belt from being watched now."""
        now = self._now_s()
        rules = {incident.rule for incident in self._detector.open_incidents()}
        inputs = self._detector.screen.report(now, self._input_fault_hold)
        bits = {
            HealthBit.FEED_SOURCE_DOWN: self._feed_source_down,
            HealthBit.PREDICTION_STALE: Rule.STALE_PREDICTION in rules,
            HealthBit.MEASUREMENT_STALE: Rule.STALE_MEASUREMENT in rules,
            HealthBit.RECORDING_FAILING: not self._bridge.status().ok,
            HealthBit.INPUTS_REFUSED: inputs.level is not Level.OK,
            HealthBit.SUITE_NODE_MISSING: bool(self._liveness.missing(now)),
        }
        return [bit for bit, set_ in bits.items() if set_]

    def _publish_alarms(self) -> None:
        if self._alarms is not None:
            self._alarms.publish(self._alarm_table())

    def _announce(self, transition: Transition) -> None:
        announced = transition_report(transition)
        report = announced.report
        status = self._diagnostics.status(announced.part, report)
        status.values.append(KeyValue(key="run", value=self._run_id))
        self._overload_pub.publish(status)
        log = self.get_logger()
        if transition.cause:
            log.warning(report.message)
        elif not announced.opened:
            log.info(report.message)
        elif announced.rule_level is Level.ERROR:
            log.error(report.message)
        else:
            log.warning(report.message)
        self._rerun.warning(
            int(transition.time * NS_PER_S), report.message, RERUN_LEVELS[report.level]
        )

    def _reports(self) -> Reports:
        with self._lock:
            overload = overload_report(
                self._detector.open_incidents(),
                level=self._detector.level(),
                incident_count=len(self._detector.incidents),
                limits=self._detector.limits,
                predicted=self._predicted,
                measured=self._measured,
                tolerance=self._detector.prediction_tolerance(),
                interval=self._detector.interval_share(),
            )
            now = self._now_s()
            screened = self._detector.screen.report(now, self._input_fault_hold)
            last_input = self._activity.values(now)["last_input_s_ago"]
            inputs = dataclasses.replace(
                screened, values=screened.values | {"last_input_s_ago": last_input}
            )
            nodes = self._liveness.reports(self._now_s())
        reports = {
            "overload": overload,
            "inputs": inputs,
            "recording": self._bridge.report(),
            "rerun": self._rerun.report(),
        } | {f"node {node}": report for node, report in nodes.items()}
        if self._alarms is not None:
            reports["alarm_server"] = self._alarms.report(self._alarm_slots)
        return reports

    def destroy_node(self) -> None:
        """Stop the alarm server, finish the MCAP file (summary, index) and the rerun stream
        with the node; on a node whose construction failed, whatever was built.
        """
        bridge, viewer = getattr(self, "_bridge", None), getattr(self, "_rerun", None)
        alarms = getattr(self, "_alarms", None)
        if alarms is not None:  # first: a stopping supervisor monitors nothing
            alarms.close()
        if bridge is not None:
            bridge.close()
        if viewer is not None:
            viewer.close()
        super().destroy_node()


COMMAND = NodeCommand("supervisor", SupervisorNode, SUPERVISOR_PARAMETERS, __doc__.split("\n\n")[0])


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until SIGINT or SIGTERM (exit 0; 2 if it cannot start)."""
    raise SystemExit(run_command(COMMAND, args))


if __name__ == "__main__":
    main()
