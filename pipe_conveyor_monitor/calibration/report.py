"""What a calibration found, as typed records: the fitted Q and C with their standard errors
and covariance, how wide a prediction's 95 % interval is (and a measurement's), the
scatter replicate rows or windows measured, the relative errors (s, N, 1 throughout), the
warnings with the lines they point at, the rows (each with its intervals, and whether its
measurement lies inside) and windows when asked for; as JSON (``calibrate --json``) or as
text.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.calibration.csv_table import CalibrationTable
from pipe_conveyor_monitor.physics.calibration import CalibrationResult
from pipe_conveyor_monitor.physics.prediction_interval import (
    INTERVAL_CONFIDENCE,
    FitUncertainty,
    MeasuredScatter,
    student_quantile,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel
from pipe_conveyor_monitor.review.steady_windows import SteadyWindow

__all__ = [
    "WARNING_ROWS_SHOWN",
    "CalibrationReport",
    "Estimate",
    "FeedPrediction",
    "FitRow",
    "FitSummary",
    "FitWarning",
    "Intervals",
    "WindowEntry",
    "calibration_report",
]

WARNING_ROWS_SHOWN = 10
FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A fitted value and its standard error (None: no degrees of freedom)."""

    value: float
    standard_error: float | None

    def text(self) -> str:
        if self.standard_error is None:
            return f"{self.value:.6g} (no standard error: no degrees of freedom)"
        return f"{self.value:.6g} +/- {self.standard_error:.2g}"


@dataclasses.dataclass(frozen=True)
class FitSummary:
    """The relative errors of a table's rows: how many, the largest (and its file line), RMS."""

    rows: int
    max_abs_relative_error: float
    worst_line: int
    rms_relative_error: float
    inside_interval: int | None
    """How many rows' measurements lie inside their measurement interval (None: no
    interval, the fit had no degrees of freedom)."""

    @classmethod
    def of(
        cls, table: CalibrationTable, relative: FloatArray, inside: npt.NDArray[np.bool_] | None
    ) -> FitSummary:
        worst = int(np.argmax(np.abs(relative)))
        return cls(
            rows=int(relative.size),
            max_abs_relative_error=float(abs(relative[worst])),
            worst_line=int(table.lines[worst]),
            rms_relative_error=float(np.sqrt(np.mean(relative**2))),
            inside_interval=None if inside is None else int(inside.sum()),
        )

    def text(self) -> str:
        inside = (
            ""
            if self.inside_interval is None
            else f"; {self.inside_interval} of {self.rows} inside their "
            f"{100 * INTERVAL_CONFIDENCE:g} % measurement interval"
        )
        return (
            f"{self.rows} rows, relative error RMS {100 * self.rms_relative_error:.2f} %, "
            f"largest {100 * self.max_abs_relative_error:.2f} % (line {self.worst_line})" + inside
        )


@dataclasses.dataclass(frozen=True)
class Intervals:
    """How wide the 95 % intervals are, relative to the prediction, over the rows of the
    fit: the prediction's (where the model's value lies, from the covariance of Q and ln C)
    and a measurement's (the prediction's widened by the fit's residual scatter); the
    Student quantile they use and its degrees of freedom; the covariance itself.
    """

    confidence: float
    student_t: float
    degrees_of_freedom: int
    prediction_relative: tuple[float, float]
    """(narrowest, widest) half-width over the prediction, 1."""
    measurement_relative: tuple[float, float]
    covariance: FitUncertainty

    def text(self) -> str:
        low, high = self.prediction_relative
        m_low, m_high = self.measurement_relative
        return (
            f"{100 * self.confidence:g} % interval of a prediction: +-{100 * low:.2f} % to "
            f"+-{100 * high:.2f} % over the rows (t = {self.student_t:.3g}, "
            f"{self.degrees_of_freedom} degrees of freedom); of a measurement: "
            f"+-{100 * m_low:.2f} % to +-{100 * m_high:.2f} % (the fit's residual scatter "
            f"{100 * self.covariance.residual_scatter:.2f} % added)"
        )


@dataclasses.dataclass(frozen=True)
class FitWarning:
    """A doubt about the fit, by name, with the file lines it concerns (the first few)."""

    name: str
    message: str
    lines: list[int]

    def text(self) -> str:
        where = f" (lines {', '.join(map(str, self.lines))})" if self.lines else ""
        return f"warning: {self.name}: {self.message}{where}"


