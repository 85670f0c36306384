"""The calibrated predictor: the study's table, its structure, and its refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipe_conveyor_monitor.core.settings import declared_settings
from pipe_conveyor_monitor.physics.errors import (
    ModelDomainError,
    NegativeRadicandError,
    NonFiniteInputError,
    NonPhysicalInputError,
)
from pipe_conveyor_monitor.physics.fill import fill_ratio
from pipe_conveyor_monitor.physics.janssen import FrictionOrdering
from pipe_conveyor_monitor.physics.parameters import (
    ModelParameters,
    model_parameters_from,
    model_parameters_to_mapping,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

pytestmark = pytest.mark.unit

RATED_FLOW = 600 / 3.6  # kg/s
STUDY_SIZES = np.array([0.01, 0.02, 0.03, 0.04, 0.05])
STUDY_FORCES = np.array([31.5, 44.9, 57.2, 64.3, 70.1])
MODEL = LateralForceModel(ModelParameters())


def test_default_parameters_reproduce_the_studys_table_within_4_percent() -> None:
    predicted = MODEL.predict(STUDY_SIZES, RATED_FLOW, 2.0)
    assert np.max(np.abs(predicted / STUDY_FORCES - 1)) < 0.04


def test_force_rises_with_particle_size_in_shrinking_steps() -> None:
    steps = np.diff(MODEL.predict(STUDY_SIZES, RATED_FLOW, 2.0))
    assert np.all(steps > 0)
    assert np.all(np.diff(steps) < 0)


def test_force_is_proportional_to_the_material_in_the_section() -> None:
    base = float(MODEL.predict(0.03, RATED_FLOW, 2.0))
    assert float(MODEL.predict(0.03, RATED_FLOW / 2, 2.0)) == pytest.approx(base / 2)
    assert float(MODEL.predict(0.03, RATED_FLOW, 4.0)) == pytest.approx(base / 2)
    assert float(MODEL.predict(0.03, 0.0, 2.0)) == 0.0


def test_moisture_and_density_enter_as_eq_12_and_eq_7_say() -> None:
    wet = LateralForceModel(dataclasses.replace(ModelParameters(), moisture_fraction=0.2))
    base = float(MODEL.predict(0.03, RATED_FLOW, 2.0))
    assert float(wet.predict(0.03, RATED_FLOW, 2.0)) == pytest.approx(base / 0.8)
    dense = LateralForceModel(dataclasses.replace(ModelParameters(), bulk_density=2400.0))
    # twice the stress, half the fill ratio for the same mass flow
    assert float(dense.predict(0.03, RATED_FLOW, 2.0)) == pytest.approx(base)


def test_the_printed_friction_ordering_cannot_build_a_model_for_coal_on_rubber() -> None:
    printed = dataclasses.replace(
        ModelParameters(), friction_ordering=FrictionOrdering.AS_PUBLISHED
    )
    with pytest.raises(NegativeRadicandError):
        LateralForceModel(printed)


@pytest.mark.parametrize(
    ("size", "flow", "speed", "error"),
    [
        (0.0, RATED_FLOW, 2.0, NonPhysicalInputError),
        (0.03, -1.0, 2.0, NonPhysicalInputError),
        (0.03, RATED_FLOW, 0.0, NonPhysicalInputError),
        (float("nan"), RATED_FLOW, 2.0, NonFiniteInputError),
        (0.03, float("inf"), 2.0, NonFiniteInputError),
    ],
)
def test_non_physical_feed_is_a_named_error_not_a_nan(
    size: float, flow: float, speed: float, error: type[Exception]
) -> None:
    with pytest.raises(error):
        MODEL.predict(size, flow, speed)


@given(
    size=st.floats(1e-4, 0.5),
    flow=st.floats(0.0, 1e3),
    speed=st.floats(0.01, 20.0),
)
def test_every_physical_feed_gives_a_finite_non_negative_force(
    size: float, flow: float, speed: float
) -> None:
    force = float(MODEL.predict(size, flow, speed))
    assert np.isfinite(force)
    assert force >= 0.0


def test_parameters_round_trip_through_a_plain_mapping() -> None:
    parameters = dataclasses.replace(
        ModelParameters(), scale=0.7, friction_ordering=FrictionOrdering.AS_PUBLISHED
    )
    assert model_parameters_from(model_parameters_to_mapping(parameters)) == parameters


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"friction_ordering": "swapped"}, "friction_ordering must be one of"),
        ({"scale": "big"}, "scale must be a number"),
    ],
)
def test_parameter_values_of_the_wrong_kind_are_named_errors(
    values: dict[str, object], match: str
) -> None:
    with pytest.raises(NonPhysicalInputError, match=match):
        model_parameters_from(values)


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=500, deadline=None)
@given(size=finite, flow=finite, speed=finite)
def test_any_finite_feed_gives_a_finite_force_or_a_named_error(
    size: float, flow: float, speed: float
) -> None:
    try:
        force = MODEL.predict(size, flow, speed)
    except ModelDomainError:
        return
    assert np.isfinite(force).all()


@settings(max_examples=500, deadline=None)
@given(flow=finite, speed=finite, density=finite, diameter=finite)
def test_any_finite_fill_ratio_input_gives_a_finite_ratio_or_a_named_error(
    flow: float, speed: float, density: float, diameter: float
) -> None:
    try:
        ratio = fill_ratio(flow, bulk_density=density, belt_speed=speed, inner_diameter=diameter)
    except ModelDomainError:
        return
    assert np.isfinite(ratio).all()


def finite_or_refused(
    values: dict[str, float], ordering: FrictionOrdering, feed: tuple[float, float, float]
) -> bool:
    """True if the model these parameters build predicts ``feed`` (finite, asserted here),
    False if it refuses the parameters or the feed with a named error.
    """
    try:
        model = LateralForceModel(ModelParameters(**values, friction_ordering=ordering))
        force = model.predict(*feed)
    except ModelDomainError:
        return False
    assert np.isfinite(force).all()
    return True


PHYSICAL_FEED = st.tuples(st.floats(1e-4, 0.2), st.floats(0.0, 1e3), st.floats(0.01, 20.0))
"""Sizes below the smallest declared tube, any flow, the belt speeds a node takes."""


def test_any_finite_parameters_build_a_model_that_predicts_finite_or_a_named_error() -> None:
    outcomes: list[bool] = []

    @settings(max_examples=500, deadline=None)
    @given(
        values=st.fixed_dictionaries(
            {
                field.name: finite
                for field in dataclasses.fields(ModelParameters)
                if field.name != "friction_ordering"
            }
        ),
        ordering=st.sampled_from(list(FrictionOrdering)),
        feed=st.tuples(finite, finite, finite),
    )
    def any_finite(
        values: dict[str, float], ordering: FrictionOrdering, feed: tuple[float, float, float]
    ) -> None:
        outcomes.append(finite_or_refused(values, ordering, feed))

    any_finite()
    assert outcomes.count(False) > 0  # the hostile corners were reached and refused


def test_parameters_anywhere_in_their_declared_ranges_predict_finite_or_a_named_error() -> None:
    """What `ros2 param set` can reach (the descriptors' ranges), with a physical feed: never
    a NaN; refused only as the model's named defects, and a good share predicted (37 % of
    1000 in one run: the eq. 2 radicand turns negative over much of the friction ranges; a
    model that refused everything would pass the first half alone).
    """
    outcomes: list[bool] = []

    @settings(max_examples=1000, deadline=None)
    @given(
        values=st.fixed_dictionaries(
            {
                declared.name: st.floats(declared.spec.low, declared.spec.high)
                for declared in declared_settings(ModelParameters())
                if declared.name != "friction_ordering"
            }
        ),
        ordering=st.sampled_from(list(FrictionOrdering)),
        feed=PHYSICAL_FEED,
    )
    def in_ranges(
        values: dict[str, float], ordering: FrictionOrdering, feed: tuple[float, float, float]
    ) -> None:
        outcomes.append(finite_or_refused(values, ordering, feed))

    in_ranges()
    assert outcomes.count(True) > len(outcomes) / 10, f"{outcomes.count(True)} of {len(outcomes)}"
