"""The rollers' forces around a station: forming forces and the material's axisymmetric
share, the overlap's extra force all on a roller it sits on and shared between two it sits
between (always the same in total), an eccentric fill towards its side, and what the
station pattern reads back from them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipe_conveyor_monitor.detection.station_pattern import (
    StationGeometry,
    angle_difference,
    station_pattern,
)
from pipe_conveyor_monitor.physics.idler_ring import FloatArray, IdlerRing, ring_forces

pytestmark = pytest.mark.unit

FORMING = (30.0, 25.0, 20.0, 22.0, 27.0, 31.0)
RING = IdlerRing.evenly_spaced(FORMING, overlap_gain=0.2, overlap_angle=0.0)
MATERIAL = 40.0
"""N on each roller: the overlap presses 0.2 x 40 = 8 N more."""
GEOMETRY = StationGeometry.evenly_spaced("station_3", [f"roller_{k}" for k in range(1, 7)])
SPACING = 2.0 * math.pi / 6


def forces_at(overlap_angle: float, material: float = MATERIAL) -> FloatArray:
    forces: FloatArray = ring_forces(RING, np.array([material]), np.array([overlap_angle]))[0]
    return forces


def test_with_the_overlap_on_a_roller_it_alone_carries_the_overlaps_force() -> None:
    forces = forces_at(RING.angles[2])
    assert forces - np.asarray(FORMING) == pytest.approx([40.0, 40.0, 48.0, 40.0, 40.0, 40.0])


def test_with_the_belt_empty_tare_sees_the_forming_forces_alone() -> None:
    assert forces_at(RING.angles[2], material=0.0) == pytest.approx(np.asarray(FORMING))


def test_between_two_rollers_they_share_it_and_the_total_never_changes() -> None:
    for fraction in np.linspace(0.0, 1.0, 11):
        forces = forces_at(RING.angles[1] + fraction * SPACING)
        extra = forces - np.asarray(FORMING) - MATERIAL
        assert extra.sum() == pytest.approx(8.0)
        assert extra[1] == pytest.approx(8.0 * math.cos(fraction * math.pi / 2) ** 2)


def test_an_eccentric_fill_presses_harder_on_its_side() -> None:
    forces = ring_forces(
        RING,
        np.array([MATERIAL]),
        np.array([RING.angles[1]]),
        eccentricity=np.array([0.25]),
        eccentric_angle=math.pi,
    )[0]
    material = forces - np.asarray(FORMING)
    assert material[3] == pytest.approx(MATERIAL * 1.25)
    assert material[0] == pytest.approx(MATERIAL * 0.75)


def test_a_misset_roller_and_its_opposite() -> None:
    assert RING.opposite(1) == 4
    assert IdlerRing.evenly_spaced((1.0, 1.0, 1.0), 0.0, 0.0).opposite(0) is None


@pytest.mark.parametrize("roller", range(6))
def test_the_station_pattern_finds_the_overlap_on_each_roller(roller: int) -> None:
    pattern = station_pattern(GEOMETRY, list(forces_at(RING.angles[roller])), list(FORMING))
    assert pattern.overlap_angle is not None
    assert angle_difference(pattern.overlap_angle, RING.angles[roller]) == pytest.approx(0.0)


def test_the_station_pattern_follows_the_overlap_between_rollers_within_2_degrees() -> None:
    """The overlap angle the station pattern estimates, for the overlap at every degree
    around the ring, is off the true angle by 2 degrees at most.
    """
    errors = []
    for true in np.linspace(0.0, 2.0 * math.pi, 361, endpoint=False):
        pattern = station_pattern(GEOMETRY, list(forces_at(true)), list(FORMING))
        assert pattern.overlap_angle is not None
        errors.append(abs(angle_difference(pattern.overlap_angle, true)))
    assert math.degrees(max(errors)) <= 2.0
