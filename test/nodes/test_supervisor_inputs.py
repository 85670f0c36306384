"""The supervisor node fed what a wrong clock, a broken sensor or a foreign publisher sends:
each bad message is refused and reported, and a live 2 x overload after it is still warned
on the first reading stamped a debounce after the overload began.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from malformed_messages import MALFORMED_TOPICS, malformed_cases
from model_probe import values
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_rosout_default
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.input_screen import STEP_READINGS
from pipe_conveyor_monitor.nodes.messages import stamp_from_ns
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

pytestmark = pytest.mark.ros

PREDICTED_N, OVERLOAD_N = 19.9, 40.0
DEBOUNCE_S = 0.5
TIME_S_RESOLUTION = 1e-6
"""An event's time_s is to the microsecond: a WARN at the debounce may read a fraction
of a microsecond before it."""
STEP_S = 0.01


class Plant:
    """Publishes measured and predicted forces and the feed to one supervisor; keeps its
    events, its statuses and its log.
    """

    def __init__(self, ros: RosHarness, tmp_path: Path) -> None:
        self.ros = ros
        node = ros.node("plant")
        self.node = node
        self.events: list[DiagnosticStatus] = []
        self.statuses: list[DiagnosticStatus] = []
        self.logged: list[str] = []
        node.create_subscription(
            DiagnosticStatus, "supervisor/overload", self.events.append, EVENT_QOS
        )
        node.create_subscription(
            DiagnosticArray, "/diagnostics", lambda m: self.statuses.extend(m.status), STREAM_QOS
        )
        node.create_subscription(
            Log, "/rosout", lambda m: self.logged.append(m.msg), qos_profile_rosout_default
        )
        self.measured = node.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
        self.predicted = node.create_publisher(WrenchStamped, "model/lateral_force", STREAM_QOS)
        self.size = node.create_publisher(Float64, "feed/particle_size", STREAM_QOS)
        self.fill = node.create_publisher(Float64, "model/fill_ratio", STREAM_QOS)
        ros.add(
            SupervisorNode(
                context=ros.context,
                parameter_overrides=[
                    Parameter("recording.directory", value=str(tmp_path)),
                    Parameter("diagnostic_period", value=0.1),
                    Parameter("stamp_tolerance", value=2.0),
                    Parameter("stale_timeout", value=60.0),
                ],
            )
        )
        publishers = (self.measured, self.predicted, self.size, self.fill)
        ros.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in publishers),
            awaiting="the supervisor subscribed",
        )
        self.live_force: float | None = None
        self.live_stamps: list[int] = []
        self.stamp_offset_ns = 0
        """Added to the live readings' stamps: a DAQ whose clock is off (or corrected)."""
        node.create_timer(STEP_S, self._live)

    def now_ns(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def force(self, newtons: float, *, stamp_ns: int, frame: str = "gauge_0") -> None:
        message = WrenchStamped()
        message.header.stamp = stamp_from_ns(stamp_ns)
        message.header.frame_id = frame
        message.wrench.force.x = newtons
        self.measured.publish(message)

    def predict(self, newtons: float) -> None:
        message = WrenchStamped()
        message.header.stamp = stamp_from_ns(self.now_ns())
        message.wrench.force.x = newtons
        self.predicted.publish(message)

    def _live(self) -> None:
        if self.live_force is not None:
            stamp = self.now_ns() + self.stamp_offset_ns
            self.force(self.live_force, stamp_ns=stamp)
            self.live_stamps.append(stamp)

    def opened(self, rule: str) -> list[DiagnosticStatus]:
        return [
            e for e in self.events if (values(e)["state"], values(e)["rule"]) == ("opened", rule)
        ]

    def overload_latency(self) -> float:
        """Run a live 2 x overload until the WARN opens; its latency from the stamps (s)."""
        before = len(self.opened("exceeds_prediction"))
        self.live_stamps.clear()
        self.live_force = OVERLOAD_N
        self.ros.spin_until(
            lambda: len(self.opened("exceeds_prediction")) > before, awaiting="the WARN"
        )
        self.live_force = PREDICTED_N  # back to normal, until the WARN clears
        cleared = len([e for e in self.events if values(e)["state"] == "cleared"])
        self.ros.spin_until(
            lambda: len([e for e in self.events if values(e)["state"] == "cleared"]) > cleared,
            awaiting="the WARN cleared",
        )
        self.live_force = None
        opened_at = float(values(self.opened("exceeds_prediction")[-1])["time_s"])
        first = self.live_stamps[0] / NS_PER_S
        # the WARN opens on the first reading stamped a debounce after the overload's first:
        # exactly that reading's stamp (time_s is to the microsecond), however the test's own
        # publisher was paced
        due = min(t / NS_PER_S for t in self.live_stamps if t / NS_PER_S - first >= DEBOUNCE_S)
        assert opened_at == pytest.approx(due, abs=TIME_S_RESOLUTION)
        return opened_at - first

    def inputs_status(self) -> DiagnosticStatus:
        return [s for s in self.statuses if s.name == "/supervisor: inputs"][-1]


@pytest.fixture
def plant(ros: RosHarness, tmp_path: Path) -> Plant:
    plant = Plant(ros, tmp_path)
    plant.predict(PREDICTED_N)
    ros.spin_until(
        lambda: any(
            s.name == "/supervisor: overload" and values(s)["predicted_force_n"] == "19.9"
            for s in plant.statuses
        ),
        awaiting="the prediction taken",
    )
    return plant


BAD = {
    "stamped 10^6 s ahead": (OVERLOAD_N, 10**6 * NS_PER_S, "gauge_0", "stamp_off_clock"),
    "stamped sec = 2^31 - 1": (OVERLOAD_N, None, "gauge_0", "stamp_off_clock"),
    "stamped 0": (OVERLOAD_N, 0, "gauge_0", "no_stamp"),
    "a NaN force": (math.nan, 0, "gauge_0", "not_finite"),
    "an infinite force": (math.inf, 0, "gauge_0", "not_finite"),
    "frame gauge_99": (OVERLOAD_N, 0, "gauge_99", "unknown_gauge"),
    "an empty frame": (OVERLOAD_N, 0, "", "unknown_gauge"),
}


def test_after_each_bad_measurement_a_live_overload_is_warned_within_the_debounce(
    ros: RosHarness, plant: Plant
) -> None:
    for case, (newtons, offset_ns, frame, refusal) in BAD.items():
        if offset_ns is None:
            stamp = (2**31 - 1) * NS_PER_S
        elif case == "stamped 0":
            stamp = 0
        else:
            stamp = plant.now_ns() + offset_ns
        plant.force(newtons, stamp_ns=stamp, frame=frame)
        key = f"refused.{frame}.{refusal}"
        ros.spin_until(
            lambda key=key: values(plant.inputs_status()).get(key) is not None,  # type: ignore[misc]
            awaiting=f"{case} refused",
        )
        assert plant.inputs_status().level == b"\x01", case
        assert plant.overload_latency() >= DEBOUNCE_S - TIME_S_RESOLUTION, case
    # nothing but the live overloads opened: no absolute limit, no staleness of gauge_99
    assert {values(e)["rule"] for e in plant.events} == {"exceeds_prediction"}
    assert len(plant.opened("exceeds_prediction")) == len(BAD)
    assert sum("refused gauge_99" in line for line in plant.logged) == 1


def test_an_infinite_prediction_is_refused_and_the_one_before_still_holds(
    ros: RosHarness, plant: Plant
) -> None:
    plant.predict(math.inf)
    ros.spin_until(
        lambda: values(plant.inputs_status()).get("refused.prediction.not_finite") == "1",
        awaiting="the infinite prediction refused",
    )
    assert (
        plant.overload_latency() >= DEBOUNCE_S - TIME_S_RESOLUTION
    )  # 40 N against the 19.9 N held


def test_an_open_error_survives_a_zero_stamped_reading(ros: RosHarness, plant: Plant) -> None:
    plant.force(200.0, stamp_ns=plant.now_ns())
    ros.spin_until(lambda: bool(plant.opened("absolute_limit")), awaiting="the ERROR")
    plant.force(20.0, stamp_ns=0)
    ros.spin_until(
        lambda: values(plant.inputs_status()).get("refused.gauge_0.no_stamp") == "1",
        awaiting="the zero-stamped reading refused",
    )
    overload = [s for s in plant.statuses if s.name == "/supervisor: overload"][-1]
    assert overload.level == b"\x02"
    assert [values(e)["state"] for e in plant.events] == ["opened"]


def test_nan_and_negative_feed_values_open_nothing(ros: RosHarness, plant: Plant) -> None:
    plant.size.publish(Float64(data=math.nan))
    plant.fill.publish(Float64(data=math.inf))
    plant.size.publish(Float64(data=-0.08))
    ros.spin_until(
        lambda: (
            {
                "refused.particle_size.not_finite",
                "refused.fill_ratio.not_finite",
                "refused.particle_size.negative",
            }
            <= set(values(plant.inputs_status()))
        ),
        awaiting="the feed values refused",
    )
    assert plant.events == []
    message = plant.inputs_status().message
    assert message.startswith("refused inputs: particle_size: particle_size nan")


def test_malformed_bytes_on_every_topic_it_decodes_are_refused_and_counted(
    ros: RosHarness, plant: Plant
) -> None:
    """The supervisor decodes what detection needs from the bytes it records: whatever they
    are, it survives them, counts each under its topic, and still warns of an overload.
    """
    for topic, kind in MALFORMED_TOPICS.items():
        publisher = plant.node.create_publisher(kind, topic, STREAM_QOS)
        ros.spin_until(lambda p=publisher: p.get_subscription_count() > 0, awaiting=topic)  # type: ignore[misc]
        key = f"refused.{plant.node.resolve_topic_name(topic)}.malformed"
        for count, (case, data) in enumerate(malformed_cases(kind).items(), start=1):
            publisher.publish(data)
            ros.spin_until(
                lambda k=key, n=count: values(plant.inputs_status()).get(k) == str(n),  # type: ignore[misc]
                awaiting=f"{case} on {topic} refused",
            )
    inputs = plant.inputs_status()
    assert inputs.level == b"\x01"
    for topic, kind in MALFORMED_TOPICS.items():
        assert f"{plant.node.resolve_topic_name(topic)}: " in inputs.message
        assert f"bytes are no {kind.__name__}" in inputs.message
    assert plant.overload_latency() >= DEBOUNCE_S - TIME_S_RESOLUTION


def test_a_daq_clock_stepping_back_is_followed_and_an_overload_after_it_is_an_error_at_once(
    ros: RosHarness, plant: Plant
) -> None:
    """Stamps step back 1.5 s (an NTP correction, inside the 2 s tolerance) and 300 N
    follows for 1.3 s: ERROR on the readings that make the new time base; nothing refused.
    """
    plant.live_force = PREDICTED_N
    ros.spin_until(lambda: len(plant.live_stamps) > 20, awaiting="readings")
    plant.live_stamps.clear()
    plant.stamp_offset_ns = -1_500_000_000
    plant.live_force = 300.0
    ros.spin_until(lambda: bool(plant.opened("absolute_limit")), awaiting="the ERROR")
    opened_at = float(values(plant.opened("absolute_limit")[0])["time_s"])
    # on one of the readings that made the new time base (time_s: to the µs)
    assert any(abs(opened_at - t / NS_PER_S) <= 1e-6 for t in plant.live_stamps[:STEP_READINGS]), (
        opened_at,
        plant.live_stamps[:STEP_READINGS],
    )
    plant.live_force = None
    ros.spin_until(
        lambda: "clock_steps.gauge_0" in values(plant.inputs_status()), awaiting="the step"
    )
    inputs = plant.inputs_status()
    assert not [key for key in values(inputs) if key.startswith("refused.")]
    assert values(inputs)["clock_steps.gauge_0"] == "1"
    ros.spin_until(
        lambda: any("gauge_0: its clock stepped back 1.4" in line for line in plant.logged),
        awaiting="the step logged (1.5 s less the 10 ms between two readings)",
    )
