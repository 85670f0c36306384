"""Janssen-type stress equations of the study (eq. 2 and 4-7), vectorised over numpy arrays.

Symbols and units (SI): f1 material-material friction, f2 material-belt friction (both
dimensionless); D1 inner tube diameter, m; L1 = pi D1 and L2 = pi D2 the inner and outer
perimeters, m, with D2 = D1 + 2 x belt thickness; rho material density, kg/m^3; h filling
height, m; a vertical acceleration of the material, m/s^2.

Deviations from the published text, each deliberate:

* Eq. 2 as printed takes sqrt(f2^2 - f1^2), which is imaginary for the study's own
  frictions (f1 = 0.6 > f2 = 0.5). :class:`FrictionOrdering` makes the caller choose between
  the printed form and the Walker/Janssen ordering sqrt(f1^2 - f2^2); there is no default.
* Eq. 4 puts a h (an acceleration times a height, m^2/s^2) inside exp(); it is implemented
  as printed, with a in m/s^2 and h in m, because the study calibrated against that form.
* Eq. 7 is implemented as printed, for either sign of a'. Solving the layer balance of
  eq. 6 exactly gives the limit rho g n / a' and the rate a' / mu instead; the two agree
  only for mu = 1.
* Eq. 8, the deep-column limit rho g pi D1^2 / (4 mu (f2 L2 - f1 L1)) of eq. 7, is not
  implemented: for coal on rubber f2 L2 - f1 L1 < 0 and the limit does not exist (eq. 7
  grows without bound with depth). The predictor uses eq. 7 at the filling height.
"""

from __future__ import annotations

import enum

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.physics.errors import NegativeRadicandError
from pipe_conveyor_monitor.physics.validation import (
    finite_result,
    require_finite,
    require_in_range,
    require_non_negative,
    require_positive,
)

__all__ = [
    "STANDARD_GRAVITY",
    "FrictionOrdering",
    "acceleration_from_dynamic_coefficient",
    "collapse_coefficient",
    "janssen_coefficient",
    "lateral_stress",
    "stress_ratio",
    "wall_friction_balance",
]

FloatArray = npt.NDArray[np.float64]
STANDARD_GRAVITY: float = 9.80665
"""g, m/s^2: the standard acceleration of gravity, exact by definition (CGPM 1901, as
scipy.constants.g has it)."""


class FrictionOrdering(enum.Enum):
    """Which friction difference sits under the inner square root of eq. 2."""

    AS_PUBLISHED = "as_published"
    """sqrt(f2^2 - f1^2), as printed; real only when belt friction f2 >= material friction f1."""

    WALKER = "walker"
    """sqrt(f1^2 - f2^2): internal friction squared minus wall friction squared, as in
    Walker/Janssen-type ratios; real when f1 >= f2, as for coal on rubber."""


def stress_ratio(
    material_friction: npt.ArrayLike,
    belt_friction: npt.ArrayLike,
    *,
    ordering: FrictionOrdering,
) -> FloatArray:
    """Eq. 2: ratio n = sigma_c / sigma of lateral to vertical stress (dimensionless).

    n = 1 / (1 + 2 f2^2 + 2 sqrt(1 + f2^2) (f2 + sqrt(r))), with r = f2^2 - f1^2 as printed
    or r = f1^2 - f2^2 with :attr:`FrictionOrdering.WALKER`.

    Raises:
        NegativeRadicandError: r < 0 for the chosen ordering (n would not be real).
    """
    f1 = require_non_negative("material friction f1", material_friction)
    f2 = require_non_negative("belt friction f2", belt_friction)
    published = ordering is FrictionOrdering.AS_PUBLISHED
    radicand = f2**2 - f1**2 if published else f1**2 - f2**2
    if np.any(radicand < 0.0):
        raise NegativeRadicandError(
            f"eq. 2 radicand {_radicand_text(ordering)} is negative for f1={f1}, f2={f2} "
            f"(ordering {ordering.value!r}); n is not real"
        )
    return np.asarray(
        1.0 / (1.0 + 2.0 * f2**2 + 2.0 * np.sqrt(1.0 + f2**2) * (f2 + np.sqrt(radicand))),
        dtype=np.float64,
    )


def acceleration_from_dynamic_coefficient(dynamic_coefficient: npt.ArrayLike) -> FloatArray:
    """Vertical acceleration a_v = (k_g - 1) g, m/s^2, from the dynamic coefficient k_g >= 1."""
    k_g = require_in_range(
        "dynamic coefficient k_g",
        dynamic_coefficient,
        1.0,
        np.inf,
        low_inclusive=True,
        high_inclusive=False,
    )
    return np.asarray((k_g - 1.0) * STANDARD_GRAVITY, dtype=np.float64)


