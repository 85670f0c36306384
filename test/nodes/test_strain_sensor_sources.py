"""The strain_sensor node on real inputs: a Modbus TCP server on loopback, a TDMS file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from loopback import HOST, free_port
from modbus_server import LoopbackModbusServer
from model_probe import values
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from sensor_probe import SensorProbe, stamp_ns
from tdms_files import GROUP, write_recording

from pipe_conveyor_monitor.acquisition.tare_store import TareRecord, write_tare
from pipe_conveyor_monitor.core.levels import Level

pytestmark = pytest.mark.ros

READ_INPUT = 4
GAIN = 1.0e5  # N per unit strain, the default
FORCE_N = {
    -0.2: 40.016006,
    -0.25: 50.025013,
    -0.3: 60.036022,
    -0.5: 100.100100,
    -0.6: 120.144173,
    -0.9: 180.324584,
}
"""Steady readings (mV/V) as forces, by hand: Vr = reading x 1e-3, strain = -4 Vr / (2 (1 +
2 Vr)), F = 1e5 N x strain; e.g. -0.6 mV/V: 2.4e-3 / 1.9976 = 1.2014417e-3, 120.144173 N."""


def start_on_modbus(probe: SensorProbe, port: int) -> None:
    """The sensor on two gauges of a transmitter at ``port``, tared at zero, 200 Hz."""
    # a kept tare of zero: the bridge reads 0 with the belt empty (else: WARN not tared)
    zero = TareRecord(
        gauges=("gauge_0", "gauge_1"),
        offsets=(0.0, 0.0),
        deviations=(0.0, 0.0),
        samples=200,
        time_utc="2026-12-14T05:00:00Z",
    )
    write_tare(Path("state/tare_strain_sensor.yaml"), zero)
    probe.start(
        Parameter("source", value="modbus"),
        Parameter("gauges", value=["gauge_0", "gauge_1"]),
        Parameter("force_gains", value=[GAIN, GAIN]),
        Parameter("strain_offsets", value=[0.0, 0.0]),
        Parameter("modbus.host", value=HOST),
        Parameter("modbus.port", value=port),
        Parameter("modbus.addresses", value=[0, 1]),
        Parameter("modbus.scales", value=[1.0e-3, 1.0e-3]),  # counts of 1 uV/V
        Parameter("modbus.max_backoff", value=0.4),
        Parameter("sample_rate", value=200.0),
        Parameter("diagnostic_period", value=0.1),
    )


def test_modbus_readings_become_forces_and_the_node_rides_out_a_server_outage(
    ros: RosHarness,
) -> None:
    port = free_port()
    probe = SensorProbe(ros)
    start_on_modbus(probe, port)
    status = probe.wait_for_status("gauge_0", Level.ERROR, "source down")
    assert f"{HOST}:{port}" in status.message
    with LoopbackModbusServer(port) as server:
        server.set_registers(0, [65536 - 600, 65536 - 300])  # -0.6 and -0.3 mV/V
        probe.wait_for_status("gauge_0", Level.OK, "measuring")
        probe.wait_for_force_stamps(0.3)
        for frame, reading in (("gauge_0", -0.6), ("gauge_1", -0.3)):
            _, force = probe.force_series(frame)
            np.testing.assert_allclose(force, FORCE_N[reading], rtol=1e-8)

        server.stop()
        outage = probe.wait_for_status("gauge_1", Level.ERROR, "source down")
        assert "retrying" in outage.message
        server.start()
        server.set_registers(0, [65536 - 900, 65536 - 300])
        resumed_at = len(probe.statuses)
        probe.ros.spin_until(
            lambda: any(s.message == "measuring" for s in probe.statuses[resumed_at:]),
            awaiting="measuring again after the outage",
        )
        new = len(probe.forces)
        probe.ros.spin_until(lambda: len(probe.forces) > new + 20, awaiting="forces again")
        latest = [m for m in probe.forces[new:] if m.header.frame_id == "gauge_0"][-1]
        assert latest.wrench.force.x == pytest.approx(FORCE_N[-0.9], rel=1e-8)
        assert set(server.request_codes) == {READ_INPUT}


def test_a_bad_reply_from_the_transmitter_is_an_error_with_its_reason_and_never_a_force(
    ros: RosHarness,
) -> None:
    port = free_port()
    probe = SensorProbe(ros)
    with LoopbackModbusServer(port) as server:
        server.set_registers(0, [65536 - 600, 65536 - 300])  # -0.6 and -0.3 mV/V
        start_on_modbus(probe, port)
        probe.wait_for_status("gauge_0", Level.OK, "measuring")
        server.answer_badly("short", "wrong_function")
        for reason in ("reply of 1 registers to a read of 2", "reply with function code 3"):
            status = probe.wait_for_status("gauge_0", Level.ERROR, reason)
            assert status.message.startswith(f"source down: {HOST}:{port} unit 1: ")
        recovered_at = len(probe.statuses)
        probe.ros.spin_until(
            lambda: any(s.message == "measuring" for s in probe.statuses[recovered_at:]),
            awaiting="measuring again",
        )
        count = len(probe.forces)
        probe.ros.spin_until(lambda: len(probe.forces) > count + 20, awaiting="forces again")
    assert server.faulty_replies_sent == 2
    for frame, reading in (("gauge_0", -0.6), ("gauge_1", -0.3)):
        _, force = probe.force_series(frame)
        np.testing.assert_allclose(force, FORCE_N[reading], rtol=1e-8)  # never a bad reply's


def test_a_tdms_recording_replays_as_fast_as_possible_with_its_recorded_stamps(
    ros: RosHarness, tmp_path: Path
) -> None:
    start = np.datetime64("2026-03-04T05:06:07", "ns")
    rate = 1000
    level = np.r_[np.full(2 * rate, -0.2), np.full(2 * rate, -0.5)]  # mV/V, a step at 2 s
    path = write_recording(
        tmp_path / "incident.tdms",
        {"g0": level, "g1": level / 2.0},
        increment_s=1.0 / rate,
        start=start,
    )
    probe = SensorProbe(ros)
    probe.start(
        Parameter("source", value="tdms"),
        Parameter("gauges", value=["gauge_0", "gauge_1"]),
        Parameter("force_gains", value=[GAIN, GAIN]),
        Parameter("strain_offsets", value=[0.0, 0.0]),
        Parameter("tdms.path", value=str(path)),
        Parameter("tdms.group", value=GROUP),
        Parameter("tdms.channels", value=["g0", "g1"]),
        Parameter("tdms.realtime", value=False),
    )
    last_stamp = int(start.astype(np.int64)) + 3_990_000_000
    probe.ros.spin_until(
        lambda: sum(stamp_ns(m) == last_stamp for m in probe.forces) == 2,
        awaiting="the last sample of the recording on both gauges",
    )
    times, force = probe.force_series("gauge_0")
    _, force_1 = probe.force_series("gauge_1")
    origin = min(stamp_ns(m) for m in probe.forces)
    assert origin == int(start.astype(np.int64))
    steady_before = (times > 0.5) & (times < 2.0)
    steady_after = times > 2.5
    np.testing.assert_allclose(force[steady_before], FORCE_N[-0.2], rtol=1e-6)
    np.testing.assert_allclose(force[steady_after], FORCE_N[-0.5], rtol=1e-6)
    np.testing.assert_allclose(force_1[steady_after], FORCE_N[-0.25], rtol=1e-6)
    assert times[-1] == pytest.approx(3.99)
    assert len(times) == len(force_1) == 400  # every decimated sample, none lost
    finished = probe.wait_for_status("gauge_0", Level.STALE, "no samples for")
    assert values(finished)["source"] == ("replay of incident.tdms finished (4000 samples)")
