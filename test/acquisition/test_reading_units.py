"""Converter readings to Vout / Vex."""

from __future__ import annotations

import numpy as np
import pytest

from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit

pytestmark = pytest.mark.unit


def test_volts_are_divided_by_the_excitation() -> None:
    np.testing.assert_allclose(ReadingUnit.VOLT.to_ratio([7.5e-3, -2.5e-3], 5.0), [1.5e-3, -5e-4])


def test_millivolts_per_volt_are_scaled_to_volts_per_volt() -> None:
    np.testing.assert_allclose(ReadingUnit.MILLIVOLT_PER_VOLT.to_ratio([1.5], 5.0), [1.5e-3])
