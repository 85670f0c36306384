"""A station's rules on its rollers' forces as the ring's physics gives them (forming forces
tared away, noise on every reading): each fault raises exactly its rule on its station, the
overlap turning past the limit raises belt_rotation within the debounce and the pattern's
window, a misset roller or an eccentric fill raises station_imbalance naming the roller, and
neither these nor a normal run nor a gauge's slow drift raise belt_rotation.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from pipe_conveyor_monitor.detection.overlap_trend import OverlapTrend
from pipe_conveyor_monitor.detection.overload import (
    STATION_RULES,
    DetectionLimits,
    Incident,
    OverloadDetector,
    Rule,
)
from pipe_conveyor_monitor.detection.roller_band import (
    BandReading,
    FeedPoint,
    RollerBand,
    fit_band,
    relative_forces,
)
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor, StationSettings
from pipe_conveyor_monitor.detection.station_pattern import StationGeometry, StationPattern
from pipe_conveyor_monitor.physics.idler_ring import IdlerRing, ring_forces

pytestmark = pytest.mark.unit

GAUGES = tuple(f"station_3_roller_{k}" for k in range(1, 7))
SETTINGS = StationSettings(name="station_3", gauges=GAUGES, window=2.0, period=0.5)
GEOMETRY = StationGeometry.evenly_spaced("station_3", GAUGES)
RING = IdlerRing.evenly_spaced((30.0, 25.0, 20.0, 22.0, 27.0, 31.0), 0.2, 0.0)
MATERIAL = 45.0
"""N on each roller from the material (300 t/h of 30 mm coal on the study rig)."""
LIMITS = DetectionLimits()
T0 = 1_000.0
SAMPLE_S = 0.2
NOISE_N = 0.2

Faults = Callable[[float], tuple[float, float, np.ndarray]]
"""At time t (s from the start): the overlap's angle (rad), the eccentricity (1) and each
roller's misset excess (N)."""


def normal(_t: float) -> tuple[float, float, np.ndarray]:
    return 0.0, 0.0, np.zeros(6)


Pattern = tuple[float, StationPattern, FeedPoint]
"""A pattern at its time (s) and the feed then."""


def patterns(
    seconds: float,
    faults: Faults = normal,
    *,
    drift: float = 0.0,
    material: Callable[[float], float] = lambda _t: MATERIAL,
    seed: int = 7,
) -> Iterator[Pattern]:
    """The station's patterns over ``seconds``; ``drift``: the third gauge's zero drifting
    (N/s) from 60 s on; ``material``: each roller's share at t (N; 0: the belt runs empty),
    a fill ratio of 0.5 per 45 N.
    """
    rng = np.random.default_rng(seed)
    monitor = StationMonitor(SETTINGS, GEOMETRY)
    steps_per_pattern = round(SETTINGS.period / SAMPLE_S)
    for step in range(round(seconds / SAMPLE_S)):
        t = step * SAMPLE_S
        overlap, eccentricity, misset = faults(t)
        share = material(t)
        forces = ring_forces(
            RING,
            np.array([share]),
            np.array([overlap]),
            eccentricity=np.array([eccentricity]),
            eccentric_angle=math.pi,
            misset=misset[np.newaxis, :],
        )[0] - np.asarray(RING.forming_forces)  # tared with the belt running empty
        forces[2] += drift * max(t - 60.0, 0.0)
        forces += rng.normal(0.0, NOISE_N, size=6)
        for gauge, force in zip(GAUGES, forces, strict=True):
            monitor.take(gauge, float(force), T0 + t)
        if step % steps_per_pattern == 0:
            pattern = monitor.pattern(T0 + t)
            if pattern is not None:
                yield T0 + t, pattern, FeedPoint(share / 90.0, 2.0)


@dataclasses.dataclass
class Judged:
    """A run's station incidents and how many of its patterns its band judged."""

    incidents: list[Incident]
    banded: int = 0


def judge(
    seconds: float,
    faults: Faults = normal,
    *,
    drift: float = 0.0,
    material: Callable[[float], float] = lambda _t: MATERIAL,
    band: RollerBand | None = None,
) -> Judged:
    """The station's incidents over ``seconds`` (see :func:`patterns`), judged with
    ``band`` when given.
    """
    detector = OverloadDetector(LIMITS, T0)
    monitor = StationMonitor(SETTINGS, GEOMETRY)
    judged = Judged([])
    for now, pattern, feed in patterns(seconds, faults, drift=drift, material=material):
        loaded = monitor.judged(pattern)
        reading = None
        if band is not None and loaded and not band.outside(feed):
            reading = BandReading.of(band, feed, pattern.forces)
            assert reading is not None
            judged.banded += 1
        detector.station(GEOMETRY, pattern, now, loaded=loaded, band=reading)
    judged.incidents = [i for i in detector.incidents if i.rule in STATION_RULES]
    return judged


def run(
    seconds: float,
    faults: Faults = normal,
    *,
    drift: float = 0.0,
    material: float = MATERIAL,
    band: RollerBand | None = None,
) -> list[Incident]:
    """The station's incidents over ``seconds`` at a steady ``material`` (N per roller)."""
    return judge(seconds, faults, drift=drift, material=lambda _t: material, band=band).incidents


def stepped_material(t: float) -> float:
    """30, 45 and 60 N on each roller, 10 minutes each, over and over."""
    return (30.0, 45.0, 60.0)[int(t // 600.0) % 3]


def learned_band(seconds: float = 1800.0, seed: int = 11) -> RollerBand:
    """The band of a normal run on stepped load (another seed than the runs judged)."""
    learned = list(patterns(seconds, material=stepped_material, seed=seed))
    relative = np.array([relative_forces(p.forces) for _, p, _ in learned])
    medians = [statistics.median(p.forces) for _, p, _ in learned]
    return fit_band(relative, [feed for _, _, feed in learned], medians)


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
