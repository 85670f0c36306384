"""Fit the predictor's fractal dimension Q and scale C to measured lateral forces.

Model (``predictor.py``): F_i = C L_i (d_i / D1)^(3-Q), where the load factor L_i depends
on the feed (mass flow, belt speed) and the plant parameters but not on C or Q. The fit
minimises the squared *relative* residuals (F_pred - F_meas) / F_meas with scipy's
least_squares, started from the log-linear least-squares solution, with Q bounded to (2, 3).
Standard errors come from the Jacobian at the optimum, s^2 (J^T J)^-1 with
s^2 = sum r^2 / (N - 2); they are not available (None) when fewer than three distinct
operating points remain, since repeating a row adds no information. That covariance also
gives each prediction its interval (``prediction_interval.py``).

The fit also says when its result deserves doubt, each doubt a :class:`CalibrationWarning`:
Q close to a bound, outlying rows (modified z-score of the residuals above 3.5, Iglewicz
and Hoaglin's rule, and more than 10 % from the median), duplicated rows, only two distinct
sizes.

Everything is vectorised over the rows: a million rows fit in seconds.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.prediction_interval import (
    FitUncertainty,
    MeasuredScatter,
    pooled_scatter,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel
from pipe_conveyor_monitor.physics.validation import require_finite, require_positive

__all__ = [
    "CalibrationData",
    "CalibrationError",
    "CalibrationPoint",
    "CalibrationResult",
    "CalibrationWarning",
    "Doubt",
    "evaluate",
    "fit",
    "replicate_scatter",
]

FloatArray = npt.NDArray[np.float64]
FITTED_PARAMETER_COUNT = 2
Q_BOUNDS = (2.0, 3.0)
Q_AT_BOUND = 1e-9
"""Closer than this to a bound, Q is the bound itself: no model can be built."""
Q_NEAR_BOUND = 0.01
"""Closer than this to a bound, Q is reported as doubtful."""
OUTLIER_Z = 3.5
"""Modified z-score (0.6745 |r - median r| / MAD) above which a row is an outlier..."""
OUTLIER_MIN_DEVIATION = 0.1
"""...if it is also this far (relative error) from the median: residuals the model's own
error explains (3 % on the study's table, 13 % between its DEM and its rig) are not outliers
merely because the other rows fit better."""
MIN_ROWS_FOR_OUTLIERS = 5


class CalibrationError(ModelDomainError):
    """The calibration data cannot determine Q and C (too few points, one size only, ...)."""


class Doubt(enum.Enum):
    """What may be wrong with a fit that did succeed."""

    Q_NEAR_BOUND = "q_near_bound"
    OUTLIERS = "outliers"
    DUPLICATE_ROWS = "duplicate_rows"
    TWO_SIZES_ONLY = "two_sizes_only"


@dataclasses.dataclass(frozen=True, kw_only=True)
class CalibrationWarning:
    """A named doubt about the fit, in words; ``rows``: the row indices it concerns."""

    doubt: Doubt
    message: str
    rows: tuple[int, ...] = ()


@dataclasses.dataclass(frozen=True, kw_only=True)
class CalibrationPoint:
    """One measured operating point: particle size (m), mass flow (kg/s), force (N), and
    the belt speed (m/s) it was measured at (None: the fit's default).
    """

    particle_size: float
    mass_flow: float
    lateral_force: float
    belt_speed: float | None = None


@dataclasses.dataclass(frozen=True)
class CalibrationData:
    """The rows as columns: particle size (m), mass flow (kg/s), force (N), belt speed (m/s)."""

    particle_size: FloatArray
    mass_flow: FloatArray
    lateral_force: FloatArray
    belt_speed: FloatArray

    @classmethod
    def of(cls, points: Sequence[CalibrationPoint], *, belt_speed: float) -> CalibrationData:
        """Columns of ``points``; rows without a belt speed take ``belt_speed`` (m/s)."""
        return cls(
            np.array([p.particle_size for p in points], dtype=np.float64),
            np.array([p.mass_flow for p in points], dtype=np.float64),
            np.array([p.lateral_force for p in points], dtype=np.float64),
            np.array(
                [belt_speed if p.belt_speed is None else p.belt_speed for p in points],
                dtype=np.float64,
            ),
        )

    def __len__(self) -> int:
        return int(self.particle_size.shape[0])


@dataclasses.dataclass(frozen=True, kw_only=True)
class CalibrationResult:
    """Fitted parameters, their standard errors and covariance (None without degrees of
    freedom), each row's prediction (N) and relative error (predicted - measured) /
    measured, and the doubts about the fit.
    """

    parameters: ModelParameters
    fractal_dimension_stderr: float | None
    scale_stderr: float | None
    uncertainty: FitUncertainty | None
    predicted: FloatArray
    relative_error: FloatArray
    warnings: tuple[CalibrationWarning, ...]


def fit(data: CalibrationData, base: ModelParameters) -> CalibrationResult:
    """Fit Q and C of ``base`` to ``data``.

    Raises:
        CalibrationError: fewer rows than parameters, fewer than two distinct sizes, a
            non-positive force or mass flow, or a fit that ends on the bound of Q.
        ModelDomainError: ``base`` or a row is outside the model's domain.
    """
    if len(data) < FITTED_PARAMETER_COUNT:
        raise CalibrationError(
            f"{len(data)} calibration point(s) cannot determine {FITTED_PARAMETER_COUNT} "
            "parameters (Q and C)"
        )
    sizes = require_positive("particle size d", data.particle_size, "m")
    forces = require_finite("lateral force", data.lateral_force)
    distinct_sizes = np.unique(sizes).size
    if distinct_sizes < 2:
        raise CalibrationError("all points have the same particle size: Q is undetermined")
    if np.any(forces <= 0.0):
        raise CalibrationError(f"measured forces must be > 0 N, got {forces.min():g} N")
    if np.any(data.mass_flow <= 0.0):
        raise CalibrationError(
            "a mass flow of 0 kg/s predicts no force whatever Q and C: such rows cannot be fitted"
        )
    model = LateralForceModel(base)
    load = model.load_factor(data.mass_flow, data.belt_speed)
    log_size = np.log(sizes) - np.log(base.inner_diameter)  # ln(d / D1), without overflow

    load_over_force = load / forces

    def ratio(theta: FloatArray) -> FloatArray:
        q, log_c = theta
        return np.asarray(np.exp(log_c + (3.0 - q) * log_size) * load_over_force)

    def relative_residuals(theta: FloatArray) -> FloatArray:
        return ratio(theta) - 1.0

    def jacobian(theta: FloatArray) -> FloatArray:
        """Derivatives of the residuals: -ln(d / D1) F_pred / F by Q, F_pred / F by ln C."""
        r = ratio(theta)
        return np.column_stack([-log_size * r, r])

    slope, intercept = np.polyfit(log_size, np.log(forces / load), 1)
    q0 = float(np.clip(3.0 - slope, Q_BOUNDS[0] + 1e-3, Q_BOUNDS[1] - 1e-3))
    solution = least_squares(
        relative_residuals,
        x0=[q0, intercept],
        jac=jacobian,
        bounds=([Q_BOUNDS[0], -np.inf], [Q_BOUNDS[1], np.inf]),
        x_scale=[0.1, 1.0],
        xtol=1e-12,
        ftol=1e-12,
    )
    q, log_c = (float(v) for v in solution.x)
    if not Q_BOUNDS[0] + Q_AT_BOUND < q < Q_BOUNDS[1] - Q_AT_BOUND:
        raise CalibrationError(
            f"the fit ends on the bound of Q ({q:.6f}): "
            "the data do not follow d^(3-Q) with 2 < Q < 3"
        )
    rows = np.column_stack([sizes, data.mass_flow, data.belt_speed, forces])
    scale = float(np.exp(log_c))
    uncertainty = (
        _uncertainty(
            np.asarray(solution.jac, dtype=np.float64),
            np.asarray(solution.fun, dtype=np.float64),
            q,
            scale,
        )
        if _has_distinct(rows[:, :3], FITTED_PARAMETER_COUNT + 1)
        else None
    )
    fitted = dataclasses.replace(base, fractal_dimension=q, scale=scale)
    predicted, relative = evaluate(LateralForceModel(fitted), data)
    return CalibrationResult(
        parameters=fitted,
        fractal_dimension_stderr=None if uncertainty is None else uncertainty.q_variance**0.5,
        # delta method: se(C) = C se(ln C)
        scale_stderr=None if uncertainty is None else scale * uncertainty.log_scale_variance**0.5,
        uncertainty=uncertainty,
        predicted=predicted,
        relative_error=relative,
        warnings=_doubts(q, relative, _repeated_rows(rows), distinct_sizes),
    )


def evaluate(model: LateralForceModel, data: CalibrationData) -> tuple[FloatArray, FloatArray]:
    """Each row's prediction (N) with ``model`` and its relative error."""
    predicted = model.predict(data.particle_size, data.mass_flow, data.belt_speed)
    return predicted, np.asarray(predicted / data.lateral_force - 1.0, dtype=np.float64)


def replicate_scatter(data: CalibrationData) -> MeasuredScatter | None:
    """How far the forces of rows at the same feed (size, flow, speed) scatter, pooled over
    every such group (:func:`prediction_interval.pooled_scatter`); None without replicates.
    """
    feed = np.column_stack([data.particle_size, data.mass_flow, data.belt_speed])
    _, group = np.unique(feed, axis=0, return_inverse=True)
    group = group.ravel()
    counts = np.bincount(group)
    means = np.bincount(group, data.lateral_force) / counts
    squares = np.bincount(group, (data.lateral_force - means[group]) ** 2)
    deviations = np.sqrt(squares / np.maximum(counts - 1, 1))
    return pooled_scatter(means, deviations, counts)


def _uncertainty(
    jacobian: FloatArray, residuals: FloatArray, fractal_dimension: float, scale: float
) -> FitUncertainty:
    """The covariance s^2 (J^T J)^-1 of (Q, ln C), s^2 = sum r^2 / (N - 2), of the fit
    that gave ``fractal_dimension`` and ``scale``.
    """
    degrees_of_freedom = residuals.size - FITTED_PARAMETER_COUNT
    variance = float(residuals @ residuals) / degrees_of_freedom
    covariance = variance * np.linalg.pinv(jacobian.T @ jacobian)
    return FitUncertainty(
        q_variance=float(covariance[0, 0]),
        q_log_scale_covariance=float(covariance[0, 1]),
        log_scale_variance=float(covariance[1, 1]),
        residual_scatter=variance**0.5,
        measurement_scatter=variance**0.5,  # until a measured scatter says otherwise
        degrees_of_freedom=degrees_of_freedom,
        fractal_dimension=fractal_dimension,
        scale=scale,
    )


def _has_distinct(points: FloatArray, count: int) -> bool:
    """Whether ``points`` (one per row) hold at least ``count`` distinct ones; O(rows)."""
    seen = np.zeros(points.shape[0], dtype=bool)
    for _ in range(count):
        fresh = np.flatnonzero(~seen)
        if fresh.size == 0:
            return False
        seen |= np.all(points == points[fresh[0]], axis=1)
    return True


def _repeated_rows(rows: FloatArray) -> npt.NDArray[np.intp]:
    """Indices of the rows equal to an earlier row, ascending (a stable sort keeps the
    first of equal rows first).
    """
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    repeats = order[1:][np.all(ordered[1:] == ordered[:-1], axis=1)]
    return np.sort(repeats)


def _doubts(
    q: float,
    relative: FloatArray,
    repeats: npt.NDArray[np.intp],
    distinct_sizes: int,
) -> tuple[CalibrationWarning, ...]:
    doubts = []
    nearest = min(Q_BOUNDS, key=lambda bound: abs(q - bound))
    if abs(q - nearest) < Q_NEAR_BOUND:
        doubts.append(
            CalibrationWarning(
                doubt=Doubt.Q_NEAR_BOUND,
                message=f"Q = {q:.6g} lies within {Q_NEAR_BOUND:g} of its bound {nearest:g}: "
                "the forces hardly follow d^(3-Q) with 2 < Q < 3",
            )
        )
    outliers = _outliers(relative)
    if outliers.size:
        doubts.append(
            CalibrationWarning(
                doubt=Doubt.OUTLIERS,
                message=f"{outliers.size} row(s) with a relative error whose modified z-score "
                f"exceeds {OUTLIER_Z:g} (Iglewicz and Hoaglin) and that lies more than "
                f"{100 * OUTLIER_MIN_DEVIATION:g} % from the median: worst "
                f"{100 * relative[outliers[0]]:+.1f} %",
                rows=tuple(int(i) for i in outliers),
            )
        )
    if repeats.size:
        doubts.append(
            CalibrationWarning(
                doubt=Doubt.DUPLICATE_ROWS,
                message=f"{repeats.size} row(s) repeat an earlier row: they add no information",
                rows=tuple(int(i) for i in repeats),
            )
        )
    if distinct_sizes == 2:
        doubts.append(
            CalibrationWarning(
                doubt=Doubt.TWO_SIZES_ONLY,
                message="only 2 distinct particle sizes: Q rests on them alone, with nothing "
                "to check that the forces follow d^(3-Q)",
            )
        )
    return tuple(doubts)


def _outliers(relative: FloatArray) -> npt.NDArray[np.intp]:
    """Indices of outlying residuals, the worst first (none below MIN_ROWS_FOR_OUTLIERS rows
    or when the median absolute deviation is 0).
    """
    if relative.size < MIN_ROWS_FOR_OUTLIERS:
        return np.empty(0, dtype=np.intp)
    deviation = np.abs(relative - np.median(relative))
    mad = float(np.median(deviation))
    if mad == 0.0:
        return np.empty(0, dtype=np.intp)
    z = 0.6745 * deviation / mad
    found = np.flatnonzero((z > OUTLIER_Z) & (deviation > OUTLIER_MIN_DEVIATION))
    return found[np.argsort(-z[found])]
