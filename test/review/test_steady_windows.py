"""Steady windows, the calibration points of a recording: the feed held for steady_for
seconds with no incident open, the mean of the measurements after settle, one point per
gauge; a change of feed or an incident ends a window.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from pipe_conveyor_monitor.review.steady_windows import WindowSettings, steady_windows
from pipe_conveyor_monitor.review.streams import Sample, Signal

pytestmark = pytest.mark.unit

SETTINGS = WindowSettings(steady_for=3.0, settle=1.0, tolerance=0.02, end_margin=0.2)
RATE_HZ = 100


def feed(at_s: float, size: float, flow: float = 40.0) -> list[Sample]:
    return [
        Sample(Signal.PARTICLE_SIZE, "", at_s, at_s, size),
        Sample(Signal.MASS_FLOW, "", at_s, at_s, flow),
    ]


def forces(start_s: float, end_s: float, force: float, gauge: str = "gauge_0") -> list[Sample]:
    count = round((end_s - start_s) * RATE_HZ)
    return [
        Sample(Signal.MEASURED, gauge, t, t, force)
        for t in (start_s + k / RATE_HZ for k in range(count))
    ]


def event(at_s: float, state: str) -> Sample:
    return Sample(Signal.EVENT, "gauge_0", at_s, at_s, 0.0, "", "exceeds_prediction", state)


def in_order(*groups: list[Sample]) -> list[Sample]:
    return sorted((s for g in groups for s in g), key=lambda s: s.received_s)


def test_each_held_feed_is_one_point_with_the_mean_after_settling() -> None:
    samples = in_order(
        feed(0.0, 0.01),
        forces(0.0, 1.0, 100.0),  # settling: left out
        forces(1.0, 4.0, 8.0),
        feed(4.0, 0.02),
        forces(4.0, 8.0, 12.0),
        feed(8.0, 0.02),  # the same feed again: the window goes on
    )
    windows = steady_windows(samples, SETTINGS)
    assert [(w.start_s, w.point.particle_size, w.point.mass_flow) for w in windows] == [
        (0.0, 0.01, 40.0),
        (4.0, 0.02, 40.0),
    ]
    assert [w.point.lateral_force for w in windows] == pytest.approx([8.0, 12.0])
    assert windows[0].end_s == 4.0
    assert windows[0].samples == round((4.0 - 0.2 - 1.0) * RATE_HZ)


def test_a_feed_held_too_briefly_or_drifting_makes_no_point() -> None:
    samples = in_order(
        feed(0.0, 0.01),
        forces(0.0, 2.0, 8.0),
        feed(2.0, 0.02),  # after 2 s < steady_for
        forces(2.0, 6.0, 12.0),
        feed(3.0, 0.02 * 1.03),  # drifted 3 % > tolerance
        forces(6.0, 6.5, 12.0),
    )
    windows = steady_windows(samples, SETTINGS)
    assert [w.point.particle_size for w in windows] == [pytest.approx(0.0206)]
    assert windows[0].start_s == 3.0


def test_an_open_incident_ends_the_window_and_none_starts_until_it_clears() -> None:
    samples = in_order(
        feed(0.0, 0.03),
        forces(0.0, 10.0, 14.0),
        [event(4.0, "opened"), event(6.0, "cleared")],
        feed(9.0, 0.03),
    )
    windows = steady_windows(samples, SETTINGS)
    assert [(w.start_s, w.end_s) for w in windows] == [(0.0, 4.0), (6.0, pytest.approx(9.99))]


def test_each_gauge_is_a_point_and_belt_speed_is_taken_when_published() -> None:
    samples = in_order(
        feed(0.0, 0.03),
        [Sample(Signal.BELT_SPEED, "", 0.0, 0.0, 2.5)],
        forces(0.0, 4.0, 14.0, "gauge_0"),
        forces(0.0, 4.0, 15.0, "gauge_1"),
    )
    windows = steady_windows(samples, SETTINGS)
    assert [(w.gauge, w.point.belt_speed) for w in windows] == [("gauge_0", 2.5), ("gauge_1", 2.5)]
    assert [w.point.lateral_force for w in windows] == pytest.approx([14.0, 15.0])


def test_without_a_mass_flow_there_is_no_window() -> None:
    samples = in_order([Sample(Signal.PARTICLE_SIZE, "", 0.0, 0.0, 0.03)], forces(0.0, 5.0, 14.0))
    assert steady_windows(samples, SETTINGS) == []


def test_with_a_ripple_period_the_mean_is_over_whole_periods_and_the_ripple_cancels() -> None:
    ripple = [
        Sample(
            Signal.MEASURED, "gauge_0", t, t, 14.0 * (1.0 + 0.1 * math.sin(2 * math.pi * t / 0.5))
        )
        for t in (k / RATE_HZ for k in range(430))
    ]
    samples = in_order(feed(0.0, 0.03), ripple, feed(4.3, 0.04))
    plain, whole = (
        steady_windows(samples, dataclasses.replace(SETTINGS, ripple_period=period))[0]
        for period in (0.0, 0.5)
    )
    assert whole.samples == 300  # 1.0 s to 4.0 s: six periods of the 3.1 s kept
    assert whole.point.lateral_force == pytest.approx(14.0, rel=1e-9)
    assert abs(plain.point.lateral_force - 14.0) > 1e-3
