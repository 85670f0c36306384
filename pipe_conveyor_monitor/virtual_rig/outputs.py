"""The rig's results out: a CSV that ``calibrate`` reads as it is, each case's force over
time as MCAP (the suite's own topics and standard types) and as a rerun recording (the
review tool's layout), and a plot of force against the sweep's axis (size, depth, fill ratio
or belt speed). Every file is written beside its
final name and renamed into place, so an interrupted run never leaves half a file.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")  # files only, no screen
import matplotlib.pyplot as plt
from mcap_ros2.writer import Writer as Ros2Writer

from pipe_conveyor_monitor.calibration.csv_table import COLUMNS, SPEED_COLUMN
from pipe_conveyor_monitor.core.topics import BELT_SPEED, MASS_FLOW, MEASURED_FORCE, PARTICLE_SIZE
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.recording.message_definitions import ros2msg_definition
from pipe_conveyor_monitor.review.exports import write_rrd
from pipe_conveyor_monitor.review.streams import Sample, Signal
from pipe_conveyor_monitor.virtual_rig.case_run import CaseResult
from pipe_conveyor_monitor.virtual_rig.config import RigConfig

__all__ = [
    "CSV_COLUMNS",
    "PlotAxis",
    "plot_axis",
    "write_case_mcap",
    "write_case_rrd",
    "write_force_plot",
    "write_results_csv",
]

CONFIDENCE = 1.96
"""Error bars: +- this many standard errors (95 % for a normal mean)."""
CSV_COLUMNS = (
    *COLUMNS,
    SPEED_COLUMN,
    "standard_error_n",
    "case",
    "spheres",
    "packing_fraction",
    "bed_height_m",
    "static_force_n",
    "janssen_static_force_n",
    "carried_force_n",
    "wall_time_s",
    "stiffness",
    "column_height_m",
    "patch_bottom_m",
    "patch_top_m",
)
FORCE_TOPIC = MEASURED_FORCE.under("/")
FEED_TOPICS = {
    Signal.PARTICLE_SIZE: PARTICLE_SIZE.under("/"),
    Signal.MASS_FLOW: MASS_FLOW.under("/"),
    Signal.BELT_SPEED: BELT_SPEED.under("/"),
}


@contextmanager
def _replacing(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path``, renamed onto it when the block ends normally."""
    partial = path.with_name(f".{path.name}.partial")
    try:
        yield partial
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)


def write_results_csv(path: Path, config: RigConfig, results: Sequence[CaseResult]) -> None:
    """One row per case: the calibration columns (m, kg/s, N, m/s), then the steady mean's
    standard error (N), the bed and the static-bed forces, the wall time, the stiffness
    note, the column's height its amount stands for and the patch (m) (``calibrate``
    ignores the extra columns and names them).
    """
    with _replacing(path) as partial, partial.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(CSV_COLUMNS)
        for result in results:
            writer.writerow(
                [
                    f"{result.case.particle_size:.6g}",
                    f"{result.case.mass_flow:.6g}",
                    f"{result.steady.mean:.6g}",
                    f"{result.case.belt_speed:.6g}",
                    f"{result.steady.standard_error:.3g}",
                    result.case.name,
                    result.bed.spheres,
                    f"{result.bed.packing_fraction:.4f}",
                    f"{result.bed.height:.4f}",
                    f"{result.static_force:.6g}",
                    f"{result.expectation.force:.6g}",
                    f"{result.expectation.carried_force:.6g}",
                    f"{result.wall_time:.1f}",
                    config.scaling_note,
                    f"{result.column_height:.4f}",
                    f"{result.patch.bottom:.4f}",
                    f"{result.patch.top:.4f}",
                ]
            )


