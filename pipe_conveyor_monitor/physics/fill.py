"""Fill ratio of the tube from the feed: the share of the inner cross-section the material
needs at the current feed rate and belt speed. Above 1 the tube cannot carry the feed.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.physics.validation import (
    finite_result,
    require_non_negative,
    require_positive,
)

__all__ = ["fill_ratio", "tube_cross_section"]

FloatArray = npt.NDArray[np.float64]


def tube_cross_section(inner_diameter: npt.ArrayLike) -> FloatArray:
    """Inner cross-section of the tube, pi D1^2 / 4, in m^2."""
    d1 = require_positive("inner diameter D1", inner_diameter, "m")
    return finite_result("tube cross-section", lambda: np.pi * d1**2 / 4.0)


def fill_ratio(
    mass_flow: npt.ArrayLike,
    *,
    bulk_density: npt.ArrayLike,
    belt_speed: npt.ArrayLike,
    inner_diameter: npt.ArrayLike,
) -> FloatArray:
    """Fill ratio phi = (m_dot / (rho_b v)) / (pi D1^2 / 4), dimensionless.

    ``mass_flow`` m_dot in kg/s (>= 0), ``bulk_density`` rho_b in kg/m^3, ``belt_speed`` v in
    m/s, ``inner_diameter`` D1 in m. The study rig at rated feed (600 t/h, 2 m/s,
    1200 kg/m^3, 250 mm) gives 1.41.

    Raises:
        NonFiniteResultError: the inputs are finite but the ratio overflows.
    """
    m_dot = require_non_negative("mass flow", mass_flow, "kg/s")
    rho = require_positive("bulk density", bulk_density, "kg/m^3")
    v = require_positive("belt speed", belt_speed, "m/s")
    area = tube_cross_section(inner_diameter)
    return finite_result("fill ratio", lambda: m_dot / (rho * v) / area)
