"""What a sweep's cases say about the laws the model rests on, fitted to their forces with
their standard errors.

- The depth law: Janssen's saturation, the lateral stress at depth z below the bed's top
  sigma(z) = sigma_inf (1 - exp(-z / lambda)), integrated over each case's patch. Janssen's
  own analysis gives sigma_inf = rho_b g D1 / (4 mu) and lambda = D1 / (4 mu K), with mu
  the wall friction the bed mobilises (the belt's f2 at most) and K the stress ratio; so
  the two fitted constants give mu and K.
- The rate law: F = C phi^k v^m over the cases' fill ratios phi and belt speeds v (m/s).
  The model takes k = 1 (force proportional to the fill ratio) and m = 0 (the belt speed
  enters only through the fill ratio).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import curve_fit

from pipe_conveyor_monitor.physics.janssen import STANDARD_GRAVITY

__all__ = [
    "RATE_TOLERANCE",
    "DepthCase",
    "JanssenFit",
    "RateCase",
    "RateFit",
    "fit_janssen",
    "fit_rate_law",
]

RATE_TOLERANCE = 0.2
"""The model's exponents (k = 1, m = 0) hold if each 95 % interval reaches within this of
them."""
Z95 = 1.96
FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class DepthCase:
    """One case of a depth sweep: its patch's top and bottom edges as depths (m) below the
    settled bed's top, its arc (m: angle x tube radius) and the force on it (N) with its
    standard error (N; 0 where none is known).
    """

    top_depth: float
    bottom_depth: float
    arc: float
    force: float
    standard_error: float


@dataclasses.dataclass(frozen=True)
class JanssenFit:
    """sigma_inf (Pa) and lambda (m) with their standard errors, over ``cases`` cases."""

    saturation: float
    saturation_error: float
    length: float
    length_error: float
    cases: int

    def wall_friction(self, bulk_density: float, inner_diameter: float) -> float:
        """The wall friction mu = rho_b g D1 / (4 sigma_inf) the saturation implies, for a
        bed of ``bulk_density`` (kg/m^3) in a tube of ``inner_diameter`` (m).
        """
        return bulk_density * STANDARD_GRAVITY * inner_diameter / (4.0 * self.saturation)

    def stress_ratio(self, bulk_density: float) -> float:
        """K = sigma_inf / (rho_b g lambda), the stress ratio both constants imply."""
        return self.saturation / (bulk_density * STANDARD_GRAVITY * self.length)


def _patch_force(
    top: FloatArray, bottom: FloatArray, arc: FloatArray, saturation: float, length: float
) -> FloatArray:
    """F = arc sigma_inf integral_top^bottom (1 - exp(-z / lambda)) dz
    = arc sigma_inf [(bottom - top) - lambda (exp(-top / lambda) - exp(-bottom / lambda))].
    """
    decay = np.exp(-top / length) - np.exp(-bottom / length)
    return np.asarray(arc * saturation * ((bottom - top) - length * decay), dtype=np.float64)


def fit_janssen(cases: Sequence[DepthCase]) -> JanssenFit:
    """Janssen's sigma_inf and lambda fitted to the cases' patch forces (weighted by their
    standard errors where every case has one; errors scaled by the fit's own scatter when
    it exceeds them).

    Raises:
        ValueError: fewer than three cases, or no fit converged.
    """
    if len(cases) < 3:
        raise ValueError(f"a depth law needs three cases or more, got {len(cases)}")
    top = np.array([c.top_depth for c in cases])
    bottom = np.array([c.bottom_depth for c in cases])
    arc = np.array([c.arc for c in cases])
    force = np.array([c.force for c in cases])
    errors = np.array([c.standard_error for c in cases])
    weighted = bool(np.all(errors > 0.0))
    deepest = float(bottom.max())
    start = (float(force.max() / (arc * (bottom - top)).max()), deepest / 3.0)
    try:
        values, covariance = curve_fit(
            lambda _x, saturation, length: _patch_force(top, bottom, arc, saturation, length),
            np.zeros(len(cases)),
            force,
            p0=start,
            sigma=errors if weighted else None,
            absolute_sigma=weighted,
            bounds=([0.0, 1e-6], [np.inf, 1e6]),
        )
    except RuntimeError as error:
        raise ValueError(f"Janssen's saturation did not fit: {error}") from None
    scale = _scatter_scale(force - _patch_force(top, bottom, arc, *values), errors, weighted, 2)
    spread = np.sqrt(np.diag(covariance)) * scale
    return JanssenFit(
        saturation=float(values[0]),
        saturation_error=float(spread[0]),
        length=float(values[1]),
        length_error=float(spread[1]),
        cases=len(cases),
    )


def _scatter_scale(
    residuals: FloatArray, errors: FloatArray, weighted: bool, parameters: int
) -> float:
    """The factor on weighted errors where the fit scatters more than they say: sqrt of the
    reduced chi-square, never below 1 (unweighted fits carry their scatter already).
    """
    freedom = len(residuals) - parameters
    if not weighted or freedom < 1:
        return 1.0
    return max(1.0, math.sqrt(float(np.sum((residuals / errors) ** 2)) / freedom))


@dataclasses.dataclass(frozen=True)
class RateCase:
    """One case of a rate sweep: fill ratio (1), belt speed (m/s), force (N) and its
    standard error (N).
    """

    fill_ratio: float
    belt_speed: float
    force: float
    standard_error: float


@dataclasses.dataclass(frozen=True)
class RateFit:
    """F = C phi^k v^m: ``fill_exponent`` k and ``speed_exponent`` m with their standard
    errors (m is 0 with error NaN where the cases hold one speed).
    """

    fill_exponent: float
    fill_error: float
    speed_exponent: float
    speed_error: float
    cases: int

    @property
    def fill_holds(self) -> bool:
        """Whether k's 95 % interval reaches within ``RATE_TOLERANCE`` of 1."""
        return abs(self.fill_exponent - 1.0) <= RATE_TOLERANCE + Z95 * self.fill_error

    @property
    def speed_holds(self) -> bool:
        """Whether m's 95 % interval reaches within ``RATE_TOLERANCE`` of 0."""
        return abs(self.speed_exponent) <= RATE_TOLERANCE + Z95 * self.speed_error


