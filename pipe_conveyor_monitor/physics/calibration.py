"""Fit the predictor's fractal dimension Q and scale C to measured lateral forces.

Model (``predictor.py``): F_i = C L_i (d_i / D1)^(3-Q), where the load factor L_i depends
on the feed and the plant parameters but not on C or Q. The fit minimises the squared
*relative* residuals (F_pred - F_meas) / F_meas with scipy's least_squares, started from
the log-linear least-squares solution, with Q bounded to (2, 3). Standard errors come from
the Jacobian at the optimum, s^2 (J^T J)^-1 with s^2 = sum r^2 / (N - 2); with N = 2 points
there are no degrees of freedom left and the standard errors are not available (None).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

__all__ = [
    "CalibrationError",
    "CalibrationPoint",
    "CalibrationResult",
    "PointPrediction",
    "evaluate",
    "fit",
]

FITTED_PARAMETER_COUNT = 2
_Q_MARGIN = 1e-9


class CalibrationError(ModelDomainError):
    """The calibration data cannot determine Q and C (too few points, one size only, ...)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class CalibrationPoint:
    """One measured operating point: particle size (m), mass flow (kg/s), force (N)."""

    particle_size: float
    mass_flow: float
    lateral_force: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class PointPrediction:
    """A point, the model's prediction for it (N) and (predicted - measured) / measured."""

    particle_size: float
    mass_flow: float
    measured: float
    predicted: float
    relative_error: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class CalibrationResult:
    """Fitted parameters, their standard errors (None without degrees of freedom), and the
    relative error of each fitted point.
    """

    parameters: ModelParameters
    fractal_dimension_stderr: float | None
    scale_stderr: float | None
    fitted_points: tuple[PointPrediction, ...]


def fit(
    points: Sequence[CalibrationPoint], base: ModelParameters, *, belt_speed: float
) -> CalibrationResult:
    """Fit Q and C of ``base`` to ``points`` recorded at ``belt_speed`` (m/s).

    Raises:
        CalibrationError: fewer points than parameters, fewer than two distinct sizes, a
            non-positive force, or a fit that ends on the bound of Q.
        ModelDomainError: ``base`` or a point is outside the model's domain.
    """
    if len(points) < FITTED_PARAMETER_COUNT:
        raise CalibrationError(
            f"{len(points)} calibration point(s) cannot determine {FITTED_PARAMETER_COUNT} "
            "parameters (Q and C)"
        )
    sizes, flows, forces = _columns(points)
    if np.unique(sizes).size < 2:
        raise CalibrationError("all points have the same particle size: Q is undetermined")
    if np.any(forces <= 0.0):
        raise CalibrationError(f"measured forces must be > 0 N, got {forces}")
    model = LateralForceModel(base)
    load = model.load_factor(flows, belt_speed)
    log_size = np.log(sizes / base.inner_diameter)

    def relative_residuals(theta: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        q, log_c = theta
        predicted = np.exp(log_c) * load * np.exp((3.0 - q) * log_size)
        return np.asarray(predicted / forces - 1.0, dtype=np.float64)

    slope, intercept = np.polyfit(log_size, np.log(forces / load), 1)
    q0 = float(np.clip(3.0 - slope, 2.0 + 1e-3, 3.0 - 1e-3))
    solution = least_squares(
        relative_residuals,
        x0=[q0, intercept],
        bounds=([2.0, -np.inf], [3.0, np.inf]),
        x_scale=[0.1, 1.0],
        xtol=1e-12,
        ftol=1e-12,
    )
    q, log_c = (float(v) for v in solution.x)
    if not 2.0 + _Q_MARGIN < q < 3.0 - _Q_MARGIN:
        raise CalibrationError(
            f"the fit ends on the bound of Q ({q:.6f}): "
            "the data do not follow d^(3-Q) with 2 < Q < 3"
        )
    q_stderr, log_c_stderr = _standard_errors(
        np.asarray(solution.jac, dtype=np.float64), np.asarray(solution.fun, dtype=np.float64)
    )
    scale = float(np.exp(log_c))
    fitted = dataclasses.replace(base, fractal_dimension=q, scale=scale)
    return CalibrationResult(
        parameters=fitted,
        fractal_dimension_stderr=q_stderr,
        # delta method: se(C) = C se(ln C)
        scale_stderr=None if log_c_stderr is None else scale * log_c_stderr,
        fitted_points=evaluate(LateralForceModel(fitted), points, belt_speed=belt_speed),
    )


def evaluate(
    model: LateralForceModel, points: Sequence[CalibrationPoint], *, belt_speed: float
) -> tuple[PointPrediction, ...]:
    """Predict each point with ``model`` at ``belt_speed`` (m/s) and give its relative error."""
    sizes, flows, forces = _columns(points)
    predicted = model.predict(sizes, flows, belt_speed)
    return tuple(
        PointPrediction(
            particle_size=float(d),
            mass_flow=float(m),
            measured=float(f),
            predicted=float(p),
            relative_error=float((p - f) / f),
        )
        for d, m, f, p in zip(sizes, flows, forces, predicted, strict=True)
    )


def _columns(
    points: Sequence[CalibrationPoint],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    sizes = np.array([p.particle_size for p in points], dtype=np.float64)
    flows = np.array([p.mass_flow for p in points], dtype=np.float64)
    forces = np.array([p.lateral_force for p in points], dtype=np.float64)
    return sizes, flows, forces


def _standard_errors(
    jacobian: npt.NDArray[np.float64], residuals: npt.NDArray[np.float64]
) -> tuple[float | None, float | None]:
    degrees_of_freedom = residuals.size - FITTED_PARAMETER_COUNT
    if degrees_of_freedom <= 0:
        return None, None
    variance = float(residuals @ residuals) / degrees_of_freedom
    covariance = variance * np.linalg.pinv(jacobian.T @ jacobian)
    q_se, log_c_se = np.sqrt(np.diag(covariance))
    return float(q_se), float(log_c_se)
