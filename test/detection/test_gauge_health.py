"""Per-gauge health: the level each situation gets, worst first."""

from __future__ import annotations

import numpy as np
import pytest

from pipe_conveyor_monitor.acquisition.signal_chain import ChainCounters
from pipe_conveyor_monitor.acquisition.tare_store import Zero
from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.gauge_health import (
    CounterWindow,
    GaugeLimits,
    GaugeWindow,
    SourceState,
    assess_gauge,
)

pytestmark = pytest.mark.unit

LIMITS = GaugeLimits(stale_timeout=1.0, max_dropped_fraction=0.01)
UP = SourceState(up=True, message="simulated rig", last_sample_time=10.0)
CLEAN = GaugeWindow(samples=1000, non_finite=0, saturated=0)
TARED = Zero(source="tared 2026-12-14T05:00:00Z (200 samples, deviation <= 1e-07)")


@pytest.mark.parametrize(
    ("source", "window", "now", "level", "message"),
    [
        (UP, CLEAN, 10.5, Level.OK, "measuring"),
        (
            SourceState(up=False, message="127.0.0.1:502 unit 1: refused", last_sample_time=10.0),
            CLEAN,
            10.5,
            Level.ERROR,
            "source down: 127.0.0.1:502 unit 1: refused",
        ),
        (
            SourceState(up=True, message="simulated rig", last_sample_time=None),
            CLEAN,
            10.5,
            Level.ERROR,
            "no samples yet",
        ),
        (UP, CLEAN, 11.5, Level.STALE, "no samples for 1.5 s (timeout 1 s)"),
        (
            UP,
            GaugeWindow(samples=1000, non_finite=0, saturated=3),
            10.5,
            Level.WARN,
            "3 saturated samples (reading at the converter's full scale)",
        ),
        (
            UP,
            GaugeWindow(samples=1000, non_finite=11, saturated=0),
            10.5,
            Level.WARN,
            "11 of 1000 samples dropped as non-finite",
        ),
        (UP, GaugeWindow(samples=1000, non_finite=10, saturated=0), 10.5, Level.OK, "measuring"),
    ],
)
def test_each_situation_has_its_level_and_message(
    source: SourceState, window: GaugeWindow, now: float, level: Level, message: str
) -> None:
    report = assess_gauge(source, window, now, LIMITS, TARED)
    assert (report.level, report.message) == (level, message)
    assert report.values["zero"] == TARED.source


def test_a_zero_in_doubt_is_a_warning_beside_the_others() -> None:
    untared = Zero(source="none", problem="not tared: strain_offsets are 0")
    report = assess_gauge(UP, CLEAN, 10.5, LIMITS, untared)
    assert (report.level, report.message) == (Level.WARN, "not tared: strain_offsets are 0")
    saturated = GaugeWindow(samples=1000, non_finite=0, saturated=3)
    report = assess_gauge(UP, saturated, 10.5, LIMITS, untared)
    assert report.message.endswith("; not tared: strain_offsets are 0")
    down = SourceState(up=False, message="refused", last_sample_time=10.0)
    assert assess_gauge(down, CLEAN, 10.5, LIMITS, untared).level is Level.ERROR


def test_windows_count_what_happened_since_the_previous_take() -> None:
    counters = ChainCounters(samples=100, non_finite=np.array([1, 0]), saturated=np.array([0, 4]))
    window = CounterWindow(2)
    assert window.take(counters)[1] == GaugeWindow(samples=100, non_finite=0, saturated=4)
    counters.samples = 250
    counters.non_finite = np.array([3, 0])
    assert window.peek(counters)[0] == GaugeWindow(samples=150, non_finite=2, saturated=0)
    window.take(counters)
    assert window.peek(counters)[0] == GaugeWindow(samples=0, non_finite=0, saturated=0)
