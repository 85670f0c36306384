"""lateral_force_model node: predicts the lateral force on the belt from the feed.

Subscribes (relative names): ``feed/particle_size`` and ``feed/mass_flow`` (std_msgs/Float64,
m and kg/s), optionally ``belt/speed`` (std_msgs/Float64, m/s; parameter ``belt_speed`` until
one arrives). Publishes ``model/lateral_force`` (geometry_msgs/WrenchStamped, force.x in N,
stamped with the receipt time of the newest feed input), ``model/fill_ratio``
(std_msgs/Float64) and its health on ``/diagnostics``. See msg_schemas/topics.yaml.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from std_msgs.msg import Float64

from pipe_conveyor_monitor.detection.feed_health import (
    FeedHealth,
    FeedInput,
    FeedLimits,
    FeedTracker,
)
from pipe_conveyor_monitor.detection.levels import HealthReport, Level
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.ros_parameters import (
    NodeParameter,
    declare_model_parameters,
    declare_node_parameters,
    node_parameter,
)
from pipe_conveyor_monitor.nodes.spinning import run_node
from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.physics.fill import fill_ratio
from pipe_conveyor_monitor.physics.parameters import (
    ModelParameters,
    model_parameters_from,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

__all__ = ["LateralForceModelNode", "main"]

NODE_PARAMETERS: dict[str, NodeParameter] = {
    "belt_speed": node_parameter(
        2.0, "belt speed used until belt/speed arrives", "m/s", 0.01, 20.0
    ),
    "fill_ratio_limit": node_parameter(
        0.75, "fill ratio above which the feed is an overfeed (WARN)", "1", 0.0, 5.0
    ),
    "max_lump_size": node_parameter(
        0.05, "largest acceptable particle size (WARN above)", "m", 0.0, 1.0
    ),
    "feed_timeout": node_parameter(
        5.0, "feed silence after which the model is STALE", "s", 0.01, 3600.0
    ),
    "diagnostic_period": node_parameter(
        1.0, "period of the /diagnostics report", "s", 0.01, 60.0, read_only=True
    ),
    "hardware_id": node_parameter(
        "pipe_conveyor", "hardware id of the diagnostics (the conveyor)", read_only=True
    ),
    "frame_id": node_parameter("gauge_0", "frame of the gauge the prediction is for"),
}
MODEL_FIELDS = tuple(f.name for f in dataclasses.fields(ModelParameters))


class LateralForceModelNode(Node):
    """Thin shell around :class:`LateralForceModel` and :class:`FeedHealth`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("lateral_force_model", **kwargs)
        declare_model_parameters(self, ModelParameters())
        declare_node_parameters(self, NODE_PARAMETERS)

        self._feed = FeedTracker(default_belt_speed=self._float("belt_speed"))
        self._health = FeedHealth(self._limits(self._current_values()))
        self._model_parameters: ModelParameters | None = None
        self._model: LateralForceModel | None = None
        self._defect: ModelDomainError | None = None
        self._apply_model(self._current_values())
        self._fill_ratio: float | None = None
        self._force: float | None = None
        self._newest_stamp: Time | None = None
        self._reported_level: Level | None = None

        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._force_pub = self.create_publisher(WrenchStamped, "model/lateral_force", STREAM_QOS)
        self._fill_pub = self.create_publisher(Float64, "model/fill_ratio", STREAM_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", STREAM_QOS)
        for source in FeedInput:
            self.create_subscription(Float64, source.value, self._feed_callback(source), STREAM_QOS)
        self.create_timer(
            self._float("diagnostic_period"), lambda: self._publish_diagnostics(self._report())
        )

    # --- parameters ---------------------------------------------------------------------

    def _float(self, name: str) -> float:
        return float(self.get_parameter(name).value)

    def _current_values(self) -> dict[str, Any]:
        names = (*MODEL_FIELDS, *NODE_PARAMETERS)
        return {name: self.get_parameter(name).value for name in names}

    @staticmethod
    def _limits(values: dict[str, Any]) -> FeedLimits:
        return FeedLimits(
            fill_ratio_limit=float(values["fill_ratio_limit"]),
            max_lump_size=float(values["max_lump_size"]),
            feed_timeout=float(values["feed_timeout"]),
        )

    def _validate_parameters(self, parameters: list[Parameter[Any]]) -> SetParametersResult:
        values = self._current_values() | {p.name: p.value for p in parameters}
        try:
            LateralForceModel(model_parameters_from(values))
        except ModelDomainError as error:
            return SetParametersResult(successful=False, reason=f"{type(error).__name__}: {error}")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter[Any]]) -> None:
        values = self._current_values()
        self._feed.default_belt_speed = float(values["belt_speed"])
        self._health.limits = self._limits(values)
        self._apply_model(values)
        self._predict()

    def _apply_model(self, values: dict[str, Any]) -> None:
        self._model = None
        try:
            self._model_parameters = model_parameters_from(values)
            self._model = LateralForceModel(self._model_parameters)
            self._defect = None
        except ModelDomainError as error:
            self._defect = error
            self.get_logger().error(f"model cannot predict: {type(error).__name__}: {error}")

    # --- feed and prediction ------------------------------------------------------------

    def _feed_callback(self, source: FeedInput) -> Callable[[Float64], None]:
        def callback(message: Float64) -> None:
            now = self.get_clock().now()
            if not self._feed.accept(source, message.data, now.nanoseconds * 1e-9):
                self.get_logger().warning(
                    f"dropped {source.value} = {message.data!r}: {self._feed.last_rejection}",
                    throttle_duration_sec=5.0,
                )
                self._report_if_changed()
                return
            self._newest_stamp = now
            self._predict()

        return callback

    def _predict(self) -> None:
        size = self._feed.value(FeedInput.PARTICLE_SIZE)
        flow = self._feed.value(FeedInput.MASS_FLOW)
        if (
            self._model_parameters is None
            or size is None
            or flow is None
            or self._newest_stamp is None
        ):
            self._report_if_changed()
            return
        speed = self._feed.belt_speed
        self._fill_ratio = float(
            fill_ratio(
                flow,
                bulk_density=self._model_parameters.bulk_density,
                belt_speed=speed,
                inner_diameter=self._model_parameters.inner_diameter,
            )
        )
        self._fill_pub.publish(Float64(data=self._fill_ratio))
        if self._model is None:
            self._force = None
            self._report_if_changed()
            return
        self._force = float(self._model.predict(size, flow, speed))
        force = WrenchStamped()
        force.header.stamp = self._newest_stamp.to_msg()
        force.header.frame_id = str(self.get_parameter("frame_id").value)
        force.wrench.force.x = self._force
        self._force_pub.publish(force)
        self._report_if_changed()

    # --- diagnostics --------------------------------------------------------------------

    def _report(self) -> HealthReport:
        now = self.get_clock().now().nanoseconds * 1e-9
        return self._health.assess(
            self._feed, now, fill_ratio=self._fill_ratio, defect=self._defect
        )

    def _report_if_changed(self) -> None:
        report = self._report()
        if report.level != self._reported_level:
            self._publish_diagnostics(report)

    def _publish_diagnostics(self, report: HealthReport) -> None:
        self._reported_level = report.level
        predicted = "none" if self._force is None else f"{self._force:.6g}"
        status = DiagnosticStatus(
            level=bytes([int(report.level)]),
            name=f"{self.get_fully_qualified_name()}: lateral force prediction",
            message=report.message,
            hardware_id=str(self.get_parameter("hardware_id").value),
            values=[
                KeyValue(key=k, value=v)
                for k, v in (report.values | {"predicted_force_n": predicted}).items()
            ],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until Ctrl-C."""
    run_node(LateralForceModelNode, args)


if __name__ == "__main__":
    main()
