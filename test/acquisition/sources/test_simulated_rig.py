"""The simulated rig: the physics at the current feed, its ripple and pickup, and the events."""

from __future__ import annotations

import numpy as np
import pytest

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.signal_chain import ChainSettings, SignalChain
from pipe_conveyor_monitor.acquisition.sources.scenario import Scenario, scenario_from_mapping
from pipe_conveyor_monitor.acquisition.sources.simulated_rig import (
    PLANT_BIAS,
    RigSettings,
    SimulatedRig,
)
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.unit

MODEL = LateralForceModel(ModelParameters())
CALIBRATION = ForceCalibration(gains=(1.0e5, 1.0e5), offsets=(2.0e-5, -1.0e-5))
SETTINGS = RigSettings(calibration=CALIBRATION, seed=1)
SIZE, FLOW, SPEED = 0.03, 83.3, 2.0
SECOND_NS = NS_PER_S


def run(rig: SimulatedRig, seconds: float, step_s: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Read the rig every ``step_s`` for ``seconds``; all rows (times ns, ratio)."""
    blocks = [rig.read(round(k * step_s * SECOND_NS)) for k in range(round(seconds / step_s) + 1)]
    return np.concatenate([b.times_ns for b in blocks]), np.vstack([b.ratio for b in blocks])


def measured_force(rig: SimulatedRig, seconds: float) -> np.ndarray:
    chain = SignalChain(ChainSettings(), CALIBRATION, channels=2)
    times, ratio = run(rig, seconds)
    return chain.process(SampleBlock(times, ratio)).force


def fed_rig(scenario: Scenario | None = None) -> SimulatedRig:
    rig = SimulatedRig(SETTINGS, MODEL, scenario)
    rig.set_feed(SIZE, FLOW, SPEED)
    return rig


def test_rows_come_at_the_sample_rate_on_the_rigs_own_clock() -> None:
    times, ratio = run(fed_rig(), 2.0)
    assert ratio.shape == (2001, 2)
    np.testing.assert_array_equal(np.diff(times), 1_000_000)


def test_the_mean_force_is_the_plant_bias_times_the_model() -> None:
    expected = PLANT_BIAS * MODEL.predict(SIZE, FLOW, SPEED)
    force = measured_force(fed_rig(), 10.0)[100:]  # whole ripple periods after 1 s
    np.testing.assert_allclose(force[:-1].mean(axis=0), expected, rtol=2e-3)


def test_the_idler_ripple_is_at_belt_speed_over_idler_spacing() -> None:
    force = measured_force(fed_rig(), 10.0)[:1000, 0]
    spectrum = np.abs(np.fft.rfft(force - force.mean()))
    frequencies = np.fft.rfftfreq(force.size, d=0.01)
    assert frequencies[spectrum.argmax()] == pytest.approx(2.0)


def test_mains_pickup_is_on_the_bridge_output() -> None:
    _, ratio = run(fed_rig(), 2.0)
    spectrum = np.abs(np.fft.rfft(ratio[:2000, 0] - ratio[:2000, 0].mean()))
    frequencies = np.fft.rfftfreq(2000, d=0.001)
    assert frequencies[spectrum[20:].argmax() + 20] == pytest.approx(50.0)


def test_an_empty_belt_reads_the_gauges_zero_offsets() -> None:
    force = measured_force(SimulatedRig(SETTINGS, MODEL), 2.0)
    np.testing.assert_allclose(force.mean(axis=0), 0.0, atol=0.05)


def test_events_shape_the_signal_at_their_times_and_gauges() -> None:
    scenario = scenario_from_mapping(
        {
            "duration": 5.0,
            "events": [
                {"kind": "lump", "start": 1.0, "duration": 1.0, "force": 40.0, "gauges": [1]},
                {"kind": "dropout", "start": 2.5, "duration": 0.5},
                {"kind": "nan_burst", "start": 3.2, "duration": 0.1, "gauges": [0]},
                {"kind": "saturation", "start": 4.0, "duration": 0.2, "gauges": [1]},
            ],
        }
    )
    times, ratio = run(fed_rig(scenario), 5.0)
    seconds = times / SECOND_NS
    assert not ((seconds >= 2.5) & (seconds < 3.0)).any()
    burst = (seconds >= 3.2) & (seconds < 3.2 + 0.1)
    assert np.isnan(ratio[burst, 0]).all()
    assert np.isfinite(ratio[~burst]).all()
    saturated = (seconds >= 4.0) & (seconds < 4.0 + 0.2)
    np.testing.assert_array_equal(np.abs(ratio[saturated, 1]), SETTINGS.full_scale_ratio)
    # two whole ripple periods before the lump and during it
    strain = SETTINGS.bridge.strain(ratio)
    before = strain[seconds < 1.0].mean(axis=0)
    during = strain[(seconds >= 1.0) & (seconds < 2.0)].mean(axis=0)
    np.testing.assert_allclose((during - before) * CALIBRATION.gains, [0.0, 40.0], atol=0.5)


def test_after_a_long_stall_it_skips_ahead_rather_than_flooding() -> None:
    rig = fed_rig()
    rig.read(0)
    block = rig.read(30 * SECOND_NS)
    assert len(block) == 1000
    assert block.times_ns[-1] == 30 * SECOND_NS


def test_an_event_on_a_gauge_the_rig_lacks_is_a_config_error() -> None:
    scenario = scenario_from_mapping(
        {
            "duration": 1.0,
            "events": [{"kind": "nan_burst", "start": 0, "duration": 1, "gauges": [2]}],
        }
    )
    with pytest.raises(SourceConfigError, match="names gauges"):
        SimulatedRig(SETTINGS, MODEL, scenario)
