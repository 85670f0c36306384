"""Quarter-bridge conversion against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge

pytestmark = pytest.mark.unit


def test_minus_one_millivolt_per_volt_is_2004_microstrain_at_gauge_factor_2() -> None:
    """Vr = -0.001: strain = 0.004 / (2 x 0.998) = 2.004e-3."""
    assert float(QuarterBridge().strain(-0.001)) == pytest.approx(0.004 / 1.996, rel=1e-12)


def test_lead_resistance_scales_the_strain_by_one_plus_its_share() -> None:
    """1.2 ohm of lead on a 120 ohm gauge reads 1 % low without the correction."""
    plain = float(QuarterBridge().strain(-0.0005))
    corrected = float(QuarterBridge(lead_resistance=1.2).strain(-0.0005))
    assert corrected == pytest.approx(1.01 * plain, rel=1e-12)


def test_an_unstrained_bridge_reads_zero_and_nan_stays_nan() -> None:
    strain = QuarterBridge().strain(np.array([0.0, math.nan]))
    assert strain[0] == 0.0
    assert math.isnan(strain[1])


@pytest.mark.parametrize("field", ["gauge_factor", "gauge_resistance"])
def test_non_positive_bridge_constants_are_refused(field: str) -> None:
    with pytest.raises(ChainSettingsError, match=f"{field} must be > 0"):
        QuarterBridge(**{field: 0.0})


def test_ratio_inverts_strain_with_lead_correction() -> None:
    bridge = QuarterBridge(lead_resistance=1.5)
    strain = np.array([-2.0e-3, 0.0, 5.0e-4, 3.0e-3])
    np.testing.assert_allclose(bridge.strain(bridge.ratio(strain)), strain, rtol=1e-12)