def _samples(result: CaseResult) -> Iterator[Sample]:
    """The case as the suite's signals: the patch force as the measured force of a gauge
    named after the case; the feed it stands for; the belt speed (0 while settling).
    """
    name = result.case.name
    for time, force in zip(result.series.time.tolist(), result.series.force.tolist(), strict=True):
        speed = result.case.belt_speed if time > result.series.belt_start else 0.0
        yield Sample(Signal.MEASURED, name, time, time, force)
        yield Sample(Signal.PARTICLE_SIZE, name, time, time, result.case.particle_size)
        yield Sample(Signal.MASS_FLOW, name, time, time, result.case.mass_flow)
        yield Sample(Signal.BELT_SPEED, name, time, time, speed)


def write_case_rrd(path: Path, config: RigConfig, result: CaseResult) -> None:
    """The case as a rerun recording with the review tool's entities and blueprint; the
    stiffness scaling, if any, as a warning at the start.

    Raises:
        OSError: rerun could not write it (the disk full, say); nothing is left at ``path``.
    """
    notes = (
        [Sample(Signal.EVENT, result.case.name, 0.0, 0.0, 0.0, text=config.scaling_note)]
        if config.softened_shear_modulus is not None
        else []
    )
    with _replacing(path) as partial:
        # no prediction is written, so no limit is drawn
        failure = write_rrd(partial, [*notes, *_samples(result)], absolute_limit=math.nan)
        if failure is not None:
            raise OSError(f"cannot write {path}: {failure}")


