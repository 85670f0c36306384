"""The lateral_force_model node in an rclpy executor: predictions, health, parameters."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from malformed_messages import malformed_cases
from model_probe import RATED_FLOW, ModelProbe, values
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import RosHarness
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.core.units import nanoseconds
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.prediction_interval import FitUncertainty
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.ros

EXPECTED = LateralForceModel(ModelParameters())
FAST_DIAGNOSTICS = Parameter("diagnostic_period", value=0.05)


def start(ros: RosHarness, *overrides: Parameter[Any], namespace: str = "/") -> ModelProbe:
    ros.add(
        LateralForceModelNode(
            context=ros.context,
            namespace=namespace,
            parameter_overrides=[FAST_DIAGNOSTICS, *overrides],
        )
    )
    probe = ModelProbe(ros, namespace)
    probe.wait_for_model()
    return probe


def test_it_fails_closed_then_predicts_the_model_value_stamped_at_the_feed(ros: RosHarness) -> None:
    probe = start(ros)
    probe.wait_for_status(Level.ERROR, "no feed yet (feed/particle_size, feed/mass_flow)")
    before = probe.node.get_clock().now().nanoseconds
    probe.feed(flow=RATED_FLOW, size=0.03)
    force = probe.wait_for_forces(1)
    after = probe.node.get_clock().now().nanoseconds
    assert force.wrench.force.x == pytest.approx(
        float(EXPECTED.predict(0.03, RATED_FLOW, 2.0)), rel=1e-12
    )
    assert force.header.frame_id == "gauge_0"
    stamp = force.header.stamp.sec * 10**9 + force.header.stamp.nanosec
    assert before <= stamp <= after
    ros.spin_until(lambda: bool(probe.fill_ratios), awaiting="the fill ratio")
    assert probe.fill_ratios[-1] == pytest.approx(1.4147, abs=1e-4)
    # an overfed tube is the supervisor's to warn about; the model predicts and says so
    status = probe.wait_for_status(Level.OK, "predicting")
    assert values(status)["fill_ratio"] == "1.41471"
    assert status.hardware_id == "pipe_conveyor"
    assert float(values(status)["predicted_force_n"]) == pytest.approx(
        force.wrench.force.x, rel=1e-5
    )


def test_with_the_calibrations_covariance_it_publishes_the_predictions_interval(
    ros: RosHarness,
) -> None:
    probe = start(ros)  # the defaults: the study table's fit, with its covariance
    probe.feed(flow=40.0, size=0.03)
    force = probe.wait_for_forces(1)
    ros.spin_until(lambda: bool(probe.intervals), awaiting="the prediction's interval")
    interval = probe.intervals[0]
    assert interval.header == force.header  # the prediction it belongs to
    relative = float(FitUncertainty().relative_half_width(0.03, ModelParameters().inner_diameter))
    assert interval.wrench.force.x == pytest.approx(force.wrench.force.x * relative, rel=1e-12)
    assert 0.02 < relative < 0.1  # the study's five rows: +-3.4 % to +-6.5 % at 10-50 mm
    uncertainty = FitUncertainty()
    measurement = float(uncertainty.measurement_half_width(0.03, ModelParameters().inner_diameter))
    assert interval.wrench.force.y == pytest.approx(force.wrench.force.x * measurement, rel=1e-12)
    assert measurement == pytest.approx(
        float(np.hypot(relative, 3.182446 * uncertainty.measurement_scatter)), rel=1e-6
    )  # t sqrt(u^2 + sigma^2), t = 3.18 for the table's 3 degrees of freedom
    status = probe.wait_for_status(Level.OK, "predicting")
    assert float(values(status)["interval_half_width_n"]) == pytest.approx(
        interval.wrench.force.x, rel=1e-5
    )
    assert float(values(status)["measurement_half_width_n"]) == pytest.approx(
        interval.wrench.force.y, rel=1e-5
    )


def test_a_scale_set_without_its_covariance_gets_no_interval(ros: RosHarness) -> None:
    probe = start(ros, Parameter("scale", value=0.5))  # not the C the covariance is of
    probe.feed(flow=40.0, size=0.03)
    probe.wait_for_forces(1)
    status = probe.wait_for_status(Level.OK, "predicting")
    assert values(status)["interval_half_width_n"] == "none"
    probe.feed(flow=41.0)
    probe.wait_for_forces(2)
    assert probe.intervals == []


def test_no_degrees_of_freedom_no_interval(ros: RosHarness) -> None:
    probe = start(ros, Parameter("uncertainty.degrees_of_freedom", value=0))
    probe.feed(flow=40.0, size=0.03)
    probe.wait_for_forces(1)
    probe.feed(flow=41.0)
    probe.wait_for_forces(2)
    assert probe.intervals == []


def test_a_covariance_that_is_no_covariance_is_refused_naming_it(ros: RosHarness) -> None:
    probe = start(ros)
    client = AsyncParameterClient(probe.node, "/lateral_force_model")
    ros.spin_until(client.services_are_ready, awaiting="the parameter services")
    future = client.set_parameters(
        [
            Parameter("uncertainty.q_variance", value=1e-4),
            Parameter("uncertainty.log_scale_variance", value=1e-4),
            Parameter("uncertainty.q_log_scale_covariance", value=5e-4),
        ]
    )
    ros.spin_until(future.done, awaiting="the answer")
    result = future.result()
    assert result is not None
    refused = [r for r in result.results if not r.successful]
    assert refused
    assert "uncertainty.q_log_scale_covariance" in refused[-1].reason
    assert "not a covariance" in refused[-1].reason


def test_a_feed_inside_the_limits_is_ok_and_a_measured_belt_speed_is_used(ros: RosHarness) -> None:
    probe = start(ros)
    probe.feed(flow=40.0, size=0.03)
    first = probe.wait_for_forces(1).wrench.force.x
    probe.wait_for_status(Level.OK, "predicting")
    probe.feed(speed=4.0)
    assert probe.wait_for_forces(2).wrench.force.x == pytest.approx(first / 2, rel=1e-12)
    ros.spin_until(
        lambda: values(probe.statuses[-1])["belt_speed_measured"] == "true",
        awaiting="a report on the measured belt speed",
    )
    assert probe.statuses[-1].level[0] == Level.OK
    assert values(probe.statuses[-1])["belt_speed_m_s"] == "4"


def test_a_nan_input_is_dropped_counted_and_never_published(ros: RosHarness) -> None:
    probe = start(ros)
    probe.feed(flow=40.0, size=0.03)
    probe.wait_for_forces(1)
    probe.feed(size=math.nan)
    probe.feed(size=0.04)
    force = probe.wait_for_forces(2)
    assert len(probe.forces) == 2
    assert all(math.isfinite(f.wrench.force.x) for f in probe.forces)
    assert force.wrench.force.x == pytest.approx(
        float(EXPECTED.predict(0.04, 40.0, 2.0)), rel=1e-12
    )
    status = probe.wait_for_status(Level.WARN, "dropped input (NonFiniteInputError")
    assert values(status)["dropped_inputs"] == "1"


@pytest.mark.parametrize(
    ("bad", "dropped"),
    [
        ({"size": 1e308}, "feed/particle_size"),
        ({"size": 0.3}, "feed/particle_size"),  # larger than the 0.25 m tube
        ({"flow": 1e308}, "feed/mass_flow"),
        ({"speed": 1e308}, "belt/speed"),
        ({"speed": 1e-300}, "belt/speed"),
        ({"flow": 1e308, "speed": 1e-300}, "belt/speed"),  # the flow is dropped first
    ],
)
def test_an_implausible_feed_value_is_dropped_and_nothing_infinite_goes_out(
    ros: RosHarness, bad: dict[str, float], dropped: str
) -> None:
    probe = start(ros)
    probe.feed(flow=40.0, size=0.03)
    probe.wait_for_forces(1)
    probe.feed(**bad)
    probe.feed(size=0.04)
    force = probe.wait_for_forces(2)
    assert force.wrench.force.x == pytest.approx(float(EXPECTED.predict(0.04, 40.0, 2.0)))
    ros.spin_until(
        lambda: values(probe.statuses[-1])["dropped_inputs"] == str(len(bad)),
        awaiting=f"{len(bad)} dropped inputs reported",
    )
    status = probe.wait_for_status(Level.WARN, f"dropped input (NonPhysicalInputError: {dropped}")
    assert "must lie in" in status.message
    assert len(status.message) < 200
    assert all(math.isfinite(f.wrench.force.x) for f in probe.forces)
    assert all(math.isfinite(r) for r in probe.fill_ratios)
    assert len(probe.forces) == 2


def test_parameter_changes_are_validated_like_ros2_param_set(ros: RosHarness) -> None:
    probe = start(ros)
    probe.feed(flow=40.0, size=0.03)
    first = probe.wait_for_forces(1).wrench.force.x
    client = AsyncParameterClient(probe.node, "/lateral_force_model")
    ros.spin_until(client.services_are_ready, awaiting="the parameter services")

    def set_parameter(parameter: Parameter[Any]) -> Any:
        future = client.set_parameters([parameter])
        ros.spin_until(future.done, awaiting=f"the answer to setting {parameter.name}")
        result = future.result()
        assert result is not None
        return result.results[0]

    out_of_range = set_parameter(Parameter("fractal_dimension", value=3.5))
    assert not out_of_range.successful
    defect = set_parameter(Parameter("friction_ordering", value="as_published"))
    assert not defect.successful
    assert defect.reason.startswith("NegativeRadicandError: eq. 2 radicand f2^2 - f1^2 is negative")
    read_only = set_parameter(Parameter("hardware_id", value="other"))
    assert not read_only.successful
    accepted = set_parameter(Parameter("scale", value=2 * ModelParameters().scale))
    assert accepted.successful
    assert probe.wait_for_forces(2).wrench.force.x == pytest.approx(2 * first, rel=1e-12)


def test_a_model_in_a_defect_regime_reports_it_and_publishes_no_force(ros: RosHarness) -> None:
    probe = start(ros, Parameter("friction_ordering", value="as_published"))
    probe.wait_for_status(Level.ERROR, "NegativeRadicandError: eq. 2 radicand")
    probe.feed(flow=40.0, size=0.03)
    ros.spin_until(lambda: bool(probe.fill_ratios), awaiting="the fill ratio")
    probe.wait_for_more_statuses(3)
    assert probe.forces == []
    assert values(probe.statuses[-1])["particle_size_m"] == "0.03"
    assert probe.statuses[-1].level[0] == Level.ERROR


def test_parameters_whose_stress_overflows_are_a_named_error_not_an_infinite_force(
    ros: RosHarness,
) -> None:
    """Inside every parameter's range, yet eq. 7 grows beyond floating point."""
    probe = start(
        ros,
        Parameter("material_friction", value=2.0),
        Parameter("belt_friction", value=0.0),
        Parameter("inner_diameter", value=0.0625),
        Parameter("filling_height", value=28.0),
    )
    probe.wait_for_status(Level.ERROR, "NonFiniteResultError: lateral stress sigma_c(h)")
    probe.feed(flow=1.0, size=0.01)
    ros.spin_until(lambda: bool(probe.fill_ratios), awaiting="the fill ratio")
    assert probe.forces == []


