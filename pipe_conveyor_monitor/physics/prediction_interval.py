"""How sure a calibrated prediction is: its interval from the fit's covariance of (Q, ln C).

The predictor is F = C L (d / D1)^(3-Q) (``predictor.py``), with L the load factor that
neither C nor Q touches. With theta = (Q, ln C) and the fit's covariance
Sigma = s^2 (J^T J)^-1 (``calibration.py``), the delta method gives, with x = ln(d / D1),

    dF/dQ = -x F,   dF/d(ln C) = F,
    Var F / F^2 = x^2 Sigma_QQ - 2 x Sigma_QC + Sigma_CC,

so that the prediction's relative standard error depends on the particle size alone, and
its interval at confidence p is F (1 +- t u), u = sqrt(Var F) / F, t the two-sided Student
quantile for the fit's N - 2 degrees of freedom. That interval is where the model's value
lies (what a plant would measure on average at that feed). A single measurement scatters
about it besides, by a relative sigma (the fit's own residual scatter s, or the scatter
that replicate rows or a recording's windows measured): a measurement's interval is
F (1 +- t sqrt(u^2 + sigma^2)). The lateral_force_model publishes both half-widths, with
sigma the calibration's ``measurement_scatter``; the supervisor's relative rule may take
its tolerance from a measurement's.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.core.settings import setting
from pipe_conveyor_monitor.physics.errors import NonPhysicalInputError
from pipe_conveyor_monitor.physics.validation import require_positive

__all__ = [
    "INTERVAL_CONFIDENCE",
    "FitUncertainty",
    "MeasuredScatter",
    "pooled_scatter",
    "student_quantile",
]

FloatArray = npt.NDArray[np.float64]
INTERVAL_CONFIDENCE = 0.95
"""Of the intervals calibrate reports and the lateral_force_model publishes."""


@functools.lru_cache(maxsize=64)
def student_quantile(confidence: float, degrees_of_freedom: int) -> float:
    """The two-sided Student t quantile t: P(|T| <= t) = ``confidence`` for a T with
    ``degrees_of_freedom``.
    """
    # scipy.special, not scipy.stats: the same inverse, a third of a second to load, not 1.4
    from scipy.special import stdtrit  # noqa: PLC0415 (only once an interval is asked)

    return float(stdtrit(degrees_of_freedom, 0.5 + confidence / 2.0))


@dataclasses.dataclass(frozen=True, kw_only=True)
class FitUncertainty:
    """The covariance of a fit's (Q, ln C), its relative residual scatter s (1), how far one
    measurement scatters about the model's value sigma (1), its degrees of freedom (rows
    less 2; 0: not known, and then no interval) and the Q and C it belongs to. Defaults: the
    fit of the study's DEM table, as ModelParameters' Q and C.

    Raises:
        NonPhysicalInputError: a covariance that is no covariance (|Cov| above
            sqrt(Var Q Var ln C)).
    """

    q_variance: float = setting(
        3.33399e-4, "Var Q of the calibration (calibrate writes it)", "1", 0.0, 1.0
    )
    q_log_scale_covariance: float = setting(
        -7.53968e-4, "Cov(Q, ln C) of the calibration (calibrate writes it)", "1", -1.0, 1.0
    )
    log_scale_variance: float = setting(
        1.81495e-3, "Var ln C of the calibration (calibrate writes it)", "1", 0.0, 100.0
    )
    residual_scatter: float = setting(
        0.0234359, "s, the calibration's relative residual scatter", "1", 0.0, 10.0
    )
    measurement_scatter: float = setting(
        0.0234359,
        "sigma, how far one measurement scatters about the model's value (relative): what "
        "calibrate measured (replicate rows, a recording's windows), else s",
        "1",
        0.0,
        10.0,
    )
    degrees_of_freedom: int = setting(
        3, "the calibration's rows less 2; 0: no interval known, none published", "1", 0, 1e9
    )
    fractal_dimension: float = setting(
        2.49406, "the Q this covariance belongs to: another Q, no interval", "1", 2.0, 3.0
    )
    scale: float = setting(
        0.460476, "the C this covariance belongs to: another C, no interval", "1", 0.0, 1.0e3
    )

    def __post_init__(self) -> None:
        bound = (self.q_variance * self.log_scale_variance) ** 0.5
        if abs(self.q_log_scale_covariance) > bound * (1.0 + 1e-9):
            raise NonPhysicalInputError(
                f"uncertainty.q_log_scale_covariance {self.q_log_scale_covariance:g} exceeds "
                f"sqrt(Var Q x Var ln C) = {bound:g}: not a covariance"
            )

    def belongs_to(self, fractal_dimension: float, scale: float) -> bool:
        """Whether this is the covariance of the fit that gave ``fractal_dimension`` Q and
        ``scale`` C (and it has degrees of freedom): a Q or C set by hand, or calibrated
        without writing this, has none of its own.
        """
        return (
            self.degrees_of_freedom > 0
            and self.fractal_dimension == fractal_dimension
            and self.scale == scale
        )

    def relative_standard_error(
        self, particle_size: npt.ArrayLike, inner_diameter: float
    ) -> FloatArray:
        """The relative standard error u = sqrt(Var F) / F of a prediction for
        ``particle_size`` d (m) in a tube of ``inner_diameter`` D1 (m):
        sqrt(x^2 Sigma_QQ - 2 x Sigma_QC + Sigma_CC), x = ln(d / D1).
        """
        x = np.log(require_positive("particle size d", particle_size, "m")) - np.log(inner_diameter)
        variance = (
            x * x * self.q_variance
            - 2.0 * x * self.q_log_scale_covariance
            + self.log_scale_variance
        )
        # >= 0 in exact arithmetic (Sigma is positive semi-definite); rounding may dip below
        return np.asarray(np.sqrt(np.maximum(variance, 0.0)), dtype=np.float64)

    def relative_half_width(
        self,
        particle_size: npt.ArrayLike,
        inner_diameter: float,
        *,
        confidence: float = INTERVAL_CONFIDENCE,
        scatter: float | None = None,
    ) -> FloatArray:
        """The interval's half-width over the prediction (1): t u for the model's value
        (``scatter`` None), t sqrt(u^2 + scatter^2) for a measurement scattering by the
        relative ``scatter`` about it.
        """
        u = self.relative_standard_error(particle_size, inner_diameter)
        spread = u if scatter is None else np.hypot(u, scatter)
        return np.asarray(
            student_quantile(confidence, self.degrees_of_freedom) * spread, dtype=np.float64
        )

    def measurement_half_width(
        self, particle_size: npt.ArrayLike, inner_diameter: float
    ) -> FloatArray:
        """A measurement's interval's half-width over the prediction (1), at 95 %:
        t sqrt(u^2 + sigma^2) with sigma the ``measurement_scatter``.
        """
        return self.relative_half_width(
            particle_size, inner_diameter, scatter=self.measurement_scatter
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class MeasuredScatter:
    """How far single measurements at one feed scatter about their mean: the relative
    standard deviation (1) pooled over ``groups`` groups of them (replicate rows, or a
    recording's steady windows), with its degrees of freedom (measurements less groups).
    """

    relative: float
    groups: int
    degrees_of_freedom: int


def pooled_scatter(
    means: npt.ArrayLike, deviations: npt.ArrayLike, counts: npt.ArrayLike
) -> MeasuredScatter | None:
    """The pooled relative scatter of groups of ``counts`` measurements with ``means`` and
    (sample) standard ``deviations``: sqrt(sum (n - 1) (s / mean)^2 / sum (n - 1)), the
    groups of one measurement left out; None without any group of two.
    """
    mean, deviation = np.asarray(means, np.float64), np.asarray(deviations, np.float64)
    count = np.asarray(counts, np.int64)
    kept = (count > 1) & (mean > 0)
    freedom = int((count[kept] - 1).sum())
    if not freedom:
        return None
    relative = deviation[kept] / mean[kept]
    return MeasuredScatter(
        relative=float(np.sqrt(((count[kept] - 1) * relative**2).sum() / freedom)),
        groups=int(kept.sum()),
        degrees_of_freedom=freedom,
    )
