"""lateral_force_model node: predicts the lateral force on the belt from the feed.

Subscribes (relative names): ``feed/particle_size`` and ``feed/mass_flow`` (std_msgs/Float64,
m and kg/s), optionally ``belt/speed`` (std_msgs/Float64, m/s; parameter ``belt_speed`` until
one arrives). Publishes ``model/lateral_force`` (geometry_msgs/WrenchStamped, force.x in N,
stamped with the receipt time of the newest feed input), after it, where the calibration's
covariance is known (parameters ``uncertainty.*``, which ``calibrate --output`` writes, of
the fit that gave ``fractal_dimension`` and ``scale``),
``model/lateral_force_interval`` (geometry_msgs/WrenchStamped, the same stamp and frame,
force.x the half-width of the prediction's 95 % interval in N, force.y a measurement's,
which the supervisor's ``prediction_tolerance: auto`` takes), ``model/fill_ratio``
(std_msgs/Float64) and its health on ``/diagnostics``, on each feed input, and only while
every input it uses is younger than ``feed_timeout``: a PLC that stops answering leaves no
prediction made from its last value (the supervisor's stale_prediction then opens). See
msg_schemas/topics.yaml.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rclpy.time import Time
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.feed import BELT_SPEED_RANGE, FeedQuantity
from pipe_conveyor_monitor.core.levels import HealthReport
from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.core.topics import FILL_RATIO, PREDICTED_FORCE, PREDICTION_INTERVAL
from pipe_conveyor_monitor.core.units import seconds
from pipe_conveyor_monitor.detection.activity import Activity
from pipe_conveyor_monitor.detection.feed_health import (
    FeedBounds,
    FeedHealth,
    FeedTracker,
)
from pipe_conveyor_monitor.nodes.diagnostics import DiagnosticsSettings, Reports
from pipe_conveyor_monitor.nodes.feed_inputs import subscribe_feed
from pipe_conveyor_monitor.nodes.process import NodeCommand, run_command
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.nodes.ros_parameters import node_parameters
from pipe_conveyor_monitor.nodes.suite_node import SuiteNode
from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.physics.fill import fill_ratio
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.prediction_interval import (
    INTERVAL_CONFIDENCE,
    FitUncertainty,
    student_quantile,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

__all__ = ["COMMAND", "LateralForceModelNode", "main"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModelNodeSettings:
    """The model's plant parameters (the study rig's defaults), then the node's own."""

    model: ModelParameters = group(ModelParameters)
    uncertainty: FitUncertainty = group(FitUncertainty, "uncertainty.")
    belt_speed: float = setting(
        2.0, "belt speed used until belt/speed arrives", "m/s", *BELT_SPEED_RANGE
    )
    feed_timeout: float = setting(
        5.0, "feed silence after which the model is STALE", "s", 0.01, 3600.0
    )
    diagnostics: DiagnosticsSettings = group(DiagnosticsSettings)
    frame_id: str = setting("gauge_0", "frame of the gauge the prediction is for")

    @property
    def feed_bounds(self) -> FeedBounds:
        """The plausible feed for the plant's tube and material."""
        return FeedBounds.of_tube(
            inner_diameter=self.model.inner_diameter, bulk_density=self.model.bulk_density
        )


PARAMETERS = node_parameters(ModelNodeSettings())
STATUS_PART = "lateral force prediction"