@dataclasses.dataclass(frozen=True)
class FitRow:
    """One row of a table: its file line, the feed, measured and predicted force (N), the
    half-widths (N) of the prediction's and a measurement's 95 % intervals, and whether the
    measured force lies inside the measurement's (the intervals None without degrees of
    freedom).
    """

    line: int
    particle_size_m: float
    mass_flow_kg_s: float
    belt_speed_m_s: float
    measured_n: float
    predicted_n: float
    relative_error: float
    interval_n: float | None
    measurement_interval_n: float | None
    inside: bool | None

    HEADER = (
        "  line  particle_size_m  mass_flow_kg_s  belt_speed_m_s  measured_n"
        "  predicted_n  relative_error  +-prediction_n  +-measurement_n  inside"
    )

    def text(self) -> str:
        intervals = (
            f"  {'-':>14}  {'-':>15}  {'-':>6}"
            if self.interval_n is None or self.measurement_interval_n is None
            else f"  {self.interval_n:14.3g}  {self.measurement_interval_n:15.3g}"
            f"  {'yes' if self.inside else 'NO':>6}"
        )
        return (
            f"  {self.line:4d}  {self.particle_size_m:15.4g}  {self.mass_flow_kg_s:14.5g}"
            f"  {self.belt_speed_m_s:14.4g}  {self.measured_n:10.4g}"
            f"  {self.predicted_n:11.4g}  {100 * self.relative_error:+13.2f} %" + intervals
        )


@dataclasses.dataclass(frozen=True)
class FeedPrediction:
    """The fitted model's prediction (N) for a feed asked for (``--predict``), with the
    half-widths (N) of its 95 % interval and of a measurement's (None without degrees of
    freedom).
    """

    particle_size_m: float
    mass_flow_kg_s: float
    belt_speed_m_s: float
    predicted_n: float
    interval_n: float | None
    measurement_interval_n: float | None

    def text(self) -> str:
        feed = (
            f"{1e3 * self.particle_size_m:.4g} mm, {self.mass_flow_kg_s:.5g} kg/s, "
            f"{self.belt_speed_m_s:.4g} m/s"
        )
        if self.interval_n is None or self.measurement_interval_n is None:
            sure = " (no interval: the fit has no degrees of freedom)"
        else:
            sure = (
                f" +- {self.interval_n:.3g} N ({100 * INTERVAL_CONFIDENCE:g} %, the model's value),"
                f" +- {self.measurement_interval_n:.3g} N (a measurement)"
            )
        return f"prediction at {feed}: {self.predicted_n:.4g} N{sure}"


def feed_predictions(
    result: CalibrationResult, feeds: list[tuple[float, float, float]]
) -> list[FeedPrediction]:
    """The fitted model's prediction for each of ``feeds`` (particle size m, mass flow
    kg/s, belt speed m/s), with its intervals.
    """
    fitted = result.parameters
    sizes, flows, speeds = (
        np.array(column, dtype=np.float64) for column in zip(*feeds, strict=True)
    )
    predicted = LateralForceModel(fitted).predict(sizes, flows, speeds)
    nothing = [None] * len(feeds)
    interval: list[float | None] = list(nothing)
    measurement: list[float | None] = list(nothing)
    if result.uncertainty is not None:
        prediction, single = _relative_half_widths(result.uncertainty, sizes, fitted.inner_diameter)
        interval, measurement = (predicted * prediction).tolist(), (predicted * single).tolist()
    return [
        FeedPrediction(*feed, force, i, w)
        for feed, force, i, w in zip(feeds, predicted.tolist(), interval, measurement, strict=True)
    ]


@dataclasses.dataclass(frozen=True)
class WindowEntry:
    """A recording's steady window that became a row: its span (s), gauge and mean."""

    window: int
    start: float
    end: float
    gauge: str
    samples: int
    particle_size_m: float
    mass_flow_kg_s: float
    belt_speed_m_s: float | None
    """None: no belt/speed in the recording (the fit took its default)."""
    mean_force_n: float
    scatter_n: float
    """The standard deviation of its samples."""

    @classmethod
    def of(cls, number: int, window: SteadyWindow) -> WindowEntry:
        point = window.point
        return cls(
            window=number,
            start=window.start_s,
            end=window.end_s,
            gauge=window.gauge,
            samples=window.samples,
            particle_size_m=point.particle_size,
            mass_flow_kg_s=point.mass_flow,
            belt_speed_m_s=point.belt_speed,
            mean_force_n=point.lateral_force,
            scatter_n=window.scatter_n,
        )

    def text(self, origin: float) -> str:
        return (
            f"  {self.window:4d}  {self.start - origin:8.2f} s .. {self.end - origin:8.2f} s"
            f"  {self.gauge}  {1e3 * self.particle_size_m:.1f} mm  {self.mass_flow_kg_s:.4g} kg/s"
            f"  mean {self.mean_force_n:.4g} N of {self.samples} samples"
            f" (sd {self.scatter_n:.3g} N)"
        )


