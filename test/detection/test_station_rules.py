"""A station's rules on its rollers' forces as the ring's physics gives them (forming forces
tared away, noise on every reading): each fault raises exactly its rule on its station, the
overlap turning past the limit raises belt_rotation within the debounce and the pattern's
window, a misset roller or an eccentric fill raises station_imbalance naming the roller, and
neither these nor a normal run nor a gauge's slow drift raise belt_rotation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from station_ring import (
    GEOMETRY,
    LIMITS,
    NOISE_N,
    SAMPLE_S,
    SETTINGS,
    T0,
    Faults,
    judge,
    learned_band,
    run,
    stepped_material,
)

from pipe_conveyor_monitor.detection.overlap_trend import OverlapContinuity, OverlapTrend
from pipe_conveyor_monitor.detection.overload import Rule
from pipe_conveyor_monitor.detection.roller_band import RollerBand
from pipe_conveyor_monitor.detection.station_monitor import StationSettings

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def band() -> RollerBand:
    return learned_band()


ROTATION_RATE = math.radians(10.0) / 60.0
"""10 degrees a minute, from 60 s on."""


def rotating(t: float) -> tuple[float, float, np.ndarray]:
    return ROTATION_RATE * max(t - 60.0, 0.0), 0.0, np.zeros(6)


def misset_second_roller(t: float) -> tuple[float, float, np.ndarray]:
    excess = np.zeros(6)
    if t >= 60.0:
        excess[1], excess[4] = 15.0, -15.0
    return 0.0, 0.0, excess


def eccentric(t: float) -> tuple[float, float, np.ndarray]:
    return 0.0, 0.3 if t >= 60.0 else 0.0, np.zeros(6)


def test_a_normal_station_raises_nothing_in_an_hour() -> None:
    assert run(3600.0) == []


def test_the_overlap_turning_past_the_limit_raises_belt_rotation_within_the_debounce() -> None:
    turning, rotation = run(600.0, rotating)
    assert (rotation.rule, rotation.subject) == (Rule.BELT_ROTATION, "station_3")
    passed = 60.0 + LIMITS.belt_rotation_limit / ROTATION_RATE  # 30 degrees: at 240 s
    opened = rotation.start + LIMITS.belt_rotation_debounce - T0
    # the pattern's window lags the truth by half of it; one pattern period to see it
    assert passed <= opened <= passed + LIMITS.belt_rotation_debounce + SETTINGS.window
    assert rotation.end is None  # still turning at 600 s: 90 degrees, between two rollers
    assert math.degrees(rotation.peak) == pytest.approx(90.0, abs=3.0)
    assert "set at 0.0" in rotation.detail
    # and its turning, before: within a rate window (both its halves turning) and the debounce
    assert (turning.rule, turning.subject) == (Rule.BELT_ROTATION_RATE, "station_3")
    window = LIMITS.belt_rotation_rate_window
    warned = turning.start + LIMITS.belt_rotation_debounce - T0
    assert 60.0 + window / 2 <= warned <= 60.0 + window + LIMITS.belt_rotation_debounce
    assert warned < passed
    # degrees a minute; the estimate, within 2 degrees of the truth, turns unevenly between
    # rollers: its fastest is the peak
    assert 10.0 <= math.degrees(turning.peak) * 60.0 <= 15.0
    assert "the overlap turning 1" in turning.describe()
    assert "degrees a minute (limit 5.0)" in turning.describe()


def test_a_step_of_the_overlaps_reading_is_no_turning() -> None:
    """The overlap's reading jumps 20 degrees at once (a roller next to it pressing more
    moves the estimate): beyond no limit, and no rate either, however it sits in the window.
    """
    trend = OverlapTrend(120.0)
    rates = []
    for k in range(600):
        trend.take(math.radians(20.0) if k >= 300 else 0.0, 0.5 * k)
        rates.append(trend.rate())
    assert {r for r in rates if r is not None} == {0.0}


@pytest.mark.parametrize(
    ("faults", "roller"),
    [(misset_second_roller, "station_3_roller_2"), (eccentric, "station_3_roller_4")],
    ids=["misset roller", "eccentric fill"],
)
def test_an_imbalance_raises_station_imbalance_naming_the_roller_and_no_rotation(
    faults: Faults, roller: str
) -> None:
    (incident,) = run(300.0, faults)
    assert (incident.rule, incident.subject) == (Rule.STATION_IMBALANCE, "station_3")
    assert 60.0 <= incident.start - T0 <= 60.0 + SETTINGS.window
    assert incident.detail.startswith(f"{roller} pressing")


def test_a_gauge_drifting_slowly_never_raises_belt_rotation_in_an_hour() -> None:
    """2 mN/s on the third gauge (7 N an hour, under the overlap's 9 N) from 60 s on."""
    assert [i for i in run(3600.0, drift=0.002) if i.rule is Rule.BELT_ROTATION] == []


def test_the_settings_make_the_same_ring() -> None:
    assert SETTINGS.geometry() == GEOMETRY
    assert StationSettings().geometry() is None  # no station named: none watched


def test_a_gauge_reading_off_its_tare_with_the_belt_empty_is_gauge_drift_on_it_alone() -> None:
    """The third gauge's zero drifting at 7 N an hour on an empty belt: past the 3 N limit
    at 60 + 1500 s, then the 60 s debounce, which the noise restarts while the reading
    hovers at the limit: within 3 standard deviations of the window's mean, in drift time.
    """
    (incident,) = run(1800.0, drift=0.002, material=0.0)
    assert (incident.rule, incident.subject) == (Rule.GAUGE_DRIFT, "station_3_roller_3")
    opened = incident.start + LIMITS.gauge_drift_debounce - T0
    crossed = 60.0 + LIMITS.gauge_drift_limit / 0.002
    hovering = 3.0 * NOISE_N / math.sqrt(SETTINGS.window / SAMPLE_S) / 0.002
    assert crossed <= opened <= crossed + LIMITS.gauge_drift_debounce + hovering
    assert "its zero has moved, not the load" in incident.detail


def test_with_load_on_a_drifting_gauge_raises_no_drift_and_no_rotation() -> None:
    """Without an empty belt there is no evidence of the zero: nothing is raised."""
    assert run(1800.0, drift=0.002) == []


def one_roller_up(t: float) -> tuple[float, float, np.ndarray]:
    """The second roller pressing 3 N more from 60 s on: far below the imbalance limit."""
    excess = np.zeros(6)
    excess[1] = 3.0 if t >= 60.0 else 0.0
    return 0.0, 0.0, excess


def slightly_misset_second_roller(t: float) -> tuple[float, float, np.ndarray]:
    """The second roller misset by 3 N from 60 s on, the fifth (opposite) pressed 3 N less:
    a net force of 0.13 of the mean, far below the imbalance limit.
    """
    excess = np.zeros(6)
    if t >= 60.0:
        excess[1], excess[4] = 3.0, -3.0
    return 0.0, 0.0, excess


def misset_opposite_the_overlap(t: float) -> tuple[float, float, np.ndarray]:
    """The fourth roller misset by 6 N from 60 s on, pressing the belt off the first, which
    the overlap's 9 N press: the fourth now stands out most, half a turn from the overlap.
    """
    excess = np.zeros(6)
    if t >= 60.0:
        excess[3], excess[0] = 6.0, -6.0
    return 0.0, 0.0, excess


def test_a_roller_misset_opposite_the_overlap_is_no_belt_rotation() -> None:
    """Its reading of the overlap jumps half a turn at once: no belt turns so, and no
    belt_rotation is raised; the net force (0.27 of the mean) stays under its limit.
    """
    assert run(300.0, misset_opposite_the_overlap) == []


def test_the_overlaps_reading_jumping_is_not_followed_until_it_is_back_in_place() -> None:
    continuity = OverlapContinuity()
    limit = math.radians(30.0)
    readings = [0.0, 0.05, -0.04, math.pi, math.pi - 0.1, 0.3, 0.02, math.radians(25.0)]
    followed = [continuity.follow(offset, limit, 0.5 * k) for k, offset in enumerate(readings)]
    assert followed == [True, True, True, False, False, False, True, True]
    assert continuity.follow(math.pi, limit, 4.5) is False  # jumped again
    assert continuity.follow(None, limit, 5.0) is False  # not seen: nothing to follow
    assert continuity.follow(math.pi, limit, 5.5) is True  # how it got there: unknown
    assert continuity.follow(0.0, limit, 6.0) is False  # a jump back is a jump
    assert continuity.follow(math.pi, limit, 60.0) is True  # after a gap: followed


def test_with_its_learned_band_a_normal_station_raises_nothing_in_two_hours(
    band: RollerBand,
) -> None:
    """Two hours on the stepped load, another seed than the band's, the band judging every
    loaded pattern: no station rule fires (README: the false-alarm rate this bounds).
    """
    judged = judge(7200.0, material=stepped_material, band=band)
    assert judged.incidents == []
    assert judged.banded >= 0.99 * 7200.0 / SETTINGS.period


def test_one_roller_alone_out_of_its_band_raises_roller_out_of_band_on_it(
    band: RollerBand,
) -> None:
    (incident,) = run(300.0, one_roller_up, band=band)
    assert (incident.rule, incident.subject) == (Rule.ROLLER_OUT_OF_BAND, "station_3_roller_2")
    opened = incident.start + LIMITS.roller_band_debounce - T0
    assert 60.0 <= opened <= 60.0 + LIMITS.roller_band_debounce + SETTINGS.window
    assert incident.peak == pytest.approx(3.0, abs=0.3)  # N beyond its band's centre
    assert "a change with the load, not a gauge's drift" in incident.detail


def test_a_slightly_misset_roller_is_out_of_its_band_with_its_opposite_as_the_evidence(
    band: RollerBand,
) -> None:
    (incident,) = run(300.0, slightly_misset_second_roller, band=band)
    assert (incident.rule, incident.subject) == (Rule.ROLLER_OUT_OF_BAND, "station_3_roller_2")
    assert "the opposite station_3_roller_5" in incident.detail
    assert "a misset roller, not a gauge's drift" in incident.detail


def test_with_a_band_a_roller_misset_opposite_the_overlap_is_out_of_its_band_with_its_pair(
    band: RollerBand,
) -> None:
    (incident,) = run(300.0, misset_opposite_the_overlap, band=band)
    assert (incident.rule, incident.subject) == (Rule.ROLLER_OUT_OF_BAND, "station_3_roller_4")
    assert "the opposite station_3_roller_1" in incident.detail


def test_with_load_and_a_band_a_drifting_gauge_is_gauge_drift_never_a_belt_fault(
    band: RollerBand,
) -> None:
    """2 mN/s on the third gauge from 60 s on: its band's edge is a fraction of a newton,
    so it leaves its band within minutes, slowly: gauge_drift, on it alone.
    """
    (incident,) = run(1800.0, drift=0.002, band=band)
    assert (incident.rule, incident.subject) == (Rule.GAUGE_DRIFT, "station_3_roller_3")
    assert "slow, as a gauge's zero drifts" in incident.detail
    assert incident.start - T0 < 60.0 + 600.0


@pytest.mark.parametrize(
    ("faults", "rules"),
    [
        (rotating, [Rule.BELT_ROTATION_RATE, Rule.BELT_ROTATION]),
        (misset_second_roller, [Rule.STATION_IMBALANCE]),
    ],
    ids=["overlap turning", "misset roller"],
)
def test_with_a_band_a_belt_fault_raises_its_rules_alone_not_a_roller_out_of_band(
    band: RollerBand, faults: Faults, rules: list[Rule]
) -> None:
    assert [(i.rule, i.subject) for i in run(600.0, faults, band=band)] == [
        (rule, "station_3") for rule in rules
    ]
