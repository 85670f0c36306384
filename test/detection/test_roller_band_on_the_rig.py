"""The learned band on the simulated station as the strain_sensor runs it (the shipped
config/simulated_station.yaml's rig and signal chain, on simulated time): learned from half
an hour of normal running on changing feed, it holds at least 95 % of each roller's
patterns over an hour of another run (another seed, the feeds in another order).
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence

import numpy as np
import pytest
from station_recordings import Feed, rig_steps, shipped_station, supervisor_parameters

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.roller_band import (
    FeedPoint,
    RollerBand,
    fit_band,
    relative_forces,
)
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor

pytestmark = pytest.mark.unit

FEEDS = [(0.03, 50.0, 2.0), (0.03, 83.3, 2.0), (0.03, 110.0, 2.0), (0.03, 83.3, 1.6),
         (0.03, 83.3, 2.4), (0.03, 60.0, 1.8)]  # fmt: skip
"""Particle size (m), mass flow (kg/s), belt speed (m/s): 0.42 to 0.93 of the tube."""
HOLD_S = 100.0
SETTLED_S = 3.0
"""After a feed change: the filter's settling (1 s) and the station's 2 s window."""


def schedule(seconds: float, order: Sequence[int]) -> list[Feed]:
    cycle = [FEEDS[k] for k in order]
    return [(k * HOLD_S, *cycle[k % len(cycle)]) for k in range(round(seconds / HOLD_S))]


Samples = tuple[np.ndarray, list[FeedPoint], list[float]]


def rig_patterns(feeds: list[Feed], seconds: float, seed: int) -> Samples:
    """Each loaded pattern's relative forces, feed and median (N), settled after a change."""
    station = shipped_station()
    geometry = station.geometry()
    assert geometry is not None
    monitor = StationMonitor(station, geometry)
    relative: list[list[float]] = []
    points: list[FeedPoint] = []
    medians: list[float] = []
    changed, feed = 0.0, (0.0, 0.0, 0.0)
    due = 0.0
    for step in rig_steps(feeds, seconds, seed=seed):
        now = step.now_ns / NS_PER_S
        if step.feed != feed:
            changed, feed = now, step.feed
        output = step.output
        for row, time_ns in enumerate(output.times_ns.tolist()):
            for column, gauge in enumerate(geometry.gauges):
                monitor.take(gauge, float(output.force[row, column]), time_ns / NS_PER_S)
        while due <= now:
            pattern = monitor.pattern(due) if due - changed >= SETTLED_S else None
            if pattern is not None and monitor.judged(pattern):
                ratios = relative_forces(pattern.forces)
                assert ratios is not None
                relative.append(ratios)
                points.append(FeedPoint(step.fill_ratio, feed[2]))
                medians.append(statistics.median(pattern.forces))
            due = max(due, now - 1.0) + station.period
    return np.array(relative), points, medians


def held_shares(band: RollerBand, found: Samples) -> list[float]:
    relative, feeds, medians = found
    inside = np.zeros(band.rollers)
    for ratios, feed, median in zip(relative, feeds, medians, strict=True):
        assert band.outside(feed) == ""
        for k, interval in enumerate(band.intervals(feed, median)):
            inside[k] += interval.departure(float(ratios[k])) <= 1.0
    return list(inside / len(feeds))


def test_the_band_learned_on_a_normal_run_holds_95_percent_of_another_hours_patterns() -> None:
    learning = rig_patterns(schedule(1800.0, range(6)), 1800.0, seed=1)
    band = fit_band(*learning)
    held_out = rig_patterns(schedule(3600.0, [5, 3, 1, 4, 2, 0]), 3600.0, seed=2)
    shares = held_shares(band, held_out)
    print(f"held-out patterns {len(held_out[1])}; each roller's share inside its band (%):")
    print(" ".join(f"{100 * s:.1f}" for s in shares))
    assert min(shares) >= 0.95
    gauges = supervisor_parameters()["station.gauges"]
    overlap_roller = gauges.index("station_3_roller_1")
    x = np.array([1.0, 0.7, 2.0][: len(band.terms)])
    centre = float(x @ np.array(band.coefficients[overlap_roller]))
    assert centre == pytest.approx(1.05, abs=0.005)  # the overlap's 5 % on its roller