@dataclasses.dataclass(frozen=True)
class CalibrationReport:
    """Everything ``calibrate`` reports; ``fit`` and ``evaluation`` only with its rows asked
    for, ``windows`` only for recordings.
    """

    fractal_dimension: Estimate
    scale: Estimate
    intervals: Intervals | None
    """None: the fit has no degrees of freedom."""
    measurement_scatter: MeasuredScatter | None
    """What replicate rows or the recording's windows measured (None: neither)."""
    sample_interval: tuple[float, float] | None
    """(narrowest, widest) half-width over the prediction (1) of one sample's 95 % interval
    over the rows, with the measured scatter: the tolerance ``prediction_tolerance: auto``
    takes with the parameters written (None: no scatter measured, or no interval)."""
    summary: FitSummary
    warnings: list[FitWarning]
    evaluation_summary: FitSummary | None
    data: str
    belt_speed_m_s: float
    output: str | None
    fit: list[FitRow] | None = None
    evaluation: list[FitRow] | None = None
    windows: list[WindowEntry] | None = None
    predictions: list[FeedPrediction] | None = None

    def json(self) -> dict[str, Any]:
        """The report as JSON values (the parts not asked for left out)."""
        document = dataclasses.asdict(self)
        for optional in ("fit", "evaluation", "windows", "predictions"):
            if document[optional] is None:
                del document[optional]
        return document

    def text(self) -> str:
        lines = [
            f"calibrated on {self.data} (belt speed {self.belt_speed_m_s:g} m/s where a row "
            "states none)",
            f"  fractal dimension Q = {self.fractal_dimension.text()}",
            f"  scale C             = {self.scale.text()}",
            f"fit: {self.summary.text()}",
        ]
        if self.intervals is not None:
            lines.append(self.intervals.text())
        if self.measurement_scatter is not None:
            scatter = self.measurement_scatter
            plural = "" if scatter.groups == 1 else "s"
            source = (
                f"steady window{plural}"
                if self.windows is not None
                else f"group{plural} of replicate rows"
            )
            lines.append(
                f"measurement scatter: {100 * scatter.relative:.2f} % (relative standard "
                f"deviation, pooled over {scatter.groups} {source}, "
                f"{scatter.degrees_of_freedom} degrees of freedom)"
            )
        if self.sample_interval is not None:
            low, high = self.sample_interval
            lines.append(
                f"95 % interval of one sample: +-{100 * low:.2f} % to +-{100 * high:.2f} % "
                "over the rows (the measurement scatter added; what prediction_tolerance: "
                "auto takes)"
            )
        if self.evaluation_summary is not None:
            lines.append(f"evaluation: {self.evaluation_summary.text()}")
        if self.windows is not None:
            lines.append(f"steady windows ({len(self.windows)}), the rows of the fit:")
            origin = min((w.start for w in self.windows), default=0.0)
            lines.extend(w.text(origin) for w in self.windows)
        lines.extend(warning.text() for warning in self.warnings)
        lines.extend(prediction.text() for prediction in self.predictions or ())
        for title, rows in (("fit", self.fit), ("evaluation", self.evaluation)):
            if rows:
                lines += [f"{title} rows:", FitRow.HEADER, *(row.text() for row in rows)]
        if self.output:
            lines.append(f"parameters written to {self.output}")
        return "\n".join(lines)


