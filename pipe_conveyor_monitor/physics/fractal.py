"""Fractal particle-size relations (eq. 9-11) and the study's analytical form (eq. 12).

Symbols and units (SI): d particle size, m; Q fractal dimension of the crushed material,
2 < Q < 3; W moisture (mass) fraction, 0 <= W < 1; D1 inner tube diameter, m; h filling
height, m; rho density, kg/m^3; a_v vertical acceleration of the material, m/s^2.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.physics.janssen import (
    STANDARD_GRAVITY,
    collapse_coefficient,
    require_positive_friction_balance,
)
from pipe_conveyor_monitor.physics.validation import (
    require_finite,
    require_in_range,
    require_positive,
)

__all__ = [
    "analytical_lateral_stress",
    "fractal_dimension_from_crushing",
    "particle_count_in_section",
    "require_fractal_dimension",
    "require_moisture_fraction",
    "size_distribution_count",
]

FloatArray = npt.NDArray[np.float64]


def require_fractal_dimension(value: npt.ArrayLike) -> FloatArray:
    """Q as a float array, raising NonPhysicalInputError unless 2 < Q < 3."""
    return require_in_range(
        "fractal dimension Q", value, 2.0, 3.0, low_inclusive=False, high_inclusive=False
    )


def require_moisture_fraction(value: npt.ArrayLike) -> FloatArray:
    """W as a float array, raising NonPhysicalInputError unless 0 <= W < 1."""
    return require_in_range(
        "moisture fraction W", value, 0.0, 1.0, low_inclusive=True, high_inclusive=False
    )


def fractal_dimension_from_crushing(
    pieces: npt.ArrayLike, size_ratio: npt.ArrayLike, exponent: npt.ArrayLike
) -> FloatArray:
    """Q = w + ln P / ln b for a crushing rule that turns one particle into P b^w pieces of
    size 1/b (``pieces`` P > 0, ``size_ratio`` b > 1, ``exponent`` w; all dimensionless).
    The result is not range-checked: a rule outside 2 < Q < 3 is the caller's finding.
    """
    p = require_positive("pieces P", pieces)
    b = require_in_range(
        "size ratio b", size_ratio, 1.0, np.inf, low_inclusive=False, high_inclusive=False
    )
    w = require_finite("exponent w", exponent)
    return np.asarray(w + np.log(p) / np.log(b), dtype=np.float64)


def size_distribution_count(
    particle_size: npt.ArrayLike, fractal_dimension: npt.ArrayLike, normalisation: npt.ArrayLike
) -> FloatArray:
    """Eq. 9: number of particles of size d, N(d) = K d^(-Q).

    K (in m^Q) has no value of its own: it grows with the amount of material in the section
    and is fixed by calibration (DOMAIN.md, last defect).
    """
    d = require_positive("particle size d", particle_size, "m")
    q = require_fractal_dimension(fractal_dimension)
    k = require_positive("normalisation K", normalisation)
    return np.asarray(k * d ** (-q), dtype=np.float64)


def particle_count_in_section(
    particle_size: npt.ArrayLike,
    inner_diameter: npt.ArrayLike,
    filling_height: npt.ArrayLike,
    moisture_fraction: npt.ArrayLike,
) -> FloatArray:
    """Eq. 10-11: count of spherical particles of size d that fill the column, from
    N (4 pi / 3) (d / 2)^3 = (pi D1^2 / 4) h (1 - W)  (dimensionless count).
    """
    d = require_positive("particle size d", particle_size, "m")
    d1 = require_positive("inner diameter D1", inner_diameter, "m")
    h = require_positive("filling height h", filling_height, "m")
    w = require_moisture_fraction(moisture_fraction)
    material_volume = np.pi * d1**2 / 4.0 * h * (1.0 - w)
    particle_volume = 4.0 * np.pi / 3.0 * (d / 2.0) ** 3
    return np.asarray(material_volume / particle_volume, dtype=np.float64)


def analytical_lateral_stress(
    particle_size: npt.ArrayLike,
    fractal_dimension: npt.ArrayLike,
    *,
    acceleration: npt.ArrayLike,
    filling_height: npt.ArrayLike,
    density: npt.ArrayLike,
    moisture_fraction: npt.ArrayLike,
    friction_balance: npt.ArrayLike,
) -> FloatArray:
    """Eq. 12, as printed: sigma_c = [a_v / (1 - exp(-a_v h))] rho g d^(3-Q)
    / (6 (1 - W) (f2 L2 - f1 L1)).

    The bracket equals 1 / (mu h) with mu from eq. 4, which is how it is evaluated, so that
    a_v -> 0 gives 1 / h exactly. Its units are not those of a stress (d^(3-Q) carries no
    scale), which is why the calibrated predictor keeps its structure, not its magnitude.

    Raises:
        FrictionBalanceError: f2 L2 - f1 L1 <= 0 (the stress would be negative or unbounded).
    """
    d = require_positive("particle size d", particle_size, "m")
    q = require_fractal_dimension(fractal_dimension)
    h = require_positive("filling height h", filling_height, "m")
    rho = require_positive("density rho", density, "kg/m^3")
    w = require_moisture_fraction(moisture_fraction)
    balance = require_positive_friction_balance(friction_balance, "eq. 12")
    mu = collapse_coefficient(acceleration, h)
    bracket = 1.0 / (mu * h)
    return np.asarray(
        bracket * rho * STANDARD_GRAVITY * d ** (3.0 - q) / (6.0 * (1.0 - w) * balance),
        dtype=np.float64,
    )