def fit_rate_law(cases: Sequence[RateCase]) -> RateFit:
    """The rate law ln F = ln C + k ln phi + m ln v by weighted least squares (weights F / SE, the
    errors of ln F), errors scaled by the fit's scatter where it exceeds them.

    Raises:
        ValueError: fewer than two fill ratios, or a force that is not positive.
    """
    fills = np.array([c.fill_ratio for c in cases])
    speeds = np.array([c.belt_speed for c in cases])
    force = np.array([c.force for c in cases])
    if len(set(fills.tolist())) < 2:
        raise ValueError("a rate law needs two fill ratios or more")
    if np.any(force <= 0.0):
        raise ValueError("a rate law needs positive forces")
    errors = np.array([c.standard_error for c in cases]) / force
    weighted = bool(np.all(errors > 0.0))
    by_speed = len(set(speeds.tolist())) > 1
    columns = [np.ones(len(cases)), np.log(fills)] + ([np.log(speeds)] if by_speed else [])
    design = np.column_stack(columns)
    weights = 1.0 / errors if weighted else np.ones(len(cases))
    solution, *_ = np.linalg.lstsq(design * weights[:, None], np.log(force) * weights, rcond=None)
    residuals = np.log(force) - design @ solution
    freedom = len(cases) - design.shape[1]
    if weighted:
        covariance = np.linalg.inv((design * weights[:, None] ** 2).T @ design)
        scale = _scatter_scale(residuals, errors, weighted, design.shape[1])
    else:
        variance = float(residuals @ residuals) / freedom if freedom > 0 else math.nan
        covariance = np.linalg.inv(design.T @ design) * variance
        scale = 1.0
    spread = np.sqrt(np.diag(covariance)) * scale
    return RateFit(
        fill_exponent=float(solution[1]),
        fill_error=float(spread[1]),
        speed_exponent=float(solution[2]) if by_speed else 0.0,
        speed_error=float(spread[2]) if by_speed else math.nan,
        cases=len(cases),
    )
