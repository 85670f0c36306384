"""Plant parameters of the lateral-force predictor, with unit, range and meaning per field.

The metadata is the single description of each parameter: the node turns it into ROS
parameter descriptors, ``calibrate`` into a parameters file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from pipe_conveyor_monitor.physics.errors import NonPhysicalInputError
from pipe_conveyor_monitor.physics.janssen import FrictionOrdering

__all__ = [
    "ModelParameters",
    "ParameterSpec",
    "model_parameters_from",
    "model_parameters_to_mapping",
    "parameter_spec",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ParameterSpec:
    """What a parameter means: ``unit`` (SI, "1" when dimensionless) and the closed range
    [low, high] a plant may set; the model's own checks may be stricter (open intervals).
    """

    description: str
    unit: str
    low: float = -math.inf
    high: float = math.inf
    choices: tuple[str, ...] = ()
    """The values a string parameter may take (empty: any)."""


def _field(default: float, description: str, unit: str, low: float, high: float) -> Any:  # noqa: ANN401
    # Any, as dataclasses.field's own overloads return it where a default is expected.
    spec = ParameterSpec(description=description, unit=unit, low=low, high=high)
    return dataclasses.field(default=default, metadata={"spec": spec})


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModelParameters:
    """Defaults: the study's test rig (README, "The model"), calibrated on the study's DEM
    table with ``calibrate config/calibration/study_rig_dem.csv``.
    """

    fractal_dimension: float = _field(
        2.49406, "Q, fractal dimension of the crushed material (2 < Q < 3), fitted", "1", 2.0, 3.0
    )
    scale: float = _field(0.460476, "C, scale of the predictor, fitted", "1", 0.0, 1.0e3)
    inner_diameter: float = _field(0.25, "D1, inner diameter of the tube", "m", 0.05, 1.0)
    belt_thickness: float = _field(
        0.012, "belt thickness (D2 = D1 + 2 t); the study does not state it", "m", 0.001, 0.05
    )
    filling_height: float = _field(
        1.0, "h, height of the material column above the gauge", "m", 0.01, 100.0
    )
    bulk_density: float = _field(
        1200.0, "rho, bulk density of the material", "kg/m^3", 100.0, 5000.0
    )
    moisture_fraction: float = _field(
        0.0, "W, moisture mass fraction (0 <= W < 1); the study does not state it", "1", 0.0, 1.0
    )
    dynamic_coefficient: float = _field(
        1.0, "k_g = 1 + a_v / g, vertical acceleration of the column (1: none)", "1", 1.0, 5.0
    )
    material_friction: float = _field(
        0.6, "f1, static friction material-material (coal-coal)", "1", 0.0, 2.0
    )
    belt_friction: float = _field(
        0.5, "f2, static friction material-belt (coal-rubber)", "1", 0.0, 2.0
    )
    friction_ordering: FrictionOrdering = dataclasses.field(
        default=FrictionOrdering.WALKER,
        metadata={
            "spec": ParameterSpec(
                description=(
                    "radicand of eq. 2: 'walker' = f1^2 - f2^2 (Walker/Janssen), "
                    "'as_published' = f2^2 - f1^2 (negative for f1 > f2)"
                ),
                unit="",
                choices=tuple(m.value for m in FrictionOrdering),
            )
        },
    )


def parameter_spec(field: dataclasses.Field[Any]) -> ParameterSpec:
    """The ParameterSpec attached to a field of :class:`ModelParameters`."""
    spec = field.metadata["spec"]
    assert isinstance(spec, ParameterSpec)
    return spec


def model_parameters_from(values: Mapping[str, Any]) -> ModelParameters:
    """ModelParameters from parameter values by name (e.g. a ROS parameters file); names
    that are not model parameters are ignored, missing ones take the default.

    Raises:
        NonPhysicalInputError: a value has the wrong type, or the friction ordering is unknown.
    """
    kwargs: dict[str, Any] = {}
    for field in dataclasses.fields(ModelParameters):
        if field.name not in values:
            continue
        value = values[field.name]
        if field.name == "friction_ordering":
            choices = {m.value: m for m in FrictionOrdering}
            if value not in choices:
                raise NonPhysicalInputError(
                    f"friction_ordering must be one of {sorted(choices)}, got {value!r}"
                )
            kwargs[field.name] = choices[value]
        elif isinstance(value, bool) or not isinstance(value, int | float):
            raise NonPhysicalInputError(f"{field.name} must be a number, got {value!r}")
        else:
            kwargs[field.name] = float(value)
    return ModelParameters(**kwargs)


def model_parameters_to_mapping(parameters: ModelParameters) -> dict[str, float | str]:
    """The inverse of :func:`model_parameters_from`: plain values by parameter name."""
    return {
        field.name: (value.value if isinstance(value, FrictionOrdering) else value)
        for field in dataclasses.fields(parameters)
        for value in [getattr(parameters, field.name)]
    }
