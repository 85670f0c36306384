"""The station pattern's maths on hand-worked cases: equal forces have no net force; one
roller pressing X more gives a net X at its angle; the overlap's peak on each roller is
found at that roller's angle, and between two at the angle between; a second harmonic is
the ovalisation, where the rollers resolve it.
"""

from __future__ import annotations

import math

import pytest

from pipe_conveyor_monitor.detection.station_pattern import (
    StationGeometry,
    StationGeometryError,
    angle_difference,
    station_pattern,
)

pytestmark = pytest.mark.unit

HEXAGON = StationGeometry.evenly_spaced("station_3", [f"roller_{k}" for k in range(1, 7)])
BASELINES = [30.0, 25.0, 20.0, 22.0, 27.0, 31.0]
"""Each roller's forming force (N): unequal, as a real station's are."""


def test_a_hexagonal_stations_rollers_are_60_degrees_apart() -> None:
    assert [round(math.degrees(a), 9) for a in HEXAGON.angles] == [0, 60, 120, 180, 240, 300]


def test_equal_forces_have_no_net_force_no_ovalisation_and_no_overlap() -> None:
    pattern = station_pattern(HEXAGON, [40.0] * 6, [40.0] * 6)
    assert pattern.mean_force == pytest.approx(40.0)
    assert pattern.net_magnitude == pytest.approx(0.0, abs=1e-9)
    assert pattern.ovalisation == pytest.approx(0.0, abs=1e-9)
    assert pattern.overlap_angle is None


@pytest.mark.parametrize("roller", range(6))
def test_one_roller_pressing_more_gives_that_much_net_force_at_its_angle(roller: int) -> None:
    forces = [50.0] * 6
    forces[roller] += 12.5
    pattern = station_pattern(HEXAGON, forces, [0.0] * 6)
    assert pattern.net_magnitude == pytest.approx(12.5)
    assert pattern.net_angle is not None
    assert angle_difference(pattern.net_angle, HEXAGON.angles[roller]) == pytest.approx(0.0)


@pytest.mark.parametrize("roller", range(6))
def test_the_overlap_on_a_roller_is_found_at_its_angle_whatever_the_baselines(
    roller: int,
) -> None:
    material = 45.0  # the axisymmetric share, the same on every roller
    forces = [b + material for b in BASELINES]
    forces[roller] += 8.0  # the overlap's extra stiffness
    pattern = station_pattern(HEXAGON, forces, BASELINES)
    assert pattern.overlap_angle is not None
    assert angle_difference(pattern.overlap_angle, HEXAGON.angles[roller]) == pytest.approx(0.0)


def test_an_overlap_between_two_rollers_is_found_between_them_in_proportion() -> None:
    forces = [b + 45.0 for b in BASELINES]
    forces[1] += 6.0
    forces[2] += 6.0
    between = station_pattern(HEXAGON, forces, BASELINES).overlap_angle
    assert between is not None
    assert math.degrees(between) == pytest.approx(90.0)
    forces[2] -= 3.0  # nearer roller 2 (60 degrees) than roller 3 (120)
    nearer = station_pattern(HEXAGON, forces, BASELINES).overlap_angle
    assert nearer is not None
    assert 60.0 < math.degrees(nearer) < 90.0


def test_the_second_harmonic_is_the_ovalisation_and_has_no_net_force() -> None:
    forces = [40.0 + 7.0 * math.cos(2.0 * a) for a in HEXAGON.angles]
    pattern = station_pattern(HEXAGON, forces, [0.0] * 6)
    assert pattern.ovalisation == pytest.approx(7.0)
    assert pattern.net_magnitude == pytest.approx(0.0, abs=1e-9)
    assert pattern.mean_force == pytest.approx(40.0)


def test_a_three_roller_ring_reads_the_same_but_cannot_resolve_ovalisation() -> None:
    trio = StationGeometry.evenly_spaced("rig", ["a", "b", "c"], overlap_angle=0.0)
    pattern = station_pattern(trio, [30.0, 30.0, 39.0], [10.0, 10.0, 10.0])
    assert pattern.ovalisation is None
    assert pattern.net_magnitude == pytest.approx(9.0)
    assert pattern.overlap_angle is not None
    assert math.degrees(pattern.overlap_angle) == pytest.approx(240.0)


@pytest.mark.parametrize(
    ("gauges", "angles", "message"),
    [
        (("a", "b"), (0.0, 1.0), "at least 3 rollers"),
        (("a", "a", "b"), (0.0, 1.0, 2.0), "named twice"),
        (("a", "b", "c"), (0.0, 1.0), "2 angles for 3 rollers"),
        (("a", "b", "c"), (0.0, 7.0, 8.0), r"\[0, 2 pi\)"),
        (("a", "b", "c"), (0.0, 4.0, 2.0), "once around the ring, in order"),
    ],
)
def test_a_station_that_is_no_ring_is_refused_by_name(
    gauges: tuple[str, ...], angles: tuple[float, ...], message: str
) -> None:
    with pytest.raises(StationGeometryError, match=f"station 'bad': .*{message}"):
        StationGeometry("bad", gauges, angles, 0.0)


def test_forces_that_are_not_one_finite_value_per_roller_are_refused() -> None:
    with pytest.raises(ValueError, match="one per roller"):
        station_pattern(HEXAGON, [1.0] * 5, [0.0] * 6)
    with pytest.raises(ValueError, match="finite"):
        station_pattern(HEXAGON, [1.0, math.nan, 1.0, 1.0, 1.0, 1.0], [0.0] * 6)


def test_angle_differences_wrap_around_the_ring() -> None:
    assert math.degrees(angle_difference(math.radians(350), math.radians(10))) == pytest.approx(
        -20.0
    )
    assert angle_difference(math.pi, -math.pi) == pytest.approx(0.0)
    assert angle_difference(0.0, math.pi) == pytest.approx(math.pi)
