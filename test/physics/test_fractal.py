"""Eq. 9-12: fractal size distribution and the study's analytical form."""

from __future__ import annotations

import numpy as np
import pytest

from pipe_conveyor_monitor.physics.errors import FrictionBalanceError, NonPhysicalInputError
from pipe_conveyor_monitor.physics.fractal import (
    analytical_lateral_stress,
    fractal_dimension_from_crushing,
    particle_count_in_section,
    size_distribution_count,
)
from pipe_conveyor_monitor.physics.janssen import STANDARD_GRAVITY

SIZES = np.array([0.01, 0.02, 0.03, 0.04, 0.05])


def test_crushing_rule_gives_q_as_w_plus_log_p_over_log_b() -> None:
    assert float(fractal_dimension_from_crushing(4.0, 2.0, 0.5)) == pytest.approx(2.5)
    with pytest.raises(NonPhysicalInputError, match=r"size ratio b"):
        fractal_dimension_from_crushing(4.0, 1.0, 0.5)


def test_particle_count_scales_as_d_to_the_minus_q() -> None:
    counts = size_distribution_count(SIZES, 2.5, 1.0)
    assert counts[1] / counts[0] == pytest.approx(2.0**-2.5)


def test_particles_fill_the_material_volume_of_the_section() -> None:
    d1, h, w = 0.25, 1.0, 0.1
    count = particle_count_in_section(SIZES, d1, h, w)
    volume = count * 4 * np.pi / 3 * (SIZES / 2) ** 3
    assert volume == pytest.approx(np.full(SIZES.shape, np.pi * d1**2 / 4 * h * (1 - w)))


def test_eq_12_refuses_the_negative_friction_balance_of_coal_on_rubber() -> None:
    with pytest.raises(FrictionBalanceError, match=r"eq\. 12"):
        analytical_lateral_stress(
            SIZES,
            2.5,
            acceleration=0.0,
            filling_height=1.0,
            density=1200.0,
            moisture_fraction=0.0,
            friction_balance=-0.04,
        )


def test_eq_12_grows_with_size_in_shrinking_steps() -> None:
    stress = analytical_lateral_stress(
        SIZES,
        2.49,
        acceleration=0.0,
        filling_height=1.0,
        density=1200.0,
        moisture_fraction=0.0,
        friction_balance=0.04,
    )
    steps = np.diff(stress)
    assert np.all(steps > 0)
    assert np.all(np.diff(steps) < 0)


def test_eq_12_bracket_is_one_over_h_without_acceleration() -> None:
    h, rho, balance, q, w = 2.0, 1000.0, 0.05, 2.5, 0.2
    stress = analytical_lateral_stress(
        0.04,
        q,
        acceleration=0.0,
        filling_height=h,
        density=rho,
        moisture_fraction=w,
        friction_balance=balance,
    )
    expected = (1 / h) * rho * STANDARD_GRAVITY * 0.04 ** (3 - q) / (6 * (1 - w) * balance)
    assert float(stress) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(("q", "w"), [(2.0, 0.0), (3.0, 0.0), (2.5, 1.0), (2.5, -0.1)])
def test_eq_12_refuses_q_outside_2_3_and_moisture_outside_0_1(q: float, w: float) -> None:
    with pytest.raises(NonPhysicalInputError, match=r"fractal dimension Q|moisture fraction W"):
        analytical_lateral_stress(
            0.03,
            q,
            acceleration=0.0,
            filling_height=1.0,
            density=1200.0,
            moisture_fraction=w,
            friction_balance=0.04,
        )
