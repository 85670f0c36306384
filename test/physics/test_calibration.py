"""Fitting Q and C: the study's table, exact recovery, doubts named, and data that cannot
determine them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipe_conveyor_monitor.physics.calibration import (
    CalibrationData,
    CalibrationError,
    CalibrationPoint,
    Doubt,
    fit,
)
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.unit

RATED_FLOW = 600 / 3.6
STUDY_TABLE = [
    CalibrationPoint(particle_size=d, mass_flow=RATED_FLOW, lateral_force=f)
    for d, f in [(0.01, 31.5), (0.02, 44.9), (0.03, 57.2), (0.04, 64.3), (0.05, 70.1)]
]


def test_the_studys_table_gives_q_249_within_3_2_percent() -> None:
    """A power law fitted to the study's table gives Q = 2.49 and errors within 3.2 %."""
    result = fit(CalibrationData.of(STUDY_TABLE, belt_speed=2.0), ModelParameters())
    assert result.parameters.fractal_dimension == pytest.approx(2.49, abs=0.005)
    assert np.max(np.abs(result.relative_error)) < 0.033
    assert result.fractal_dimension_stderr is not None
    assert 0 < result.fractal_dimension_stderr < 0.05
    assert result.scale_stderr is not None
    assert 0 < result.scale_stderr < 0.1 * result.parameters.scale
    assert result.warnings == ()


def test_the_shipped_defaults_are_the_fit_of_the_studys_table() -> None:
    result = fit(CalibrationData.of(STUDY_TABLE, belt_speed=2.0), ModelParameters())
    defaults = ModelParameters()
    assert defaults.fractal_dimension == pytest.approx(
        result.parameters.fractal_dimension, rel=1e-5
    )
    assert defaults.scale == pytest.approx(result.parameters.scale, rel=1e-5)


def test_data_made_by_the_model_are_recovered_exactly_across_feed_rates_and_speeds() -> None:
    truth = dataclasses.replace(ModelParameters(), fractal_dimension=2.7, scale=1.3)
    model = LateralForceModel(truth)
    points = [
        CalibrationPoint(
            particle_size=d, mass_flow=m, lateral_force=float(model.predict(d, m, v)), belt_speed=v
        )
        for d in (0.005, 0.02, 0.06)
        for m, v in ((40.0, 2.5), (120.0, 1.5))
    ]
    result = fit(CalibrationData.of(points, belt_speed=99.0), ModelParameters())
    assert result.parameters.fractal_dimension == pytest.approx(2.7, rel=1e-9)
    assert result.parameters.scale == pytest.approx(1.3, rel=1e-9)
    assert np.allclose(result.relative_error, 0.0, atol=1e-9)


def test_two_points_fit_exactly_but_have_no_standard_errors() -> None:
    result = fit(CalibrationData.of(STUDY_TABLE[:2], belt_speed=2.0), ModelParameters())
    assert result.fractal_dimension_stderr is None
    assert result.scale_stderr is None
    assert np.max(np.abs(result.relative_error)) < 1e-9
    assert [w.doubt for w in result.warnings] == [Doubt.TWO_SIZES_ONLY]


def test_repeated_rows_add_no_degrees_of_freedom_and_are_named() -> None:
    rows = [STUDY_TABLE[0], STUDY_TABLE[4]] * 3  # two operating points, three times each
    result = fit(CalibrationData.of(rows, belt_speed=2.0), ModelParameters())
    assert result.fractal_dimension_stderr is None  # not 7e-16
    (duplicates,) = [w for w in result.warnings if w.doubt is Doubt.DUPLICATE_ROWS]
    assert duplicates.rows == (2, 3, 4, 5)


def test_an_outlying_row_is_named_with_the_rule_that_found_it() -> None:
    rows = [*STUDY_TABLE, dataclasses.replace(STUDY_TABLE[2], lateral_force=2900.0)]
    result = fit(CalibrationData.of(rows, belt_speed=2.0), ModelParameters())
    (outliers,) = [w for w in result.warnings if w.doubt is Doubt.OUTLIERS]
    assert outliers.rows == (5,)
    assert "modified z-score exceeds 3.5 (Iglewicz and Hoaglin) and that lies more than 10 %" in (
        outliers.message
    )
    assert "worst -9" in outliers.message  # the 2900 N row is fitted about -98 %


def test_forces_that_hardly_grow_with_size_put_q_near_its_bound_and_say_so() -> None:
    flat = [
        dataclasses.replace(p, lateral_force=50.0 + k * 1e-3) for k, p in enumerate(STUDY_TABLE)
    ]
    result = fit(CalibrationData.of(flat, belt_speed=2.0), ModelParameters())
    assert result.parameters.fractal_dimension > 2.99
    (near,) = [w for w in result.warnings if w.doubt is Doubt.Q_NEAR_BOUND]
    assert "its bound 3" in near.message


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
        (
            [STUDY_TABLE[0], dataclasses.replace(STUDY_TABLE[1], mass_flow=0.0)],
            "a mass flow of 0 kg/s predicts no force",
        ),
        ([STUDY_TABLE[0], dataclasses.replace(STUDY_TABLE[1], lateral_force=10.0)], "bound of Q"),
    ],
)
def test_data_that_cannot_determine_q_and_c_are_refused_by_name(
    points: list[CalibrationPoint], match: str
) -> None:
    with pytest.raises(CalibrationError, match=match):
        fit(CalibrationData.of(points, belt_speed=2.0), ModelParameters())
