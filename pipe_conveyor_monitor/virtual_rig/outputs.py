"""The rig's results out: a CSV that ``calibrate`` reads as it is, each case's force over
time as MCAP (the suite's own topics and standard types) and as a rerun recording (the
review tool's layout), and a plot of force against size. Every file is written beside its
final name and renamed into place, so an interrupted run never leaves half a file.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator, Sequence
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
    "write_case_mcap",
    "write_case_rrd",
    "write_results_csv",
    "write_size_plot",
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
    standard error (N), the bed and the static-bed forces, the wall time and the stiffness
    note (``calibrate`` ignores the extra columns and names them).
    """
    with _replacing(path) as partial, partial.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(CSV_COLUMNS)
        for result in results:
            writer.writerow(
                [
                    f"{result.case.particle_size:.6g}",
                    f"{config.mass_flow:.6g}",
                    f"{result.steady.mean:.6g}",
                    f"{config.belt_speed:.6g}",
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
                ]
            )


def _samples(config: RigConfig, result: CaseResult) -> Iterator[Sample]:
    """The case as the suite's signals: the patch force as the measured force of a gauge
    named after the case; the feed it stands for; the belt speed (0 while settling).
    """
    name = result.case.name
    for time, force in zip(result.series.time.tolist(), result.series.force.tolist(), strict=True):
        speed = config.belt_speed if time > result.series.belt_start else 0.0
        yield Sample(Signal.MEASURED, name, time, time, force)
        yield Sample(Signal.PARTICLE_SIZE, name, time, time, result.case.particle_size)
        yield Sample(Signal.MASS_FLOW, name, time, time, config.mass_flow)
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
        failure = write_rrd(partial, [*notes, *_samples(config, result)], absolute_limit=math.nan)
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
        for sequence, sample in enumerate(_samples(config, result)):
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


def write_size_plot(path: Path, config: RigConfig, results: Sequence[CaseResult]) -> None:
    """Steady force against particle size with 95 % error bars, the static-bed force, and
    the configuration's reference curve (e.g. the study's DEM table) beside them.
    """
    figure, axes = plt.subplots(figsize=(7.5, 5))
    ordered = sorted(results, key=lambda r: r.case.particle_size)
    sizes = [r.case.particle_size * 1e3 for r in ordered]
    axes.errorbar(
        sizes,
        [r.steady.mean for r in ordered],
        yerr=[CONFIDENCE * r.steady.standard_error for r in ordered],
        fmt="o-",
        capsize=4,
        label=f"virtual rig, belt at {config.belt_speed:g} m/s (95 % interval)",
    )
    axes.plot(sizes, [r.static_force for r in ordered], "s--", label="virtual rig, bed at rest")
    axes.plot(
        sizes,
        [r.expectation.carried_force for r in ordered],
        ":",
        color="grey",
        label="column carried by the belt's friction, rho_b g D1 / (4 f2)",
    )
    if config.reference is not None:
        axes.plot(
            [d * 1e3 for d in config.reference.diameters],
            config.reference.forces,
            "k^-",
            label=config.reference.label,
        )
    axes.set_xlabel("particle size (mm)")
    axes.set_ylabel("lateral force on the patch (N)")
    axes.set_title(f"{config.name}: {config.scaling_note}", fontsize=8)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    with _replacing(path) as partial:
        figure.savefig(partial, format=path.suffix.lstrip(".") or "png", dpi=110)
    plt.close(figure)
