"""``prediction_tolerance: auto``: the relative rule's tolerance is a measurement's 95 %
interval over the prediction of the same stamp, at least the floor; the floor while no
interval is heard; a fixed tolerance ignores intervals.
"""

from __future__ import annotations

import math

import pytest

from pipe_conveyor_monitor.detection.input_screen import ScreenLimits
from pipe_conveyor_monitor.detection.overload import (
    DetectionLimits,
    OverloadDetector,
    Rule,
)

pytestmark = pytest.mark.unit

T0 = 100.0
GAUGES = ScreenLimits(gauges=("gauge_0",), stamp_tolerance=2.0)
PREDICTED = 50.0


def detector(tolerance: float | str = "auto", floor: float = 0.05) -> OverloadDetector:
    limits = DetectionLimits(
        prediction_tolerance=tolerance, prediction_tolerance_floor=floor, debounce=0.5
    )
    watch = OverloadDetector(limits, start_time=T0, screen=GAUGES)
    watch.predict(PREDICTED, arrival=T0, stamp=T0)
    return watch


def opens_at(watch: OverloadDetector, ratio: float, start: float = 0.1) -> bool:
    """Whether a second of forces ``ratio`` times the prediction opens exceeds_prediction."""
    opened = []
    for k in range(10):
        t = T0 + start + 0.1 * k
        judged = watch.measure("gauge_0", ratio * PREDICTED, stamp=t, arrival=t)
        opened += [x for x in judged.transitions if x.incident.rule is Rule.EXCEEDS_PREDICTION]
    return bool(opened)


def test_auto_takes_a_measurements_interval_over_the_prediction_of_its_stamp() -> None:
    watch = detector()
    watch.prediction_interval(6.0, stamp=T0, arrival=T0 + 0.01)  # 6 N of 50 N: 0.12
    assert watch.prediction_tolerance() == pytest.approx(0.12)
    assert watch.interval_share() == pytest.approx(0.12)
    assert not opens_at(watch, 1.11)
    assert opens_at(watch, 1.13, start=1.2)


def test_an_interval_heard_before_its_prediction_is_taken_with_it() -> None:
    watch = detector()
    watch.prediction_interval(10.0, stamp=T0 + 1.0, arrival=T0 + 0.9)
    assert watch.prediction_tolerance() == 0.05  # not yet: its prediction is not here
    watch.predict(40.0, arrival=T0 + 1.0, stamp=T0 + 1.0)
    assert watch.prediction_tolerance() == pytest.approx(0.25)


def test_without_an_interval_auto_takes_the_floor_never_a_wider_guess() -> None:
    watch = detector(floor=0.05)
    assert watch.prediction_tolerance() == 0.05
    assert watch.interval_share() is None
    assert opens_at(watch, 1.06)


def test_an_interval_narrower_than_the_floor_gives_the_floor() -> None:
    watch = detector(floor=0.1)
    watch.prediction_interval(1.0, stamp=T0, arrival=T0)  # 0.02
    assert watch.interval_share() == pytest.approx(0.02)
    assert watch.prediction_tolerance() == 0.1


def test_an_interval_not_heard_again_within_the_stale_timeout_gives_way_to_the_floor() -> None:
    watch = detector()
    watch.prediction_interval(6.0, stamp=T0, arrival=T0)
    watch.tick(T0 + 1.9)
    assert watch.prediction_tolerance() == pytest.approx(0.12)
    watch.tick(T0 + 2.1)  # stale_timeout 2 s: the model stopped saying how sure it is
    assert watch.prediction_tolerance() == 0.05


@pytest.mark.parametrize("half_width", [math.nan, math.inf, -1.0])
def test_an_interval_that_is_no_half_width_is_refused_and_counted(half_width: float) -> None:
    watch = detector()
    watch.prediction_interval(6.0, stamp=T0, arrival=T0)
    judged = watch.prediction_interval(half_width, stamp=T0, arrival=T0 + 0.1)
    assert not judged.used
    assert watch.prediction_tolerance() == pytest.approx(0.12)
    assert "prediction_interval" in str(watch.screen.report(T0 + 0.1, 10.0).values)


def test_a_fixed_tolerance_ignores_intervals() -> None:
    watch = detector(tolerance=0.2)
    watch.prediction_interval(25.0, stamp=T0, arrival=T0)
    assert watch.prediction_tolerance() == 0.2
    assert opens_at(watch, 1.25)


def test_a_word_other_than_auto_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="prediction_tolerance must be a number or auto"):
        DetectionLimits(prediction_tolerance="automatic")
