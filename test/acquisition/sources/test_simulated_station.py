"""The simulated rig as a six-roller station: each roller's forming force and its share of
the material, the overlap on its roller, and the station's scenario events (the overlap
turning, a misset roller, an eccentric fill, a gauge's zero drifting), read back through
the signal chain and the station pattern.
"""

from __future__ import annotations

import math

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
from pipe_conveyor_monitor.detection.station_pattern import (
    StationGeometry,
    angle_difference,
    station_pattern,
)
from pipe_conveyor_monitor.physics.idler_ring import IdlerRing
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.unit

MODEL = LateralForceModel(ModelParameters())
FORMING = (30.0, 25.0, 20.0, 22.0, 27.0, 31.0)
CALIBRATION = ForceCalibration.uniform(6, 1.0e5)
RING = IdlerRing.evenly_spaced(FORMING, overlap_gain=0.2, overlap_angle=0.0)
SETTINGS = RigSettings(calibration=CALIBRATION, ring=RING, ripple_fraction=0.0, seed=3)
GEOMETRY = StationGeometry.evenly_spaced("station_3", [f"roller_{k}" for k in range(1, 7)])
SIZE, FLOW, SPEED = 0.03, 83.3, 2.0
MATERIAL = PLANT_BIAS * float(MODEL.predict(SIZE, FLOW, SPEED))


class Run:
    """The chain's forces (N, rows x rollers) over a run of the rig, by time."""

    def __init__(self, times_ns: np.ndarray, force: np.ndarray) -> None:
        self.times_s = times_ns / NS_PER_S
        self.force = force

    def around(self, second: float, half_width_s: float = 0.1) -> np.ndarray:
        """The mean force of each roller within ``half_width_s`` of ``second``."""
        near = np.abs(self.times_s - second) <= half_width_s
        assert near.sum() >= 10
        mean: np.ndarray = self.force[near].mean(axis=0)
        return mean

    def change(self, before: float, after: float) -> np.ndarray:
        """Each roller's mean force around ``after`` less its mean around ``before``."""
        difference: np.ndarray = self.around(after) - self.around(before)
        return difference


def forces(scenario: Scenario | None, seconds: float, *, fed: bool = True) -> Run:
    """The chain's forces over ``seconds`` of the rig."""
    rig = SimulatedRig(SETTINGS, MODEL, scenario)
    if fed:
        rig.set_feed(SIZE, FLOW, SPEED)
    blocks = [rig.read(round(k * 0.05 * NS_PER_S)) for k in range(round(seconds / 0.05) + 1)]
    chain = SignalChain(ChainSettings(), CALIBRATION, channels=6)
    block = SampleBlock(
        np.concatenate([b.times_ns for b in blocks]), np.vstack([b.ratio for b in blocks])
    )
    output = chain.process(block)
    return Run(output.times_ns - output.times_ns[0], output.force)


def scenario(*events: dict[str, object]) -> Scenario:
    return scenario_from_mapping({"duration": 3600.0, "events": list(events)})


def overlap_at(mean: np.ndarray) -> float:
    """The overlap angle the station pattern reads from the rollers' forces (rad)."""
    angle = station_pattern(GEOMETRY, list(mean), list(FORMING)).overlap_angle
    assert angle is not None
    return angle


def test_each_roller_carries_its_forming_force_the_material_and_the_overlap_on_its_own() -> None:
    loaded = forces(None, 3.0).around(2.0, 0.5)  # after the filter settles
    expected = np.asarray(FORMING) + MATERIAL * (1.0 + 0.2 * (np.arange(6) == 0))
    np.testing.assert_allclose(loaded, expected, rtol=2e-3)
    empty = forces(None, 3.0, fed=False).around(2.0, 0.5)  # what tare sees: forming alone
    np.testing.assert_allclose(empty, FORMING, rtol=2e-3)


def test_the_overlap_turns_at_the_scenarios_rate_and_stays_where_it_got_to() -> None:
    rate = math.radians(45.0) / 10.0  # 45 degrees over the event's 10 s
    turning = scenario({"kind": "overlap_rotation", "start": 1.0, "duration": 10.0, "rate": rate})
    run = forces(turning, 14.0)
    for second, degrees in ((0.75, 0.0), (6.0, 22.5), (13.5, 45.0)):
        read = math.degrees(angle_difference(overlap_at(run.around(second, 0.25)), 0.0))
        assert read == pytest.approx(degrees, abs=2.5), second


def test_a_misset_roller_presses_more_and_the_one_opposite_less() -> None:
    misset = scenario(
        {"kind": "misset_roller", "start": 1.0, "duration": 2.0, "force": 15.0, "gauges": [1]}
    )
    change = forces(misset, 3.0).change(0.8, 2.8)
    np.testing.assert_allclose(change, [0.0, 15.0, 0.0, 0.0, -15.0, 0.0], atol=0.3)


def test_an_eccentric_fill_presses_harder_towards_its_angle() -> None:
    fill = scenario(
        {"kind": "eccentric_fill", "start": 1.0, "duration": 2.0, "factor": 0.3, "angle": math.pi}
    )
    change = forces(fill, 3.0).change(0.8, 2.8)
    assert change[3] == pytest.approx(0.3 * MATERIAL, rel=0.02)
    assert change[0] == pytest.approx(-0.3 * MATERIAL * 1.2, rel=0.02)  # its overlap too


def test_a_drifting_zero_moves_one_gauge_whatever_the_load() -> None:
    drift = scenario(
        {"kind": "zero_drift", "start": 0.0, "duration": 3600.0, "rate": 1.0e-6, "gauges": [2]}
    )
    for fed in (True, False):
        change = forces(drift, 3.0, fed=fed).change(0.8, 2.8)
        # 2 s of 1e-6 strain per s on a gauge of 1e5 N per unit strain: 0.2 N
        np.testing.assert_allclose(change, [0, 0, 0.2, 0, 0, 0], atol=0.04)


def test_station_events_without_a_station_and_a_ring_of_other_size_are_refused() -> None:
    turning = scenario({"kind": "overlap_rotation", "start": 0.0, "duration": 1.0, "rate": 0.1})
    with pytest.raises(SourceConfigError, match="acts on a station"):
        SimulatedRig(RigSettings(calibration=CALIBRATION), MODEL, turning)
    with pytest.raises(SourceConfigError, match="6 rollers"):
        SimulatedRig(RigSettings(ring=RING), MODEL)
