"""The physics' range checks: each refusal is a named error that says what and why."""

from __future__ import annotations

import math

import pytest

from pipe_conveyor_monitor.physics.errors import NonFiniteInputError, NonPhysicalInputError
from pipe_conveyor_monitor.physics.validation import (
    require_fractal_dimension,
    require_moisture_fraction,
    require_positive,
)

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("q", [2.0, 3.0, 1.5, 3.2])
def test_the_fractal_dimension_lies_strictly_between_2_and_3(q: float) -> None:
    with pytest.raises(NonPhysicalInputError, match=r"fractal dimension Q must lie in \(2, 3\)"):
        require_fractal_dimension(q)


@pytest.mark.parametrize("w", [1.0, -0.1])
def test_the_moisture_fraction_lies_in_0_1(w: float) -> None:
    with pytest.raises(NonPhysicalInputError, match=r"moisture fraction W must lie in \[0, 1\)"):
        require_moisture_fraction(w)


def test_values_inside_their_range_come_back_as_floats() -> None:
    assert float(require_fractal_dimension(2.49)) == 2.49
    assert float(require_moisture_fraction(0.0)) == 0.0


def test_a_non_finite_value_is_its_own_error_naming_the_quantity_and_unit() -> None:
    with pytest.raises(NonFiniteInputError, match=r"particle size d must be finite, got nan"):
        require_positive("particle size d", math.nan, "m")
    with pytest.raises(NonPhysicalInputError, match=r"particle size d must be > 0 m, got -0.01"):
        require_positive("particle size d", -0.01, "m")
