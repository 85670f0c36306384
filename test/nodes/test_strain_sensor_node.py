"""The strain_sensor node on the simulated rig, in an rclpy executor: what it measures,
how it reports each gauge, the tare service, and live parameter changes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from malformed_messages import malformed_cases
from model_probe import values
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_rosout_default
from ros_harness import RosHarness
from sensor_probe import SensorProbe, stamp_ns
from std_msgs.msg import Float64
from tdms_files import write_recording

from pipe_conveyor_monitor.acquisition.sources.simulated_rig import PLANT_BIAS
from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.ros

SIZE, FLOW = 0.03, 83.3
PLANT_FORCE = PLANT_BIAS * float(LateralForceModel(ModelParameters()).predict(SIZE, FLOW, 2.0))
TWO_GAUGES: list[Parameter[Any]] = [
    Parameter("gauges", value=["gauge_a", "gauge_b"]),
    Parameter("force_gains", value=[1.0e5, 2.0e5]),
    Parameter("strain_offsets", value=[3.0e-5, 3.0e-5]),  # the rig's true zero: already tared
    Parameter("diagnostic_period", value=0.1),
]


def scenario(tmp_path: Path, events: list[dict[str, Any]]) -> Parameter[Any]:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump({"duration": 60.0, "events": events}), encoding="utf-8")
    return Parameter("simulated.scenario", value=str(path))


def window_mean(times: np.ndarray, values: np.ndarray, start: float, stop: float) -> float:
    return float(values[(times >= start) & (times < stop)].mean())


def test_it_measures_the_plant_force_per_gauge_stamped_at_acquisition(
    ros: RosHarness, tmp_path: Path
) -> None:
    lump = {"kind": "lump", "start": 1.0, "duration": 1.0, "force": 40.0, "gauges": [1]}
    probe = SensorProbe(ros)
    probe.start(*TWO_GAUGES, scenario(tmp_path, [lump]), feed=(SIZE, FLOW))
    probe.wait_for_force_stamps(2.0)
    for frame, lump_force in (("gauge_a", 0.0), ("gauge_b", 40.0)):
        times, force = probe.force_series(frame)
        np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-9)  # 100 Hz, sample stamps
        # one whole 2 Hz idler ripple period before the lump and one during it
        assert window_mean(times, force, 0.5, 1.0) == pytest.approx(PLANT_FORCE, rel=0.01)
        assert window_mean(times, force, 1.5, 2.0) == pytest.approx(
            PLANT_FORCE + lump_force, rel=0.01
        )
        assert np.ptp(force[(times >= 0.5) & (times < 1.0)]) == pytest.approx(
            0.2 * PLANT_FORCE, rel=0.05
        )  # the ripple passes the 20 Hz filter: +/- 10 % of the force
    strains = [m for m in probe.strains if m.header.frame_id == "gauge_b"]
    assert strains[-1].vector.x == pytest.approx(
        [m for m in probe.forces if m.header.frame_id == "gauge_b"][-1].wrench.force.x / 2.0e5
        + 3.0e-5,
        rel=1e-9,
    )


def test_each_gauge_reports_nan_bursts_saturation_and_dropouts(
    ros: RosHarness, tmp_path: Path
) -> None:
    events = [
        {"kind": "nan_burst", "start": 0.3, "duration": 0.2, "gauges": [0]},
        {"kind": "saturation", "start": 0.6, "duration": 0.2, "gauges": [1]},
        {"kind": "dropout", "start": 1.0, "duration": 0.5},
    ]
    probe = SensorProbe(ros)
    probe.start(
        *TWO_GAUGES,
        scenario(tmp_path, events),
        Parameter("stale_timeout", value=0.25),
        feed=(SIZE, FLOW),
    )
    probe.wait_for_force_stamps(1.8)
    times_a, _ = probe.force_series("gauge_a")
    times_b, _ = probe.force_series("gauge_b")
    # nothing held or made up is published for the gauge whose converter gave NaN
    assert not ((times_a >= 0.3 + 1e-6) & (times_a < 0.5 - 1e-6)).any()
    assert ((times_b >= 0.3) & (times_b < 0.5)).sum() == 20
    # no samples at all during the dropout
    assert not ((times_b > 1.0 + 1e-6) & (times_b < 1.5 - 1e-6)).any()
    dropped = probe.wait_for_status("gauge_a", Level.WARN, "dropped as non-finite")
    assert int(values(dropped)["non_finite_samples"]) > 0
    probe.wait_for_status("gauge_b", Level.WARN, "saturated samples")
    probe.wait_for_status("gauge_a", Level.STALE, "no samples for")
    probe.wait_for_status("gauge_b", Level.STALE, "no samples for")
    recovered_at = len(probe.statuses)

    def recovered() -> list[DiagnosticStatus]:
        return [s for s in probe.statuses[recovered_at:] if s.level == bytes([int(Level.OK)])]

    probe.ros.spin_until(lambda: bool(recovered()), awaiting="OK again after the dropout")
    # the filter started afresh after the gap, once: the dropout was the only one
    assert values(recovered()[0])["filter_restarts"] == "1"


def test_tare_zeroes_an_empty_belt_and_refuses_a_loaded_one(ros: RosHarness) -> None:
    probe = SensorProbe(ros)
    sensor = probe.start(Parameter("tare_window", value=0.3))
    probe.wait_for_force_stamps(0.5)
    assert probe.forces[-1].wrench.force.x == pytest.approx(3.0, abs=0.3)  # 3e-5 x 1e5 N
    response = probe.tare()
    assert response.success, response.message
    assert "strain_offsets = [" in response.message
    np.testing.assert_allclose(sensor.get_parameter("strain_offsets").value, [3.0e-5], rtol=0.01)
    # forces acquired after the answer (those before it may still be on their way)
    answered_ns = probe.node.get_clock().now().nanoseconds

    def after_the_tare() -> list[float]:
        return [m.wrench.force.x for m in probe.forces if stamp_ns(m) > answered_ns]

    probe.ros.spin_until(lambda: len(after_the_tare()) > 20, awaiting="tared forces")
    assert np.abs(np.array(after_the_tare())).max() < 0.3
    probe.feed(SIZE, FLOW)
    probe.ros.spin_until(lambda: probe.forces[-1].wrench.force.x > 20.0, awaiting="the belt loaded")
    loaded_at = len(probe.forces)
    probe.ros.spin_until(lambda: len(probe.forces) > loaded_at + 30, awaiting="a loaded window")
    refused = probe.tare()
    assert not refused.success
    assert "not steady" in refused.message


def test_a_cut_off_at_nyquist_is_refused_and_a_new_one_redesigns_the_filter(
    ros: RosHarness,
) -> None:
    probe = SensorProbe(ros)
    probe.start(feed=(SIZE, FLOW))
    client = AsyncParameterClient(probe.node, "/strain_sensor")
    ros.spin_until(client.services_are_ready, awaiting="the parameter services")
    # the last of 2 s: clear of the start, where the feed may reach the rig after its first
    # rows on a loaded machine (a step there would read as ripple)
    probe.wait_for_force_stamps(2.0)

    def set_cutoff(hz: float) -> Any:
        future = client.set_parameters([Parameter("cutoff_frequency", value=hz)])
        ros.spin_until(future.done, awaiting="set_parameters")
        return future.result().results[0]  # type: ignore[union-attr]

    refused = set_cutoff(500.0)
    assert not refused.successful
    assert "below the Nyquist frequency of 1000 Hz sampling" in refused.reason
    last_second = [m for m in probe.forces if stamp_ns(probe.forces[-1]) - stamp_ns(m) < NS_PER_S]
    assert ripple_amplitude(last_second) == pytest.approx(0.1 * PLANT_FORCE, rel=0.05)
    assert set_cutoff(1.0).successful
    changed_at = stamp_ns(probe.forces[-1])
    probe.ros.spin_until(
        lambda: stamp_ns(probe.forces[-1]) - changed_at > 3 * NS_PER_S,
        awaiting="3 s of the new filter",
    )
    settled = [m for m in probe.forces if 2 * NS_PER_S < stamp_ns(m) - changed_at <= 3 * NS_PER_S]
    # |H(2 Hz)| of a 4th-order Butterworth at 1 Hz: 1 / sqrt(1 + 2^8) = 0.0624
    assert ripple_amplitude(settled) / (0.1 * PLANT_FORCE) == pytest.approx(0.0624, abs=0.01)


def ripple_amplitude(forces: list[WrenchStamped]) -> float:
    """Amplitude (N) of the 2 Hz idler ripple: a least-squares fit of a mean and a 2 Hz sine
    at the messages' stamps, true whichever messages a best-effort subscriber missed.
    """
    times = np.array([stamp_ns(m) for m in forces]) / NS_PER_S
    force = np.array([m.wrench.force.x for m in forces])
    phase = 2.0 * np.pi * 2.0 * (times - times[0])
    basis = np.column_stack([np.ones_like(phase), np.cos(phase), np.sin(phase)])
    (_, cosine, sine), *_ = np.linalg.lstsq(basis, force, rcond=None)
    return float(np.hypot(cosine, sine))


@pytest.mark.parametrize(
    ("overrides", "reason"),
    [
        (
            [Parameter("tdms.path", value="/nonexistent/incident.tdms")],
            "SourceConfigError: cannot open TDMS file",
        ),
        (
            [Parameter("sample_rate", value=250.0)],  # the file states none: this is its rate
            "ChainSettingsError: publish rate 100 Hz must divide the sample rate 250 Hz",
        ),
    ],
)
def test_a_source_that_cannot_start_is_an_error_and_the_node_stays_up(
    ros: RosHarness, tmp_path: Path, overrides: list[Parameter[Any]], reason: str
) -> None:
    recording = write_recording(tmp_path / "bare.tdms", {"g0": np.zeros(500)}, increment_s=None)
    probe = SensorProbe(ros)
    logged: list[str] = []
    probe.node.create_subscription(
        Log, "/rosout", lambda m: logged.append(m.msg), qos_profile_rosout_default
    )
    probe.start(
        Parameter("source", value="tdms"),
        Parameter("tdms.path", value=str(recording)),
        Parameter("diagnostic_period", value=0.1),
        *overrides,
    )
    status = probe.wait_for_status("gauge_0", Level.ERROR, "source down: ")
    assert status.message.startswith(f"source down: {reason}")
    reports = len(probe.statuses)
    ros.spin_until(lambda: len(probe.statuses) > reports + 3, awaiting="more periodic reports")
    # the cause is in the log too, once (not on every report)
    assert [m for m in logged if "gauge gauge_0: ERROR: source down" in m] == [
        f"gauge gauge_0: ERROR: {status.message}"
    ]


def test_bytes_that_are_no_feed_value_are_counted_and_the_rig_goes_on(ros: RosHarness) -> None:
    probe = SensorProbe(ros)
    probe.start(*TWO_GAUGES, feed=(SIZE, FLOW))
    probe.wait_for_force_stamps(0.2)
    attacker = ros.node("attacker")
    publishers = [
        attacker.create_publisher(Float64, topic, STREAM_QOS)
        for topic in ("feed/particle_size", "feed/mass_flow")
    ]
    ros.spin_until(
        lambda: all(p.get_subscription_count() > 0 for p in publishers), awaiting="the sensor"
    )
    cases = malformed_cases(Float64)
    for publisher in publishers:
        for data in cases.values():
            publisher.publish(data)
    ros.spin_until(
        lambda: values(probe.statuses[-1]).get("dropped_feed_inputs") == str(2 * len(cases)),
        awaiting="the malformed feed counted",
    )
    before = len(probe.forces)
    ros.spin_until(lambda: len(probe.forces) > before + 50, awaiting="forces still measured")