class LateralForceModelNode(SuiteNode[ModelNodeSettings]):
    """Thin shell around :class:`LateralForceModel` and :class:`FeedHealth`."""

    def __init__(self, **kwargs: Any) -> None:  # noqa: ANN401 (rclpy.node.Node's keywords)
        super().__init__("lateral_force_model", ModelNodeSettings, **kwargs)
        settings = self.settings()

        self._feed = FeedTracker(settings.belt_speed, settings.feed_bounds)
        self._health = FeedHealth(feed_timeout=settings.feed_timeout)
        self._model_parameters: ModelParameters | None = None
        self._model: LateralForceModel | None = None
        self._defect: ModelDomainError | None = None
        self._apply_model(settings.model)
        self._fill_ratio: float | None = None
        self._force: float | None = None
        self._interval: tuple[float, float] | None = None
        """The half-widths (N) of the prediction's 95 % interval and of a measurement's."""
        self._uncertainty = self._loaded(settings.uncertainty)
        self._feed_failure: ModelDomainError | None = None
        self._newest_stamp: Time | None = None
        self._activity = Activity()

        self._force_pub = self.create_publisher(WrenchStamped, PREDICTED_FORCE.name, STREAM_QOS)
        self._interval_pub = self.create_publisher(
            WrenchStamped, PREDICTION_INTERVAL.name, STREAM_QOS
        )
        self._fill_pub = self.create_publisher(Float64, FILL_RATIO.name, STREAM_QOS)
        self._diagnostics = self.diagnostics_reporter(self._reports)
        subscribe_feed(
            self,
            self._feed,
            on_accepted=self._on_feed,
            on_dropped=lambda _: self._diagnostics.publish_if_changed(self._reports()),
        )

    # --- parameters ---------------------------------------------------------------------

    def validate_parameters(self, parameters: list[Parameter[Any]]) -> SetParametersResult:
        try:
            LateralForceModel(self.settings(parameters).model)  # the uncertainty checked too
        except ModelDomainError as error:
            return SetParametersResult(successful=False, reason=f"{type(error).__name__}: {error}")
        return SetParametersResult(successful=True)

    def apply_parameters(self, parameters: list[Parameter[Any]]) -> None:
        settings = self.settings()
        self._feed.default_belt_speed = settings.belt_speed
        self._feed.bounds = settings.feed_bounds
        self._health.feed_timeout = settings.feed_timeout
        self._uncertainty = self._loaded(settings.uncertainty)
        self._apply_model(settings.model)
        self._predict()

    def _apply_model(self, parameters: ModelParameters) -> None:
        self._model = None
        try:
            self._model_parameters = parameters
            self._model = LateralForceModel(parameters)
            self._defect = None
        except ModelDomainError as error:
            self._defect = error
            self.get_logger().error(f"model cannot predict: {type(error).__name__}: {error}")

    # --- feed and prediction ------------------------------------------------------------

    def _on_feed(self, feed_input: FeedQuantity, received: Time) -> None:
        self._newest_stamp = received
        self._activity.took(seconds(received.nanoseconds))
        self._predict()

    def _predict(self) -> None:
        size = self._feed.value(FeedQuantity.PARTICLE_SIZE)
        flow = self._feed.value(FeedQuantity.MASS_FLOW)
        parameters = self._model_parameters
        now_s = seconds(self.get_clock().now().nanoseconds)
        if (
            parameters is None
            or size is None
            or flow is None
            or self._newest_stamp is None
            or self._feed.stale(now_s, self._health.feed_timeout)  # a held input: nothing
        ):
            self._diagnostics.publish_if_changed(self._reports())
            return
        self._fill_ratio = self._force = self._interval = None
        try:
            # the fill ratio is a fact of the feed, published even when the model cannot predict
            self._fill_ratio = float(
                fill_ratio(
                    flow,
                    bulk_density=parameters.bulk_density,
                    belt_speed=self._feed.belt_speed,
                    inner_diameter=parameters.inner_diameter,
                )
            )
            if self._model is not None:
                self._force = float(self._model.predict(size, flow, self._feed.belt_speed))
                self._interval = self._half_width(size, self._force)
            self._feed_failure = None
        except ModelDomainError as error:  # nothing non-finite goes out
            self._feed_failure = error
            self.get_logger().error(
                f"cannot predict for this feed: {type(error).__name__}: {error}",
                throttle_duration_sec=5.0,
            )
        if self._fill_ratio is not None:
            self._fill_pub.publish(Float64(data=self._fill_ratio))
        if self._force is not None:
            self._force_pub.publish(self._stamped(self._force))
            if self._interval is not None:
                self._interval_pub.publish(self._stamped(*self._interval))
            self._activity.gave(now_s)
        self._diagnostics.publish_if_changed(self._reports())

    @staticmethod
    def _loaded(uncertainty: FitUncertainty) -> FitUncertainty:
        """``uncertainty``, its Student quantile worked out now (scipy loaded on a
        parameter change, not in the first feed callback after it).
        """
        if uncertainty.degrees_of_freedom > 0:
            student_quantile(INTERVAL_CONFIDENCE, uncertainty.degrees_of_freedom)
        return uncertainty

    def _half_width(self, particle_size: float, force: float) -> tuple[float, float] | None:
        """The half-widths (N) of the prediction's 95 % interval and of a measurement's;
        None where the calibration's covariance is not known.
        """
        model = self._model_parameters
        if model is None or not self._uncertainty.belongs_to(model.fractal_dimension, model.scale):
            return None
        diameter = model.inner_diameter
        return (
            float(force * self._uncertainty.relative_half_width(particle_size, diameter)),
            float(force * self._uncertainty.measurement_half_width(particle_size, diameter)),
        )

    def _stamped(self, value: float, other: float = 0.0) -> WrenchStamped:
        """``value`` (N) as force.x (``other`` as force.y), stamped with the newest feed
        input's receipt time.
        """
        assert self._newest_stamp is not None  # as _predict checked
        message = WrenchStamped()
        message.header.stamp = self._newest_stamp.to_msg()
        message.header.frame_id = str(self.get_parameter("frame_id").value)
        message.wrench.force.x = value
        message.wrench.force.y = other
        return message

    # --- diagnostics --------------------------------------------------------------------

    def _reports(self) -> Reports:
        now = seconds(self.get_clock().now().nanoseconds)
        report = self._health.assess(
            self._feed, now, fill_ratio=self._fill_ratio, defect=self._defect or self._feed_failure
        )
        predicted = "none" if self._force is None else f"{self._force:.6g}"
        interval, measurement = (
            ("none", "none")
            if self._interval is None
            else (f"{self._interval[0]:.6g}", f"{self._interval[1]:.6g}")
        )
        return {
            STATUS_PART: HealthReport(
                level=report.level,
                message=report.message,
                values=report.values
                | {
                    "predicted_force_n": predicted,
                    "interval_half_width_n": interval,
                    "measurement_half_width_n": measurement,
                }
                | self._feed_origins()
                | self._activity.values(now),
            )
        }

    def _feed_origins(self) -> dict[str, str]:
        """Per feed input, the nodes publishing it (``<input>_from``): where it comes from."""
        origins = {}
        for feed_input in FeedQuantity:
            topic = self.resolve_topic_name(feed_input.topic)
            nodes = sorted(
                f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                for info in self.get_publishers_info_by_topic(topic)
            )
            origins[f"{feed_input.name.lower()}_from"] = ", ".join(nodes) or "none"
        return origins


COMMAND = NodeCommand(
    "lateral_force_model", LateralForceModelNode, PARAMETERS, __doc__.split("\n\n")[0]
)


def main(args: list[str] | None = None) -> None:
    """Console script: run the node until SIGINT or SIGTERM (exit 0; 2 if it cannot start)."""
    raise SystemExit(run_command(COMMAND, args))


if __name__ == "__main__":
    main()