def test_a_silent_feed_goes_stale_on_ros_time(ros: RosHarness) -> None:
    """With use_sim_time the node's clock is /clock: the test moves time, nothing sleeps."""
    probe = start(ros, Parameter("use_sim_time", value=True), Parameter("feed_timeout", value=1.0))
    clock = probe.node.create_publisher(Clock, "/clock", 10)
    now_ns = 100 * 10**9

    def tick(seconds: float) -> None:
        nonlocal now_ns
        now_ns += nanoseconds(seconds)
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(now_ns, 10**9)
        clock.publish(message)

    ros.spin_until(
        lambda: clock.get_subscription_count() > 0, awaiting="the node to subscribe to /clock"
    )
    model = next(n for n in ros.executor.get_nodes() if isinstance(n, LateralForceModelNode))
    tick(0.0)
    ros.spin_until(lambda: model.get_clock().now().nanoseconds == now_ns, awaiting="its clock")
    probe.feed(flow=40.0, size=0.03)
    force = probe.wait_for_forces(1)
    assert force.header.stamp.sec == 100
    for _ in range(30):
        tick(0.1)
        probe.wait_for_more_statuses(1)
        if probe.statuses[-1].level[0] == Level.STALE:
            break
    status = probe.statuses[-1]
    assert status.level[0] == Level.STALE
    assert status.message.startswith(
        "no prediction: feed/particle_size, feed/mass_flow stopped; the oldest 1."
    )
    probe.feed(size=0.03, flow=40.0)
    probe.wait_for_status(Level.OK)


