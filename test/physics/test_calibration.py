"""Fitting Q and C: the study's table, exact recovery, and data that cannot determine them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipe_conveyor_monitor.physics.calibration import CalibrationError, CalibrationPoint, fit
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

RATED_FLOW = 600 / 3.6
STUDY_TABLE = [
    CalibrationPoint(particle_size=d, mass_flow=RATED_FLOW, lateral_force=f)
    for d, f in [(0.01, 31.5), (0.02, 44.9), (0.03, 57.2), (0.04, 64.3), (0.05, 70.1)]
]


def test_the_studys_table_gives_q_249_within_3_2_percent() -> None:
    """A power law fitted to the study's table gives Q = 2.49 and errors within 3.2 %."""
    result = fit(STUDY_TABLE, ModelParameters(), belt_speed=2.0)
    assert result.parameters.fractal_dimension == pytest.approx(2.49, abs=0.005)
    assert max(abs(e.relative_error) for e in result.fitted_points) < 0.033
    assert result.fractal_dimension_stderr is not None
    assert 0 < result.fractal_dimension_stderr < 0.05
    assert result.scale_stderr is not None
    assert 0 < result.scale_stderr < 0.1 * result.parameters.scale


def test_the_shipped_defaults_are_the_fit_of_the_studys_table() -> None:
    fitted = fit(STUDY_TABLE, ModelParameters(), belt_speed=2.0).parameters
    defaults = ModelParameters()
    assert defaults.fractal_dimension == pytest.approx(fitted.fractal_dimension, rel=1e-5)
    assert defaults.scale == pytest.approx(fitted.scale, rel=1e-5)


def test_data_made_by_the_model_are_recovered_exactly_across_feed_rates() -> None:
    truth = dataclasses.replace(ModelParameters(), fractal_dimension=2.7, scale=1.3)
    model = LateralForceModel(truth)
    points = [
        CalibrationPoint(
            particle_size=d, mass_flow=m, lateral_force=float(model.predict(d, m, 2.5))
        )
        for d in (0.005, 0.02, 0.06)
        for m in (40.0, 120.0)
    ]
    result = fit(points, ModelParameters(), belt_speed=2.5)
    assert result.parameters.fractal_dimension == pytest.approx(2.7, rel=1e-9)
    assert result.parameters.scale == pytest.approx(1.3, rel=1e-9)
    assert np.allclose([e.relative_error for e in result.fitted_points], 0.0, atol=1e-9)


def test_two_points_fit_exactly_but_have_no_standard_errors() -> None:
    result = fit(STUDY_TABLE[:2], ModelParameters(), belt_speed=2.0)
    assert result.fractal_dimension_stderr is None
    assert result.scale_stderr is None
    assert max(abs(e.relative_error) for e in result.fitted_points) < 1e-9


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (STUDY_TABLE[:1], "cannot determine 2 parameters"),
        (
            [STUDY_TABLE[0], dataclasses.replace(STUDY_TABLE[0], lateral_force=40.0)],
            "same particle size",
        ),
        (
            [STUDY_TABLE[0], dataclasses.replace(STUDY_TABLE[1], lateral_force=0.0)],
            "forces must be > 0",
        ),
        ([STUDY_TABLE[0], dataclasses.replace(STUDY_TABLE[1], lateral_force=10.0)], "bound of Q"),
    ],
)
def test_data_that_cannot_determine_q_and_c_are_refused_by_name(
    points: list[CalibrationPoint], match: str
) -> None:
    with pytest.raises(CalibrationError, match=match):
        fit(points, ModelParameters(), belt_speed=2.0)
