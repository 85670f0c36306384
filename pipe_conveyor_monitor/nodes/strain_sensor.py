"""strain_sensor node: bridge samples to filtered strain and measured lateral force.

Takes samples from the source chosen by the ``source`` parameter (simulated rig, Modbus TCP,
TDMS replay) every ``read_period``, runs them through the signal chain and publishes, per
gauge and per decimated sample, ``belt/strain`` (geometry_msgs/Vector3Stamped, vector.x
strain) and ``belt/lateral_force`` (geometry_msgs/WrenchStamped, force.x in N), stamped with
the sample's acquisition time and framed by the gauge, with sensor-data QoS. Samples that
were not finite are not published. Offers ``~/tare`` (std_srvs/Trigger), keeps the tare in
``state_directory`` and loads it at start, and reports each gauge on ``/diagnostics`` (WARN
while its zero is in doubt: never tared, or a tare that could not be kept). The simulated
rig follows the feed on ``feed/particle_size``, ``feed/mass_flow`` and ``belt/speed``.
See msg_schemas/topics.yaml.
"""

from __future__ import annotations

import datetime
import math
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rclpy.time import Time
from std_srvs.srv import Trigger

from pipe_conveyor_monitor.acquisition.errors import AcquisitionError, TareRefusedError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.recent_rows import RecentRows
from pipe_conveyor_monitor.acquisition.signal_chain import ChainOutput, ChainSettings, SignalChain
from pipe_conveyor_monitor.acquisition.sources.simulated_rig import SimulatedRig
from pipe_conveyor_monitor.acquisition.sources.source import BridgeSource, SourceStatus
from pipe_conveyor_monitor.acquisition.tare_store import KeptTare, tare_path, tare_record
from pipe_conveyor_monitor.core.feed import FeedQuantity
from pipe_conveyor_monitor.core.levels import HealthReport
from pipe_conveyor_monitor.core.topics import MEASURED_FORCE, STRAIN
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.activity import Activity
from pipe_conveyor_monitor.detection.feed_health import FeedTracker
from pipe_conveyor_monitor.detection.gauge_health import (
    CounterWindow,
    GaugeWindow,
    SourceState,
    assess_gauge,
)
from pipe_conveyor_monitor.nodes.bridge_sources import open_source, simulated_feed_bounds
from pipe_conveyor_monitor.nodes.diagnostics import Reports
from pipe_conveyor_monitor.nodes.feed_inputs import subscribe_feed
from pipe_conveyor_monitor.nodes.messages import stamp_from_ns
from pipe_conveyor_monitor.nodes.process import NodeCommand, run_command
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import (
    STRAIN_SENSOR_PARAMETERS,
    StrainSensorSettings,
)
from pipe_conveyor_monitor.nodes.suite_node import SuiteNode

__all__ = ["COMMAND", "StrainSensorNode", "main"]

LEVEL_CHECK_S = 0.1
"""Longest a change of level that no count shows (silence, the source's state) waits, s."""


