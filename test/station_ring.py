"""A six-roller station on the ring's physics (forming forces tared away, noise on every
reading), run faster than real time through the supervisor's station monitor and detection:
the station rules' tests and the false-alarm benchmark run it.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable, Iterator

import numpy as np

from pipe_conveyor_monitor.detection.overload import (
    STATION_RULES,
    DetectionLimits,
    Incident,
    OverloadDetector,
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
    times = np.arange(round(seconds / SAMPLE_S)) * SAMPLE_S
    overlaps, eccentricities, missets = zip(*map(faults, times), strict=True)
    shares = np.array([material(t) for t in times])
    forces = ring_forces(
        RING,
        shares,
        np.array(overlaps),
        eccentricity=np.array(eccentricities),
        eccentric_angle=math.pi,
        misset=np.array(missets),
    ) - np.asarray(RING.forming_forces)  # tared with the belt running empty
    forces[:, 2] += drift * np.maximum(times - 60.0, 0.0)
    forces += rng.normal(0.0, NOISE_N, size=forces.shape)
    for step, (t, row) in enumerate(zip(times.tolist(), forces.tolist(), strict=True)):
        for gauge, force in zip(GAUGES, row, strict=True):
            monitor.take(gauge, force, T0 + t)
        if step % steps_per_pattern == 0:
            pattern = monitor.pattern(T0 + t)
            if pattern is not None:
                yield T0 + t, pattern, FeedPoint(float(shares[step]) / 90.0, 2.0)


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
    seed: int = 7,
) -> Judged:
    """The station's incidents over ``seconds`` (see :func:`patterns`, seeded), judged with
    ``band`` when given.
    """
    detector = OverloadDetector(LIMITS, T0)
    monitor = StationMonitor(SETTINGS, GEOMETRY)
    judged = Judged([])
    for now, pattern, feed in patterns(seconds, faults, drift=drift, material=material, seed=seed):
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