def calibration_report(
    result: CalibrationResult,
    table: CalibrationTable,
    evaluation: tuple[CalibrationTable, FloatArray, FloatArray] | None,
    *,
    data: str,
    belt_speed: float,
    output: str | None,
    rows: bool,
    windows: Sequence[SteadyWindow] | None,
    measurement_scatter: MeasuredScatter | None,
) -> CalibrationReport:
    """The report of ``result`` fitted to ``table`` (and, if given, its model's prediction
    of another table: ``evaluation``, as (table, predicted, relative error)).
    """
    warnings = [
        FitWarning(
            warning.doubt.value,
            warning.message,
            [int(table.lines[r]) for r in warning.rows[:WARNING_ROWS_SHOWN]],
        )
        for warning in result.warnings
    ]
    if table.ignored_columns:
        ignored = ", ".join(map(repr, table.ignored_columns))
        warnings.append(FitWarning("ignored_columns", f"column(s) {ignored} ignored", []))
    fitted = result.parameters
    uncertainty = result.uncertainty
    diameter = fitted.inner_diameter
    fit_rows = _rows(table, result.predicted, result.relative_error, uncertainty, diameter)
    evaluation_rows = None if evaluation is None else _rows(*evaluation, uncertainty, diameter)
    return CalibrationReport(
        fractal_dimension=Estimate(fitted.fractal_dimension, result.fractal_dimension_stderr),
        scale=Estimate(fitted.scale, result.scale_stderr),
        intervals=None if uncertainty is None else _intervals(uncertainty, table, diameter),
        measurement_scatter=measurement_scatter,
        sample_interval=None
        if uncertainty is None or measurement_scatter is None
        else _widths(
            uncertainty.relative_half_width(
                table.data.particle_size, diameter, scatter=measurement_scatter.relative
            )
        ),
        summary=FitSummary.of(table, result.relative_error, _inside(fit_rows)),
        warnings=warnings,
        evaluation_summary=None
        if evaluation is None or evaluation_rows is None
        else FitSummary.of(evaluation[0], evaluation[2], _inside(evaluation_rows)),
        data=data,
        belt_speed_m_s=belt_speed,
        output=output,
        fit=fit_rows if rows else None,
        evaluation=(([] if evaluation_rows is None else evaluation_rows) if rows else None),
        windows=None
        if windows is None
        else [WindowEntry.of(n, w) for n, w in enumerate(windows, start=1)],
    )


def _intervals(uncertainty: FitUncertainty, table: CalibrationTable, diameter: float) -> Intervals:
    prediction, measurement = _relative_half_widths(uncertainty, table.data.particle_size, diameter)
    return Intervals(
        confidence=INTERVAL_CONFIDENCE,
        student_t=student_quantile(INTERVAL_CONFIDENCE, uncertainty.degrees_of_freedom),
        degrees_of_freedom=uncertainty.degrees_of_freedom,
        prediction_relative=_widths(prediction),
        measurement_relative=_widths(measurement),
        covariance=uncertainty,
    )


def _widths(relative: FloatArray) -> tuple[float, float]:
    """The narrowest and widest of ``relative`` half-widths."""
    return float(relative.min()), float(relative.max())


def _relative_half_widths(
    uncertainty: FitUncertainty, sizes: FloatArray, diameter: float
) -> tuple[FloatArray, FloatArray]:
    """Over the prediction (1), at ``sizes`` (m): the half-widths of its 95 % interval and of
    a measurement's (the fit's residual scatter added).
    """
    return (
        uncertainty.relative_half_width(sizes, diameter),
        uncertainty.relative_half_width(sizes, diameter, scatter=uncertainty.residual_scatter),
    )


def _inside(rows: list[FitRow]) -> npt.NDArray[np.bool_] | None:
    if any(row.inside is None for row in rows):
        return None
    return np.array([row.inside for row in rows], dtype=bool)


def _rows(
    table: CalibrationTable,
    predicted: FloatArray,
    relative: FloatArray,
    uncertainty: FitUncertainty | None,
    diameter: float,
) -> list[FitRow]:
    """Each row with its prediction's and a measurement's intervals (``uncertainty`` None:
    none), the measured force inside the latter or not.
    """
    data = table.data
    if uncertainty is None:
        nothing = [None] * len(data)
        interval: list[float | None] = list(nothing)
        measurement: list[float | None] = list(nothing)
        inside: list[bool | None] = list(nothing)
    else:
        prediction, single = _relative_half_widths(uncertainty, data.particle_size, diameter)
        interval, half = (predicted * prediction).tolist(), predicted * single
        measurement = half.tolist()
        inside = (np.abs(data.lateral_force - predicted) <= half).tolist()
    return [
        FitRow(int(line), float(d), float(m), float(v), float(f), float(p), float(r), i, w, k)
        for line, d, m, v, f, p, r, i, w, k in zip(
            table.lines,
            data.particle_size,
            data.mass_flow,
            data.belt_speed,
            data.lateral_force,
            predicted,
            relative,
            interval,
            measurement,
            inside,
            strict=True,
        )
    ]
