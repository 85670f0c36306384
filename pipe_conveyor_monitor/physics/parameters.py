"""Plant parameters of the lateral-force predictor, with unit, range and meaning per field.

The declaration is the single description of each parameter: the node turns it into ROS
parameters and their descriptors, ``calibrate`` into a parameters file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from pipe_conveyor_monitor.core.settings import (
    SettingValueError,
    declared_settings,
    setting,
    settings_from,
)
from pipe_conveyor_monitor.physics.errors import NonPhysicalInputError
from pipe_conveyor_monitor.physics.janssen import FrictionOrdering

__all__ = ["ModelParameters", "model_parameters_from", "model_parameters_to_mapping"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModelParameters:
    """Defaults: the study's test rig (docs/model.md), calibrated on the study's DEM
    table with ``calibrate config/calibration/study_rig_dem.csv``.
    """

    fractal_dimension: float = setting(
        2.49406, "Q, fractal dimension of the crushed material (2 < Q < 3), fitted", "1", 2.0, 3.0
    )
    scale: float = setting(0.460476, "C, scale of the predictor, fitted", "1", 0.0, 1.0e3)
    inner_diameter: float = setting(0.25, "D1, inner diameter of the tube", "m", 0.05, 1.0)
    belt_thickness: float = setting(
        0.012, "belt thickness (D2 = D1 + 2 t); the study does not state it", "m", 0.001, 0.05
    )
    filling_height: float = setting(
        1.0, "h, height of the material column above the gauge", "m", 0.01, 100.0
    )
    bulk_density: float = setting(
        1200.0, "rho, bulk density of the material", "kg/m^3", 100.0, 5000.0
    )
    moisture_fraction: float = setting(
        0.0, "W, moisture mass fraction (0 <= W < 1); the study does not state it", "1", 0.0, 1.0
    )
    dynamic_coefficient: float = setting(
        1.0, "k_g = 1 + a_v / g, vertical acceleration of the column (1: none)", "1", 1.0, 5.0
    )
    material_friction: float = setting(
        0.6, "f1, static friction material-material (coal-coal)", "1", 0.0, 2.0
    )
    belt_friction: float = setting(
        0.5, "f2, static friction material-belt (coal-rubber)", "1", 0.0, 2.0
    )
    friction_ordering: FrictionOrdering = setting(
        FrictionOrdering.WALKER,
        "radicand of eq. 2: 'walker' = f1^2 - f2^2 (Walker/Janssen), "
        "'as_published' = f2^2 - f1^2 (negative for f1 > f2)",
    )


def model_parameters_from(values: Mapping[str, Any]) -> ModelParameters:
    """ModelParameters from parameter values by name (e.g. a ROS parameters file); names
    that are not model parameters are ignored, missing ones take the default.

    Raises:
        NonPhysicalInputError: a value has the wrong type, or the friction ordering is unknown.
    """
    try:
        return settings_from(ModelParameters, values)
    except SettingValueError as error:
        raise NonPhysicalInputError(str(error)) from None


def model_parameters_to_mapping(parameters: ModelParameters) -> dict[str, float | str]:
    """The inverse of :func:`model_parameters_from`: plain values by parameter name."""
    return {declared.name: declared.default for declared in declared_settings(parameters)}
