"""A calibrated prediction's interval: it covers the model's true value, and a new
measurement, at its nominal rate; the measured scatter of replicates is what they scatter by.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipe_conveyor_monitor.physics.calibration import (
    CalibrationData,
    fit,
    replicate_scatter,
)
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.prediction_interval import (
    FitUncertainty,
    pooled_scatter,
    student_quantile,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.unit

TRUTH = dataclasses.replace(ModelParameters(), fractal_dimension=2.6, scale=0.5)
SIZES = np.array([0.01, 0.02, 0.03, 0.04, 0.05] * 2)
FLOWS = np.array([100.0] * 5 + [160.0] * 5)
SPEED = np.full(10, 2.0)
NOISE = 0.05
"""Relative standard deviation of the simulated measurements."""
DRAWS = 500
COVERAGE_BAND = (0.92, 0.98)
"""Around 95 %: +-3 binomial standard deviations of 500 draws (0.0097 each)."""
PROBE = (0.035, 130.0, 2.0)
"""A feed between the rows (m, kg/s, m/s), where each draw's interval is checked."""


def noisy_fit(rng: np.random.Generator) -> tuple[LateralForceModel, FitUncertainty]:
    """The model fitted to the true forces at the rows' feeds, each measured with NOISE."""
    truth = LateralForceModel(TRUTH).predict(SIZES, FLOWS, SPEED)
    measured = truth * (1.0 + NOISE * rng.standard_normal(truth.shape))
    result = fit(CalibrationData(SIZES, FLOWS, measured, SPEED), ModelParameters())
    assert result.uncertainty is not None
    return LateralForceModel(result.parameters), result.uncertainty


def test_the_prediction_interval_covers_the_true_value_at_its_nominal_rate() -> None:
    rng = np.random.default_rng(20261225)
    true_force = float(LateralForceModel(TRUTH).predict(*PROBE))
    covered = 0
    for _ in range(DRAWS):
        model, uncertainty = noisy_fit(rng)
        predicted = float(model.predict(*PROBE))
        half = predicted * float(uncertainty.relative_half_width(PROBE[0], 0.25))
        covered += abs(predicted - true_force) <= half
    assert COVERAGE_BAND[0] <= covered / DRAWS <= COVERAGE_BAND[1]


def test_a_measurements_interval_covers_a_new_measurement_at_its_nominal_rate() -> None:
    rng = np.random.default_rng(7)
    true_force = float(LateralForceModel(TRUTH).predict(*PROBE))
    covered = 0
    for _ in range(DRAWS):
        model, uncertainty = noisy_fit(rng)
        predicted = float(model.predict(*PROBE))
        half = predicted * float(
            uncertainty.relative_half_width(PROBE[0], 0.25, scatter=uncertainty.residual_scatter)
        )
        new_measurement = true_force * (1.0 + NOISE * rng.standard_normal())
        covered += abs(new_measurement - predicted) <= half
    assert COVERAGE_BAND[0] <= covered / DRAWS <= COVERAGE_BAND[1]


def test_the_interval_is_narrowest_inside_the_sizes_fitted_and_widens_outside() -> None:
    _, uncertainty = noisy_fit(np.random.default_rng(3))
    widths = uncertainty.relative_half_width(np.array([0.002, 0.025, 0.2]), 0.25)
    assert widths[1] < widths[0]
    assert widths[1] < widths[2]


def test_the_default_covariance_is_the_fit_of_the_studys_table() -> None:
    forces = [31.5, 44.9, 57.2, 64.3, 70.1]
    sizes = np.array([0.01, 0.02, 0.03, 0.04, 0.05])
    study = CalibrationData(sizes, np.full(5, 600 / 3.6), np.array(forces), np.full(5, 2.0))
    fitted = fit(study, ModelParameters()).uncertainty
    assert fitted is not None
    assert dataclasses.asdict(FitUncertainty()) == pytest.approx(
        dataclasses.asdict(fitted), rel=1e-5
    )
    assert FitUncertainty().belongs_to(ModelParameters().fractal_dimension, ModelParameters().scale)


def test_a_covariance_is_of_its_own_fit_only() -> None:
    covariance = FitUncertainty()
    assert not covariance.belongs_to(2.5, covariance.scale)
    assert not covariance.belongs_to(covariance.fractal_dimension, 0.5)
    no_freedom = dataclasses.replace(covariance, degrees_of_freedom=0)
    assert not no_freedom.belongs_to(covariance.fractal_dimension, covariance.scale)


def test_the_student_quantile_is_the_tables() -> None:
    assert student_quantile(0.95, 3) == pytest.approx(3.182, abs=1e-3)
    assert student_quantile(0.95, 1000) == pytest.approx(1.962, abs=1e-3)


def test_replicate_rows_give_the_scatter_they_were_drawn_with() -> None:
    rng = np.random.default_rng(11)
    sizes = np.repeat([0.01, 0.03, 0.05], 400)
    forces = np.repeat([30.0, 50.0, 70.0], 400) * (1.0 + 0.04 * rng.standard_normal(1200))
    flows, speeds = np.full(1200, 120.0), np.full(1200, 2.0)
    scatter = replicate_scatter(CalibrationData(sizes, flows, forces, speeds))
    assert scatter is not None
    assert scatter.relative == pytest.approx(0.04, rel=0.06)
    assert (scatter.groups, scatter.degrees_of_freedom) == (3, 1197)


def test_rows_at_distinct_feeds_measure_no_scatter() -> None:
    data = CalibrationData(SIZES, FLOWS, np.full(10, 40.0), SPEED)
    assert replicate_scatter(data) is None


def test_pooled_scatter_weighs_groups_by_their_degrees_of_freedom_and_skips_singletons() -> None:
    scatter = pooled_scatter([10.0, 20.0, 5.0], [1.0, 4.0, 3.0], [3, 5, 1])
    assert scatter is not None
    # (2 x 0.1^2 + 4 x 0.2^2) / 6, the singleton left out
    assert scatter.relative == pytest.approx(np.sqrt((2 * 0.01 + 4 * 0.04) / 6))
    assert (scatter.groups, scatter.degrees_of_freedom) == (2, 6)