class StrainSensorNode(SuiteNode[StrainSensorSettings]):
    """Thin shell around a :class:`BridgeSource` and the :class:`SignalChain`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("strain_sensor", StrainSensorSettings, **kwargs)
        values = self.settings()
        self._gauges = list(values.gauges)
        self._feed = FeedTracker(values.simulated.belt_speed, simulated_feed_bounds())
        self._source: BridgeSource | None = None
        self._rig: SimulatedRig | None = None
        self._source_failure = ""
        self._read_failure = ""
        self._checked_key: tuple[object, ...] = ()
        self._checked_at = -math.inf
        try:
            self._source = open_source(values, self._clock_ns)
            self._rig = self._source if isinstance(self._source, SimulatedRig) else None
            settings = values.chain_settings(self._sample_rate())
            calibration = values.calibration()
        except AcquisitionError as error:
            # the node stays up and says why it measures nothing
            self._source_failure = f"{type(error).__name__}: {error}"
            self.get_logger().error(f"source {values.source.value!r} cannot start: {error}")
            if self._source is not None:
                self._source.close()
            self._source = self._rig = None
            settings = ChainSettings()
            calibration = ForceCalibration.uniform(len(self._gauges), 1.0)
        self._chain = SignalChain(settings, calibration, channels=len(self._gauges))
        self._limits = values.gauge_limits
        self._tare_rows = self._tare_buffer(values)
        self._window = CounterWindow(len(self._gauges))
        self._last_sample_time: float | None = None
        self._activity = Activity()
        self._latest_force = np.full(len(self._gauges), np.nan)

        self._kept_tare = KeptTare(
            tare_path(values.state_directory, self.get_namespace(), self.get_name()),
            tuple(self._gauges),
        )
        self._kept_tare.set_by_parameter(values.strain_offsets)
        self._taring = False
        self._load_tare()

        self._strain_pub = self.create_publisher(Vector3Stamped, STRAIN.name, SENSOR_QOS)
        self._force_pub = self.create_publisher(WrenchStamped, MEASURED_FORCE.name, SENSOR_QOS)
        self._diagnostics = self.diagnostics_reporter(
            lambda: self._reports(self._window.take(self._chain.counters))
        )
        if self._rig is not None:
            subscribe_feed(self, self._feed, on_accepted=self._on_feed)
        self.create_service(Trigger, "~/tare", self._tare)
        self.create_timer(values.read_period, self._read)

    # --- parameters ---------------------------------------------------------------------

    def _clock_ns(self) -> int:
        """ROS time now, ns (the sources' clock)."""
        return self.get_clock().now().nanoseconds

    def _sample_rate(self) -> float:
        if self._source is None:
            return self.settings().sample_rate
        return self._source.sample_rate_hz

    def _tare_buffer(self, values: StrainSensorSettings) -> RecentRows:
        rows = max(1, round(values.tare_window * values.publish_rate))
        return RecentRows(rows, len(self._gauges))

    def validate_parameters(self, parameters: list[Parameter[Any]]) -> SetParametersResult:
        try:
            values = self.settings(parameters)
            values.chain_settings(self._sample_rate())
            values.calibration()
        except AcquisitionError as error:
            return SetParametersResult(successful=False, reason=f"{type(error).__name__}: {error}")
        return SetParametersResult(successful=True)

    def apply_parameters(self, parameters: list[Parameter[Any]]) -> None:
        values = self.settings()
        settings = values.chain_settings(self._sample_rate())
        if settings != self._chain.settings:
            self._chain.reconfigure(settings)
            self.get_logger().info(f"signal chain reconfigured: {settings.low_pass}")
        calibration = values.calibration()
        if calibration.offsets != self._chain.calibration.offsets and not self._taring:
            self._kept_tare.set_by_parameter(calibration.offsets)
        self._chain.calibration = calibration
        self._limits = values.gauge_limits
        tare_rows = self._tare_buffer(values)
        if tare_rows.capacity != self._tare_rows.capacity:
            self._tare_rows = tare_rows

    # --- samples ------------------------------------------------------------------------

    def _on_feed(self, feed_input: FeedQuantity, received: Time) -> None:
        size = self._feed.value(FeedQuantity.PARTICLE_SIZE)
        flow = self._feed.value(FeedQuantity.MASS_FLOW)
        if size is not None and flow is not None and self._rig is not None:
            self._rig.set_feed(size, flow, self._feed.belt_speed)

    def _read(self) -> None:
        if self._source is None:
            self._report_if_changed()
            return
        now_ns = self._clock_ns()
        try:
            block = self._source.read(now_ns)
        except (OSError, ValueError) as error:  # e.g. a TDMS file truncated under the replay
            self._read_failure = f"reading failed: {type(error).__name__}: {error}"
            self.get_logger().error(self._read_failure, throttle_duration_sec=5.0)
            self._report_if_changed()
            return
        self._read_failure = ""
        if len(block):
            self._last_sample_time = now_ns / NS_PER_S
            self._activity.took(self._last_sample_time)
            output = self._chain.process(block)
            self._publish(output)
            if output.valid.any():
                self._activity.gave(now_ns / NS_PER_S)
            output.newest_valid_force(into=self._latest_force)
            self._tare_rows.append(np.where(output.valid, output.strain, np.nan))
        self._report_if_changed()

    def _publish(self, output: ChainOutput) -> None:
        for row, time_ns in enumerate(output.times_ns.tolist()):
            stamp = stamp_from_ns(time_ns)
            for column, frame in enumerate(self._gauges):
                if not output.valid[row, column]:
                    continue
                strain = Vector3Stamped()
                strain.header.stamp = stamp
                strain.header.frame_id = frame
                strain.vector.x = float(output.strain[row, column])
                self._strain_pub.publish(strain)
                force = WrenchStamped()
                force.header.stamp = stamp
                force.header.frame_id = frame
                force.wrench.force.x = float(output.force[row, column])
                self._force_pub.publish(force)

    # --- tare ---------------------------------------------------------------------------

    def _load_tare(self) -> None:
        record, line = self._kept_tare.load()
        if record is None:
            log = (
                self.get_logger().warning
                if self._kept_tare.zero.problem
                else self.get_logger().info
            )
            log(line)
            return
        if self._set_offsets(record.offsets):
            self.get_logger().info(line)

    def _set_offsets(self, offsets: tuple[float, ...]) -> bool:
        self._taring = True
        try:
            result = self.set_parameters([Parameter("strain_offsets", value=list(offsets))])[0]
        finally:
            self._taring = False
        if not result.successful:
            self.get_logger().error(f"tare not applied: {result.reason}")
        return bool(result.successful)

    def _tare(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            record = tare_record(
                self._tare_rows.rows(),
                tuple(self._gauges),
                min_samples=self._tare_rows.capacity,
                max_deviation=self.settings().tare_max_deviation,
                now=datetime.datetime.now(datetime.UTC),
            )
        except TareRefusedError as error:
            response.success = False
            response.message = str(error)
            self.get_logger().warning(f"tare refused: {error}")
            return response
        if not self._set_offsets(record.offsets):
            response.success, response.message = False, "tare not applied: see the log"
            return response
        not_kept = self._kept_tare.keep(record)
        response.success = not not_kept
        response.message = f"strain_offsets = {list(record.offsets)}" + (
            f"; applied but not kept (lost at a restart): {not_kept}" if not_kept else ""
        )
        log = self.get_logger().error if not_kept else self.get_logger().info
        log(f"tare: {response.message}")
        return response

    # --- diagnostics --------------------------------------------------------------------

    def _source_state(self) -> SourceState:
        if self._source is None or self._read_failure:
            status = SourceStatus(up=False, message=self._source_failure or self._read_failure)
        else:
            status = self._source.status()
        return SourceState(
            up=status.up, message=status.message, last_sample_time=self._last_sample_time
        )

    def _reports(self, windows: list[GaugeWindow]) -> Reports:
        """One report per gauge, ``gauge <frame>``, from its window since the last report."""
        source = self._source_state()
        now = self._clock_ns() / NS_PER_S
        reports: dict[str, HealthReport] = {}
        for frame, window, force in zip(self._gauges, windows, self._latest_force, strict=True):
            report = assess_gauge(source, window, now, self._limits, self._kept_tare.zero)
            latest = f"{force:.6g}" if np.isfinite(force) else "none"
            reports[f"gauge {frame}"] = HealthReport(
                level=report.level,
                message=report.message,
                values=report.values
                | {
                    "latest_force_n": latest,
                    "filter_restarts": str(self._chain.counters.filter_restarts),
                }
                | self._activity.values(now)
                | self._feed_counts(),
            )
        return reports

    def _feed_counts(self) -> dict[str, str]:
        """The simulated rig's feed inputs dropped (malformed or implausible), if it runs."""
        if self._rig is None:
            return {}
        return {"dropped_feed_inputs": str(self._feed.dropped_count)}

    def _report_if_changed(self) -> None:
        """Publish at once when a gauge's level changes. The levels are worked out again
        when a count that sets them changes, and otherwise every :data:`LEVEL_CHECK_S` (for
        what time alone changes: silence, the source's state): a read is a hundredth of a
        second, working out every level takes longer than the read.
        """
        counters = self._chain.counters
        key = (
            int(counters.non_finite.sum()),
            int(counters.saturated.sum()),
            counters.filter_restarts,
            self._read_failure,
            self._last_sample_time is None,
        )
        now = time.monotonic()
        if key == self._checked_key and now - self._checked_at < LEVEL_CHECK_S:
            return
        self._checked_key, self._checked_at = key, now
        self._diagnostics.publish_if_changed(self._reports(self._window.peek(counters)))

    def destroy_node(self) -> None:
        """Close the source (threads, connections, files) with the node, also one whose
        construction failed.
        """
        source = getattr(self, "_source", None)
        if source is not None:
            source.close()
            self._source = None
        super().destroy_node()


COMMAND = NodeCommand(
    "strain_sensor", StrainSensorNode, STRAIN_SENSOR_PARAMETERS, __doc__.split("\n\n")[0]
)


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until SIGINT or SIGTERM (exit 0; 2 if it cannot start)."""
    raise SystemExit(run_command(COMMAND, args))


if __name__ == "__main__":
    main()
