"""Overload rules on synthetic sequences with explicit times."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.input_screen import ScreenLimits
from pipe_conveyor_monitor.detection.overload import (
    DetectionLimits,
    OverloadDetector,
    Rule,
    Transition,
)

pytestmark = pytest.mark.unit

LIMITS = DetectionLimits(
    absolute_limit=100.0,
    prediction_tolerance=0.2,
    debounce=0.5,
    fill_ratio_limit=0.75,
    max_lump_size=0.05,
    stale_timeout=2.0,
    hysteresis=0.05,
)


T0 = 100.0  # s, the clock at the start (a stamp of 0 would be refused)
GAUGES = ScreenLimits(gauges=("gauge_0", "gauge_1"), stamp_tolerance=2.0)


def detector() -> OverloadDetector:
    watch = OverloadDetector(LIMITS, start_time=T0, screen=GAUGES)
    watch.predict(50.0, arrival=T0)
    return watch


def feed_forces(
    watch: OverloadDetector, forces: list[float], start: float = 0.0, step: float = 0.1
) -> list[Transition]:
    """Forces of gauge_0 stamped and received T0 + start, + step, ..."""
    transitions: list[Transition] = []
    for k, force in enumerate(forces):
        t = T0 + start + k * step
        transitions += watch.measure("gauge_0", force, stamp=t, arrival=t).transitions
    return transitions


def test_the_absolute_limit_is_an_error_at_once() -> None:
    watch = detector()
    (opened,) = feed_forces(watch, [90.0, 101.0])
    assert opened.opened
    assert (opened.incident.rule, opened.incident.level) == (Rule.ABSOLUTE_LIMIT, Level.ERROR)
    assert opened.time == pytest.approx(T0 + 0.1)
    assert watch.level() is Level.ERROR


def test_a_stale_prediction_never_hides_an_overload_and_is_at_least_a_warning() -> None:
    """Detection's parts roll up as ros/diagnostics' aggregator rolls them."""
    watch = OverloadDetector(LIMITS, start_time=T0, screen=GAUGES)
    t = T0 + 2.5
    for gauge in GAUGES.gauges:
        watch.measure(gauge, 10.0, stamp=t, arrival=t)
    watch.tick(t)  # no prediction for 2.5 s
    assert watch.part_levels() == {
        "gauge_0": Level.OK,
        "gauge_1": Level.OK,
        "prediction": Level.STALE,
    }
    assert watch.level() is Level.WARN  # stale among live parts
    watch.measure("gauge_0", 400.0, stamp=t + 0.1, arrival=t + 0.1)
    assert watch.part_levels()["gauge_0"] is Level.ERROR
    assert watch.level() is Level.ERROR  # never STALE over an ERROR
    watch.tick(t + 2.5)  # everything silent now; gauge_0's overload still open
    assert watch.part_levels() == {
        "gauge_0": Level.ERROR,
        "gauge_1": Level.STALE,
        "prediction": Level.STALE,
    }
    assert watch.level() is Level.ERROR


def test_exceeding_the_prediction_warns_only_after_the_debounce() -> None:
    watch = detector()
    # 61 N is 1.22 x the predicted 50 N: over the 1.2 limit from t = 0.2 s
    transitions = feed_forces(watch, [55.0, 58.0, 61.0, 61.0, 61.0, 61.0, 61.0, 62.0])
    (opened,) = transitions
    assert opened.incident.rule is Rule.EXCEEDS_PREDICTION
    assert opened.incident.start == pytest.approx(T0 + 0.2)
    assert opened.time == pytest.approx(T0 + 0.7)  # 0.2 s + 0.5 s debounce
    assert opened.incident.level is Level.WARN
    assert (opened.incident.measured, opened.incident.predicted) == (62.0, 50.0)


def test_a_spike_shorter_than_the_debounce_does_not_warn() -> None:
    watch = detector()
    assert feed_forces(watch, [55.0, 70.0, 70.0, 70.0, 55.0, 70.0, 55.0]) == []
    assert watch.level() is Level.OK


def test_clearing_needs_the_value_below_the_threshold_less_the_hysteresis() -> None:
    watch = detector()
    feed_forces(watch, [65.0] * 7)
    # threshold 1.2 x; clears below 1.2 x 0.95 = 1.14 x, i.e. 57 N
    assert feed_forces(watch, [59.0, 58.0, 57.5], start=1.0) == []
    (cleared,) = feed_forces(watch, [56.5], start=1.5)
    assert not cleared.opened
    assert cleared.incident.start == pytest.approx(T0)
    assert cleared.incident.end == T0 + 1.5
    assert cleared.incident.peak == pytest.approx(1.3)
    assert watch.open_incidents() == []
    assert [i.rule for i in watch.incidents] == [Rule.EXCEEDS_PREDICTION]


def test_the_peak_keeps_the_worst_ratio_with_its_forces() -> None:
    watch = detector()
    feed_forces(watch, [65.0] * 6 + [80.0, 70.0])
    (incident,) = watch.open_incidents()
    assert (incident.peak, incident.measured, incident.predicted) == (1.6, 80.0, 50.0)
    assert "measured 80.0 N is 1.60 x the predicted 50.0 N (limit 1.20 x)" in incident.describe()


def test_gauges_are_watched_apart() -> None:
    watch = detector()
    for k in range(8):
        t = T0 + k * 0.1
        watch.measure("gauge_0", 50.0, stamp=t, arrival=t)
        watch.measure("gauge_1", 70.0, stamp=t, arrival=t)
    assert [(i.rule, i.subject) for i in watch.open_incidents()] == [
        (Rule.EXCEEDS_PREDICTION, "gauge_1")
    ]


def test_overfeed_and_oversize_warn_at_once_and_clear_with_hysteresis() -> None:
    watch = detector()
    (overfeed,) = watch.fill_ratio(0.80, arrival=T0 + 1.0).transitions
    (oversize,) = watch.particle_size(0.08, arrival=T0 + 1.0).transitions
    assert {overfeed.incident.rule, oversize.incident.rule} == {Rule.OVERFEED, Rule.OVERSIZE}
    assert watch.fill_ratio(0.72, arrival=T0 + 2.0).transitions == []  # above 0.75 x 0.95 = 0.7125
    (cleared,) = watch.fill_ratio(0.70, arrival=T0 + 3.0).transitions
    assert cleared.incident.rule is Rule.OVERFEED
    assert "particle size 80 mm above 50 mm" in oversize.incident.describe()


def test_silence_is_stale_on_each_supervised_gauge_and_its_next_input_clears_it() -> None:
    watch = OverloadDetector(LIMITS, start_time=T0, screen=GAUGES)
    stale = watch.tick(T0 + 2.5).transitions
    assert {(t.incident.rule, t.incident.subject) for t in stale} == {
        (Rule.STALE_MEASUREMENT, "gauge_0"),
        (Rule.STALE_MEASUREMENT, "gauge_1"),
        (Rule.STALE_PREDICTION, "prediction"),
    }
    assert watch.level() is Level.STALE
    t = T0 + 3.0
    cleared = (
        watch.measure("gauge_0", 10.0, stamp=t, arrival=t).transitions
        + watch.predict(10.0, arrival=t).transitions
    )
    assert {(t.incident.rule, t.incident.subject) for t in cleared if not t.opened} == {
        (Rule.STALE_MEASUREMENT, "gauge_0"),
        (Rule.STALE_PREDICTION, "prediction"),
    }
    assert watch.tick(T0 + 4.0).transitions == []
    # both went quiet at 3 s: each is stale on its own subject at 5.1 s
    assert {
        (t.incident.rule, t.incident.subject, t.opened) for t in watch.tick(T0 + 5.1).transitions
    } == {
        (Rule.STALE_MEASUREMENT, "gauge_0", True),
        (Rule.STALE_PREDICTION, "prediction", True),
    }
    assert {i.subject for i in watch.open_incidents()} == {"gauge_0", "gauge_1", "prediction"}


def test_learning_gauges_the_measurement_is_stale_until_one_is_heard() -> None:
    watch = OverloadDetector(LIMITS, start_time=T0, screen=ScreenLimits(gauges=()))
    (stale,) = [
        t for t in watch.tick(T0 + 2.5).transitions if t.incident.rule is Rule.STALE_MEASUREMENT
    ]
    assert stale.incident.subject == "measurement"
    (cleared,) = watch.measure("roller_3", 10.0, stamp=T0 + 3.0, arrival=T0 + 3.0).transitions
    assert (cleared.opened, cleared.incident.subject) == (False, "measurement")
    assert watch.screen.supervised() == ("roller_3",)


def test_without_a_prediction_only_the_absolute_limit_applies() -> None:
    watch = OverloadDetector(LIMITS, start_time=T0, screen=GAUGES)
    assert feed_forces(watch, [90.0] * 10) == []