def test_model_parameters_are_declared_with_units_and_ranges(ros: RosHarness) -> None:
    node = ros.add(LateralForceModelNode(context=ros.context))
    for field in dataclasses.fields(ModelParameters):
        descriptor = node.describe_parameter(field.name)
        assert descriptor.description
    diameter = node.describe_parameter("inner_diameter")
    assert diameter.description.endswith("[m]")
    assert diameter.floating_point_range[0].from_value == 0.05
    assert node.describe_parameter("hardware_id").read_only
    ordering = node.describe_parameter("friction_ordering")
    assert ordering.additional_constraints == "one of: as_published, walker"


def test_bytes_that_are_no_feed_value_are_dropped_counted_and_the_model_goes_on(
    ros: RosHarness,
) -> None:
    probe = start(ros)
    probe.feed(flow=40.0, size=0.03)
    probe.wait_for_forces(1)
    attacker = ros.node("attacker")
    publishers = [
        attacker.create_publisher(Float64, topic, STREAM_QOS)
        for topic in ("feed/particle_size", "feed/mass_flow", "belt/speed")
    ]
    ros.spin_until(
        lambda: all(p.get_subscription_count() > 0 for p in publishers), awaiting="the model"
    )
    cases = malformed_cases(Float64)
    for publisher in publishers:
        for data in cases.values():
            publisher.publish(data)
    expected = 3 * len(cases)
    ros.spin_until(
        lambda: (
            bool(probe.statuses) and values(probe.statuses[-1])["dropped_inputs"] == str(expected)
        ),
        awaiting=f"{expected} malformed inputs counted",
    )
    assert values(probe.statuses[-1])["last_rejected_input"].startswith("malformed belt/speed: ")
    probe.feed(size=0.04)  # and it still predicts from good ones
    assert probe.wait_for_forces(2).wrench.force.x == pytest.approx(
        float(EXPECTED.predict(0.04, 40.0, 2.0)), rel=1e-12
    )
