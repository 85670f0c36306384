"""The model's health from feed, limits and defects, on explicit times (seconds)."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.core.feed import FeedQuantity
from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.feed_health import (
    FeedBounds,
    FeedHealth,
    FeedTracker,
)
from pipe_conveyor_monitor.physics.errors import NegativeRadicandError

pytestmark = pytest.mark.unit

HEALTH = FeedHealth(feed_timeout=5.0)
STUDY_TUBE = FeedBounds.of_tube(inner_diameter=0.25, bulk_density=1200.0)


def fed(size: float = 0.03, flow: float = 50.0, at: float = 100.0) -> FeedTracker:
    feed = FeedTracker(2.0, STUDY_TUBE)
    assert feed.accept(FeedQuantity.PARTICLE_SIZE, size, at)
    assert feed.accept(FeedQuantity.MASS_FLOW, flow, at)
    return feed


def test_it_fails_closed_until_size_and_mass_flow_have_arrived() -> None:
    feed = FeedTracker(2.0, STUDY_TUBE)
    report = HEALTH.assess(feed, 0.0, fill_ratio=None, defect=None)
    assert report.level is Level.ERROR
    assert report.message == "no feed yet (feed/particle_size, feed/mass_flow)"
    feed.accept(FeedQuantity.MASS_FLOW, 50.0, 1.0)
    assert HEALTH.assess(feed, 1.0, fill_ratio=0.4, defect=None).message == (
        "no feed yet (feed/particle_size)"
    )


def test_a_complete_fresh_feed_inside_the_limits_is_ok() -> None:
    report = HEALTH.assess(fed(), 101.0, fill_ratio=0.4, defect=None)
    assert report.level is Level.OK
    assert report.values["particle_size_m"] == "0.03"
    assert report.values["belt_speed_measured"] == "false"


def test_an_overfed_tube_and_oversize_lumps_are_not_the_models_to_judge() -> None:
    """The supervisor owns the feed limits; the model reports the values it predicts from."""
    report = HEALTH.assess(fed(size=0.08), 101.0, fill_ratio=1.41, defect=None)
    assert report.level is Level.OK
    assert (report.values["particle_size_m"], report.values["fill_ratio"]) == ("0.08", "1.41")


def test_a_feed_silent_for_longer_than_the_timeout_is_stale() -> None:
    feed = fed(at=100.0)
    assert HEALTH.assess(feed, 105.0, fill_ratio=0.4, defect=None).level is Level.OK
    report = HEALTH.assess(feed, 105.5, fill_ratio=0.4, defect=None)
    assert report.level is Level.STALE
    assert report.message == (
        "no prediction: feed/particle_size, feed/mass_flow stopped; the oldest 5.5 s ago "
        "(timeout 5 s)"
    )


def test_a_measured_belt_speed_replaces_the_default_and_must_stay_fresh() -> None:
    feed = fed(at=100.0)
    feed.accept(FeedQuantity.BELT_SPEED, 1.5, 90.0)
    assert feed.belt_speed == 1.5
    assert HEALTH.assess(feed, 101.0, fill_ratio=0.4, defect=None).level is Level.STALE


def test_a_defect_is_an_error_named_by_its_class() -> None:
    defect = NegativeRadicandError("eq. 2 radicand f2^2 - f1^2 is negative")
    report = HEALTH.assess(fed(), 101.0, fill_ratio=0.4, defect=defect)
    assert report.level is Level.ERROR
    assert report.message == "NegativeRadicandError: eq. 2 radicand f2^2 - f1^2 is negative"


@pytest.mark.parametrize(
    ("source", "value", "error"),
    [
        (FeedQuantity.PARTICLE_SIZE, float("nan"), "NonFiniteInputError"),
        (FeedQuantity.PARTICLE_SIZE, 0.0, "NonPhysicalInputError"),
        (FeedQuantity.MASS_FLOW, -3.0, "NonPhysicalInputError"),
        (FeedQuantity.BELT_SPEED, float("inf"), "NonFiniteInputError"),
    ],
)
def test_a_non_physical_input_is_dropped_counted_and_warned_about(
    source: FeedQuantity, value: float, error: str
) -> None:
    feed = fed(at=100.0)
    before = feed.value(source)  # the size or flow fed at 100 s; no belt speed was measured
    assert not feed.accept(source, value, 101.0)
    assert feed.value(source) == before  # the last good value stays, the bad one is not stored
    report = HEALTH.assess(feed, 102.0, fill_ratio=0.4, defect=None)
    assert report.level is Level.WARN
    assert report.message.startswith(f"dropped input ({error}: {source.topic} must ")
    assert report.values["dropped_inputs"] == "1"
    # the warning clears once the feed timeout has passed without further drops
    feed.accept(FeedQuantity.PARTICLE_SIZE, 0.03, 106.5)
    feed.accept(FeedQuantity.MASS_FLOW, 50.0, 106.5)
    assert HEALTH.assess(feed, 106.5, fill_ratio=0.4, defect=None).level is Level.OK


def test_the_plausible_mass_flow_is_ten_full_tubes_at_the_fastest_belt() -> None:
    """10 x 1200 kg/m^3 x 20 m/s x pi 0.25^2 / 4 m^2 = 11781 kg/s (42 000 t/h)."""
    assert STUDY_TUBE.max_mass_flow == pytest.approx(11780.97, rel=1e-6)
    assert STUDY_TUBE.max_particle_size == 0.25


@pytest.mark.parametrize(
    ("source", "value", "message"),
    [
        (FeedQuantity.PARTICLE_SIZE, 1e308, "feed/particle_size must lie in (0, 0.25) m"),
        (FeedQuantity.PARTICLE_SIZE, 0.25, "below the tube's inner diameter"),
        (FeedQuantity.MASS_FLOW, 1e308, "feed/mass_flow must lie in [0, 11781] kg/s"),
        (FeedQuantity.BELT_SPEED, 1e308, "belt/speed must lie in [0.01, 20] m/s"),
        (FeedQuantity.BELT_SPEED, 1e-300, "belt/speed must lie in [0.01, 20] m/s, got 1e-300"),
    ],
)
def test_an_implausible_feed_value_is_dropped_with_its_bounds_named(
    source: FeedQuantity, value: float, message: str
) -> None:
    feed = fed(at=100.0)
    assert not feed.accept(source, value, 101.0)
    assert feed.last_rejection is not None
    assert feed.last_rejection.startswith("NonPhysicalInputError: ")
    assert message in feed.last_rejection
    assert len(feed.last_rejection) < 200  # bounded, whatever the value