def collapse_coefficient(acceleration: npt.ArrayLike, height: npt.ArrayLike) -> FloatArray:
    """Eq. 4: collapse coefficient mu = (1 - exp(-a h)) / (a h) of a moving column.

    ``acceleration`` a in m/s^2, ``height`` h in m (the product is dimensionally a defect of
    the study, kept as printed). Evaluated as -expm1(-x) / x, which is exact as x -> 0 and
    equals 1 at x = 0.
    """
    a = require_finite("vertical acceleration a", acceleration)
    h = require_positive("filling height h", height, "m")
    return finite_result("collapse coefficient mu", lambda: _relaxation(a * h))


def wall_friction_balance(
    material_friction: npt.ArrayLike,
    belt_friction: npt.ArrayLike,
    inner_diameter: npt.ArrayLike,
    belt_thickness: npt.ArrayLike,
) -> FloatArray:
    """f2 L2 - f1 L1 in m: belt friction on the outer perimeter minus material friction on
    the inner one (L1 = pi D1, L2 = pi (D1 + 2 t)). Negative for coal on rubber at any
    realistic belt thickness, which is the regime eq. 5-8 and 12 cannot handle.
    """
    f1 = require_non_negative("material friction f1", material_friction)
    f2 = require_non_negative("belt friction f2", belt_friction)
    d1 = require_positive("inner diameter D1", inner_diameter, "m")
    t = require_positive("belt thickness", belt_thickness, "m")
    return np.asarray(f2 * np.pi * (d1 + 2.0 * t) - f1 * np.pi * d1, dtype=np.float64)


def janssen_coefficient(
    friction_balance: npt.ArrayLike, ratio: npt.ArrayLike, inner_diameter: npt.ArrayLike
) -> FloatArray:
    """Eq. 5-6: a' = 4 (f2 L2 - f1 L1) n / (pi D1^2), in 1/m.

    Negative when the friction balance is (coal on rubber): the sign is returned, not hidden;
    eq. 7 stays finite at a finite height.
    """
    balance = require_finite("friction balance f2 L2 - f1 L1", friction_balance)
    n = require_positive("stress ratio n", ratio)
    d1 = require_positive("inner diameter D1", inner_diameter, "m")
    return finite_result("Janssen coefficient a'", lambda: 4.0 * balance * n / (np.pi * d1**2))


def lateral_stress(
    height: npt.ArrayLike,
    density: npt.ArrayLike,
    ratio: npt.ArrayLike,
    collapse: npt.ArrayLike,
    coefficient: npt.ArrayLike,
) -> FloatArray:
    """Eq. 7: sigma_c(h) = rho g n / (mu a') (1 - exp(-a' h)), lateral stress in Pa at
    depth ``height`` (m) below the top of the column, as printed in the study.

    Evaluated as (rho g n h / mu) (1 - exp(-x)) / x with x = a' h, exact at a' = 0 (the
    friction-free column, sigma_c = rho g n h / mu). For a' < 0 (f2 L2 - f1 L1 < 0) the value
    is finite at finite h but grows without bound with depth: the deep-column limit of eq. 8
    does not exist there.

    Raises:
        NonFiniteResultError: it grows beyond floating point (e.g. f1 = 2, f2 = 0 in a
            62.5 mm tube 28 m deep, inside the parameters' ranges).
    """
    h = require_positive("filling height h", height, "m")
    rho = require_positive("density rho", density, "kg/m^3")
    n = require_positive("stress ratio n", ratio)
    mu = require_positive("collapse coefficient mu", collapse)
    a_prime = require_finite("Janssen coefficient a'", coefficient)
    return finite_result(
        "lateral stress sigma_c(h)",
        lambda: rho * STANDARD_GRAVITY * n * h / mu * _relaxation(a_prime * h),
    )


def _relaxation(x: FloatArray) -> FloatArray:
    """(1 - exp(-x)) / x, evaluated as -expm1(-x) / x and exactly 1 at x = 0."""
    safe_x = np.where(x == 0.0, 1.0, x)
    return np.asarray(np.where(x == 0.0, 1.0, -np.expm1(-safe_x) / safe_x), dtype=np.float64)


def _radicand_text(ordering: FrictionOrdering) -> str:
    return "f2^2 - f1^2" if ordering is FrictionOrdering.AS_PUBLISHED else "f1^2 - f2^2"
