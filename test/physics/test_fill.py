"""Fill ratio of the tube from the feed."""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.physics.errors import NonPhysicalInputError
from pipe_conveyor_monitor.physics.fill import fill_ratio, tube_cross_section

pytestmark = pytest.mark.unit


def test_rated_feed_of_the_study_rig_needs_141_percent_of_the_tube() -> None:
    """600 t/h at 2 m/s with 1200 kg/m^3 in a 250 mm tube (the study's rated feed)."""
    phi = fill_ratio(600 / 3.6, bulk_density=1200.0, belt_speed=2.0, inner_diameter=0.25)
    assert float(phi) == pytest.approx(1.41, abs=0.005)
    assert float(tube_cross_section(0.25)) == pytest.approx(0.049, abs=5e-4)


def test_an_empty_belt_has_no_fill_and_a_faster_belt_less() -> None:
    args = {"bulk_density": 1200.0, "inner_diameter": 0.25}
    assert float(fill_ratio(0.0, belt_speed=2.0, **args)) == 0.0
    assert float(fill_ratio(100.0, belt_speed=4.0, **args)) == pytest.approx(
        float(fill_ratio(100.0, belt_speed=2.0, **args)) / 2
    )


@pytest.mark.parametrize(("flow", "speed"), [(-1.0, 2.0), (100.0, 0.0), (float("nan"), 2.0)])
def test_negative_flow_and_a_stopped_belt_are_named_errors(flow: float, speed: float) -> None:
    with pytest.raises(NonPhysicalInputError):
        fill_ratio(flow, bulk_density=1200.0, belt_speed=speed, inner_diameter=0.25)
