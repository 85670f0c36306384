"""Strain to force with the plant calibration, and the tare that sets its zero."""

from __future__ import annotations

import numpy as np
import pytest

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError, TareRefusedError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration, tare_offsets

pytestmark = pytest.mark.unit

CALIBRATION = ForceCalibration(gains=(1.0e5, 2.0e5), offsets=(1.0e-4, -5.0e-5))


def test_force_is_the_gain_times_the_strain_above_the_zero_offset() -> None:
    force = CALIBRATION.force([[6.0e-4, 2.5e-4]])
    np.testing.assert_allclose(force, [[50.0, 60.0]], rtol=1e-12)


def test_strain_inverts_force() -> None:
    strain = np.array([[3.0e-4, -1.0e-4], [0.0, 7.0e-4]])
    np.testing.assert_allclose(CALIBRATION.strain(CALIBRATION.force(strain)), strain, rtol=1e-12)


def test_a_calibration_needs_one_finite_nonzero_gain_and_one_offset_per_gauge() -> None:
    with pytest.raises(ChainSettingsError, match="one of each per gauge"):
        ForceCalibration(gains=(1.0, 2.0), offsets=(0.0,))
    with pytest.raises(ChainSettingsError, match="must not be 0"):
        ForceCalibration(gains=(0.0,), offsets=(0.0,))
    with pytest.raises(ChainSettingsError, match="finite"):
        ForceCalibration(gains=(float("nan"),), offsets=(0.0,))


def test_tare_takes_the_mean_of_a_steady_unloaded_window() -> None:
    rng = np.random.default_rng(3)
    window = np.array([2.0e-5, -3.0e-5]) + rng.normal(0.0, 1.0e-7, size=(200, 2))
    offsets = tare_offsets(window, min_samples=100, max_deviation=1.0e-6)
    np.testing.assert_allclose(offsets, [2.0e-5, -3.0e-5], atol=2.0e-8)
    np.testing.assert_allclose(
        ForceCalibration(gains=CALIBRATION.gains, offsets=tuple(offsets))
        .force(window)
        .mean(axis=0),
        0.0,
        atol=1e-9,
    )


def test_tare_refuses_a_signal_that_is_not_steady_naming_the_gauge() -> None:
    window = np.zeros((200, 2))
    window[:, 1] = np.linspace(0.0, 1.0e-4, 200)  # someone is loading the belt
    with pytest.raises(TareRefusedError, match=r"not steady on gauge\(s\) \[1\]"):
        tare_offsets(window, min_samples=100, max_deviation=1.0e-6)


def test_tare_refuses_too_short_or_non_finite_windows() -> None:
    with pytest.raises(TareRefusedError, match="50 samples, need 100"):
        tare_offsets(np.zeros((50, 1)), min_samples=100, max_deviation=1.0)
    window = np.zeros((200, 1))
    window[7] = np.nan
    with pytest.raises(TareRefusedError, match="non-finite"):
        tare_offsets(window, min_samples=100, max_deviation=1.0)