def write_case_mcap(path: Path, config: RigConfig, result: CaseResult) -> None:
    """The case as MCAP: ``/belt/lateral_force`` (geometry_msgs/WrenchStamped, force.x in N,
    frame_id the case), ``/feed/particle_size`` (m), ``/feed/mass_flow`` (kg/s) and
    ``/belt/speed`` (m/s) as std_msgs/Float64, stamped with the simulated time; metadata
    ``virtual_rig`` holds the configuration's name, the case, the stiffness note, the
    sphere count and the engine.
    """
    with _replacing(path) as partial, partial.open("wb") as stream:
        writer = Ros2Writer(stream)
        wrench = writer.register_msgdef(
            "geometry_msgs/msg/WrenchStamped", ros2msg_definition("geometry_msgs/msg/WrenchStamped")
        )
        number = writer.register_msgdef(
            "std_msgs/msg/Float64", ros2msg_definition("std_msgs/msg/Float64")
        )
        writer.add_metadata(
            "virtual_rig",
            {
                "rig": config.name,
                "case": result.case.name,
                "stiffness": config.scaling_note,
                "spheres": str(result.bed.spheres),
                "time_step_s": repr(config.timing.step),
                "engine": result.engine,
            },
        )
        for sequence, sample in enumerate(_samples(result)):
            stamp = round(sample.time_s * NS_PER_S)
            if sample.signal is Signal.MEASURED:
                message = {
                    "header": {
                        "stamp": {"sec": stamp // NS_PER_S, "nanosec": stamp % NS_PER_S},
                        "frame_id": sample.gauge,
                    },
                    "wrench": {
                        "force": {"x": sample.value, "y": 0.0, "z": 0.0},
                        "torque": {"x": 0.0, "y": 0.0, "z": 0.0},
                    },
                }
                writer.write_message(FORCE_TOPIC, wrench, message, stamp, stamp, sequence)
            else:
                writer.write_message(
                    FEED_TOPICS[sample.signal],
                    number,
                    {"data": sample.value},
                    stamp,
                    stamp,
                    sequence,
                )
        writer.finish()  # type: ignore[no-untyped-call]


@dataclasses.dataclass(frozen=True)
class PlotAxis:
    """What a sweep's plot draws force against: a name for the file (``force_vs_<name>``),
    the axis label, each case's value on it and the series a case belongs to (the cases
    that differ only along the axis).
    """

    name: str
    label: str
    value: Callable[[CaseResult], float]
    series: Callable[[CaseResult], str]


def _column_value(result: CaseResult) -> float:
    return result.case.column.fill_ratio or result.bed.height - result.patch.centre


def plot_axis(config: RigConfig) -> PlotAxis:
    """Particle size if the sweep has several; else the column (the patch's depth below the
    settled top, or the fill ratio); else the belt speed.
    """
    cases = config.cases
    if len({case.particle_size for case in cases}) > 1:
        return PlotAxis(
            "size",
            "particle size (mm)",
            lambda r: r.case.particle_size * 1e3,
            lambda r: f"{r.case.column.description}, belt at {r.case.belt_speed:g} m/s",
        )
    if len({case.column for case in cases}) > 1:
        by_fill = cases[0].column.fill_ratio is not None
        return PlotAxis(
            "fill_ratio" if by_fill else "depth",
            "fill ratio" if by_fill else "depth of the patch's centre below the bed's top (m)",
            _column_value,
            lambda r: f"belt at {r.case.belt_speed:g} m/s",
        )
    return PlotAxis(
        "belt_speed",
        "belt speed (m/s)",
        lambda r: r.case.belt_speed,
        lambda r: r.case.column.description,
    )


def write_force_plot(path: Path, config: RigConfig, results: Sequence[CaseResult]) -> None:
    """Steady force against the sweep's axis (:func:`plot_axis`) with 95 % error bars, per
    series, the static-bed force and the force at which the belt carries the column beside
    it (and eq. 7's force at rest against depth; the model's law, force proportional to the
    fill ratio, against the fill ratio), each point of a fixed-count column marked
    with the column's height, and the configuration's reference curves (against size).
    """
    axis = plot_axis(config)
    figure, axes = plt.subplots(figsize=(7.5, 5))
    every_series = list(dict.fromkeys(axis.series(r) for r in results))
    for series in every_series:
        members = sorted((r for r in results if axis.series(r) == series), key=axis.value)
        values = [axis.value(r) for r in members]
        named = f", {series}" if len(every_series) > 1 else ""
        axes.errorbar(
            values,
            [r.steady.mean for r in members],
            yerr=[CONFIDENCE * r.steady.standard_error for r in members],
            fmt="o-",
            capsize=4,
            label=f"virtual rig, {series} (95 % interval)",
        )
        axes.plot(values, [r.static_force for r in members], "s--", label=f"bed at rest{named}")
        axes.plot(
            values,
            [r.expectation.carried_force for r in members],
            ":",
            color="grey",
            label=f"carried by the belt's friction, rho_b g D1 / (4 f2){named}",
        )
        if axis.name == "fill_ratio":
            # the model's law through the largest fill ratio's force
            largest = members[-1]
            axes.plot(
                [0.0, values[-1]],
                [0.0, largest.steady.mean],
                "--",
                color="black",
                linewidth=0.8,
                label=f"proportional to the fill ratio (the model's law){named}",
            )
        if axis.name == "depth":
            axes.plot(
                values,
                [r.expectation.force for r in members],
                "-.",
                color="grey",
                label=f"eq. 7 at rest (n of eq. 2, Walker ordering){named}",
            )
        for r, value in zip(members, values, strict=True):
            if r.case.column.spheres is not None:
                axes.annotate(
                    f"h {r.column_height:.3g} m",
                    (value, r.steady.mean),
                    textcoords="offset points",
                    xytext=(4, -12),
                    fontsize=7,
                )
    if axis.name == "size":
        for reference in config.references:
            axes.plot(
                [d * 1e3 for d in reference.diameters],
                reference.forces,
                "^-",
                label=reference.label,
            )
    axes.set_ylim(bottom=0.0)
    axes.set_xlabel(axis.label)
    axes.set_ylabel("lateral force on the patch (N)")
    axes.set_title(f"{config.name}: {config.scaling_note}", fontsize=8)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=7)
    figure.tight_layout()
    with _replacing(path) as partial:
        figure.savefig(partial, format=path.suffix.lstrip(".") or "png", dpi=110)
    plt.close(figure)
