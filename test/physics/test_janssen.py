"""Eq. 2 and 4-7 on the study rig's numbers, values worked by hand, and their limits."""

from __future__ import annotations

import numpy as np
import pytest

from pipe_conveyor_monitor.physics.errors import (
    NegativeRadicandError,
    NonFiniteInputError,
    NonPhysicalInputError,
)
from pipe_conveyor_monitor.physics.janssen import (
    STANDARD_GRAVITY,
    FrictionOrdering,
    acceleration_from_dynamic_coefficient,
    collapse_coefficient,
    janssen_coefficient,
    lateral_stress,
    stress_ratio,
    wall_friction_balance,
)

pytestmark = pytest.mark.unit

COAL_COAL = 0.6
COAL_BELT = 0.5
D1 = 0.25


def test_walker_ordering_gives_the_domain_brief_ratio_for_coal_on_rubber() -> None:
    """sqrt(f1^2 - f2^2) with f1 = 0.6, f2 = 0.5 gives n = 0.298."""
    n = stress_ratio(COAL_COAL, COAL_BELT, ordering=FrictionOrdering.WALKER)
    assert float(n) == pytest.approx(0.298, abs=5e-4)


def test_printed_ordering_is_a_named_error_for_the_studys_own_frictions() -> None:
    with pytest.raises(NegativeRadicandError, match=r"f2\^2 - f1\^2 is negative.*f1=0.6, f2=0.5"):
        stress_ratio(COAL_COAL, COAL_BELT, ordering=FrictionOrdering.AS_PUBLISHED)


def test_printed_ordering_is_real_when_the_belt_grips_harder_than_the_material() -> None:
    """f1 = 0.3, f2 = 0.5: sqrt(0.25 - 0.09) = 0.4, so n = 1 / (1.5 + 2 x 1.118034 x 0.9)."""
    n = stress_ratio(0.3, 0.5, ordering=FrictionOrdering.AS_PUBLISHED)
    assert float(n) == pytest.approx(0.2847007, rel=1e-6)


@pytest.mark.parametrize("ordering", list(FrictionOrdering))
def test_both_orderings_agree_when_the_frictions_are_equal(ordering: FrictionOrdering) -> None:
    """f1 = f2 = 1/2: n = 1 / (3/2 + sqrt(5)/2) = (3 - sqrt(5)) / 2."""
    assert float(stress_ratio(0.5, 0.5, ordering=ordering)) == pytest.approx(0.3819660, rel=1e-6)


def test_stress_ratio_is_vectorised_and_refuses_negative_and_nan_friction() -> None:
    n = stress_ratio(np.array([0.6, 0.7, 0.8]), 0.5, ordering=FrictionOrdering.WALKER)
    assert n.shape == (3,)
    assert np.all(np.diff(n) < 0)
    with pytest.raises(NonPhysicalInputError, match="f1"):
        stress_ratio(-0.1, 0.5, ordering=FrictionOrdering.WALKER)
    with pytest.raises(NonFiniteInputError):
        stress_ratio(np.nan, 0.5, ordering=FrictionOrdering.WALKER)


def test_collapse_coefficient_is_exactly_one_without_acceleration() -> None:
    assert collapse_coefficient(0.0, 1.0) == 1.0


def test_collapse_coefficient_follows_its_series_near_zero_and_the_formula_far_from_it() -> None:
    x = np.array([1e-12, 1e-6, 1e-3])
    assert collapse_coefficient(x, 1.0) == pytest.approx(
        1 - x / 2 + x**2 / 6 - x**3 / 24, rel=1e-12
    )
    # a h = 9.81: (1 - exp(-9.81)) / 9.81, exp(-9.81) = 5.5e-5
    assert float(collapse_coefficient(4.905, 2.0)) == pytest.approx(0.1019312, rel=1e-6)


def test_dynamic_coefficient_gives_the_vertical_acceleration() -> None:
    assert acceleration_from_dynamic_coefficient([1.0, 1.5]) == pytest.approx(
        [0.0, 0.5 * STANDARD_GRAVITY]
    )
    with pytest.raises(NonPhysicalInputError, match=r"k_g must lie in \[1, inf\)"):
        acceleration_from_dynamic_coefficient(0.9)


@pytest.mark.parametrize("belt_thickness", [0.008, 0.012, 0.016])
def test_friction_balance_is_negative_for_coal_on_rubber(belt_thickness: float) -> None:
    """About -0.04 m for an 8-16 mm belt : pi (t - 0.025) m."""
    balance = wall_friction_balance(COAL_COAL, COAL_BELT, D1, belt_thickness)
    assert float(balance) == pytest.approx(np.pi * (belt_thickness - 0.025), rel=1e-12)
    assert -0.054 < float(balance) < -0.028


def test_janssen_coefficient_keeps_the_sign_of_the_friction_balance() -> None:
    """4 x (-0.04 m) x 0.3 / (pi x 0.0625 m^2) = -0.048 / 0.19635 = -0.24446 1/m."""
    assert float(janssen_coefficient(-0.04, 0.3, D1)) == pytest.approx(-0.2444620, rel=1e-6)
    assert float(janssen_coefficient(0.04, 0.3, D1)) == pytest.approx(0.2444620, rel=1e-6)


def test_lateral_stress_without_wall_friction_is_n_times_the_hydrostatic_stress() -> None:
    assert float(lateral_stress(2.0, 1200.0, 0.3, 1.0, 0.0)) == pytest.approx(
        0.3 * 1200.0 * STANDARD_GRAVITY * 2.0, rel=1e-12
    )


def test_lateral_stress_of_a_deep_column_tends_to_the_limit_of_eq_8() -> None:
    """Eq. 8 for a positive friction balance of 0.05 m, mu = 0.9, 1200 kg/m^3:
    rho g pi D1^2 / (4 mu (f2 L2 - f1 L1)) = 1200 x 9.80665 x 0.19635 / 0.18 = 12836.87 Pa.
    """
    a_prime = janssen_coefficient(0.05, 0.3, D1)
    deep = lateral_stress(1e3, 1200.0, 0.3, 0.9, a_prime)
    assert float(deep) == pytest.approx(12836.87, rel=1e-6)


def test_lateral_stress_is_finite_for_coal_on_rubber_but_grows_faster_than_hydrostatic() -> None:
    n = stress_ratio(COAL_COAL, COAL_BELT, ordering=FrictionOrdering.WALKER)
    a_prime = janssen_coefficient(wall_friction_balance(COAL_COAL, COAL_BELT, D1, 0.012), n, D1)
    heights = np.array([0.5, 1.0, 2.0])
    stress = lateral_stress(heights, 1200.0, n, 1.0, a_prime)
    hydrostatic = n * 1200.0 * STANDARD_GRAVITY * heights
    assert np.all(np.isfinite(stress))
    assert np.all(np.diff(stress / hydrostatic) > 0)
