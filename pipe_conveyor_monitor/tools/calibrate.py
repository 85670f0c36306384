"""calibrate: fit the lateral-force model's Q and C to measured forces, from a CSV or from
the supervisor's recordings.

    calibrate DATA.csv [--params-file BASE.yaml] [--belt-speed V] [--output FIT.yaml]
              [--evaluate OTHER.csv] [--predict SIZE FLOW [SPEED]]... [--rows] [--json]
    calibrate --mcap FILE.mcap... [--steady-for S] [--settle S] [--feed-tolerance R]
              [--ripple-period S] [...]
    calibrate --mcap FILE.mcap... --stations [--params-file SUPERVISOR.yaml]
              [--held-out OTHER.mcap...] [--confidence P] [--output BAND.yaml] [--json]

The CSV header is ``particle_size_m,mass_flow_kg_s,lateral_force_n`` (m, kg/s, N), with an
optional ``belt_speed_m_s`` (m/s) per row. The plant's other parameters (geometry, density,
friction, ...) come from ``--params-file`` (the study rig's defaults without it);
``--output`` writes them back with the fitted Q and C, as a file
``lateral_force_model --ros-args --params-file FIT.yaml`` accepts. The report gives the fit,
a summary of the errors and the doubts about it; ``--rows`` adds the table of every row.
An unusable input is one line on standard error and exit status 2.

With ``--mcap``, the rows are the recording's steady windows: the feed (particle size, mass
flow, belt speed) steady for ``--steady-for`` s with no incident open; each row is the mean
measured force of one gauge after the first ``--settle`` s of its window, and its "line" is
the window's number in the report; ``--ripple-period`` (idler spacing / belt speed, s)
averages each over a whole number of idler passes, so that their ripple cancels. The plant's
parameters default to the ones the recording holds for its lateral_force_model.

With ``--stations``, it learns the supervisor's station's normal band instead: each roller's
force over the ring's median as a linear function of the fill ratio and belt speed, with its
``--confidence`` prediction interval (calibration/station_band.py), from the station's
patterns in the steady windows. The station is the supervisor's in ``--params-file`` (else
the one the recording holds); ``--held-out`` reports how much of other recordings the band
covers; ``--output`` writes the parameters file back (every node's section) with the
supervisor's ``station.band`` set: the supervisor's roller_out_of_band rule then runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from pipe_conveyor_monitor.calibration.band_report import BandReport, band_report
from pipe_conveyor_monitor.calibration.csv_table import read_calibration_csv
from pipe_conveyor_monitor.calibration.recorded_windows import (
    recorded_model_parameters,
    recorded_windows,
    window_table,
)
from pipe_conveyor_monitor.calibration.report import (
    CalibrationReport,
    calibration_report,
    feed_predictions,
)
from pipe_conveyor_monitor.calibration.station_band import (
    band_samples,
    learned_band,
    station_in_recording,
    station_settings,
)
from pipe_conveyor_monitor.core.settings import declared_settings
from pipe_conveyor_monitor.detection.feed_health import FeedBounds
from pipe_conveyor_monitor.detection.roller_band import RollerBand
from pipe_conveyor_monitor.detection.station_monitor import StationSettings
from pipe_conveyor_monitor.physics.calibration import (
    CalibrationResult,
    evaluate,
    fit,
    replicate_scatter,
)
from pipe_conveyor_monitor.physics.parameters import (
    ModelParameters,
    model_parameters_from,
    model_parameters_to_mapping,
)
from pipe_conveyor_monitor.physics.prediction_interval import (
    FitUncertainty,
    MeasuredScatter,
    pooled_scatter,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.steady_windows import WindowSettings
from pipe_conveyor_monitor.tools.cli import REFUSED, refuse
from pipe_conveyor_monitor.tools.errors import ToolInputError
from pipe_conveyor_monitor.tools.parameters_file import (
    node_key,
    read_node_parameters,
    read_parameters_document,
    section_key,
    write_node_parameters,
    write_parameters_document,
)

__all__ = ["main"]

DEFAULT_BELT_SPEED = 2.0
SUPERVISOR = "supervisor"


def main(argv: Sequence[str] | None = None) -> int:
    arguments = _parser().parse_args(argv)
    try:
        report = _run(arguments)
    except REFUSED as error:
        return refuse("calibrate", error)
    print(json.dumps(report.json(), indent=2) if arguments.json else report.text())
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="calibrate", description=__doc__.split("\n\n")[0])
    parser.add_argument("data", type=Path, nargs="?", help="CSV of measured points to fit")
    parser.add_argument("--mcap", type=Path, nargs="+", help="fit the steady windows of these")
    defaults = WindowSettings()
    parser.add_argument(
        "--steady-for", type=float, default=defaults.steady_for, help="s of steady feed (--mcap)"
    )
    parser.add_argument(
        "--settle", type=float, default=defaults.settle, help="s left out at a window's start"
    )
    parser.add_argument(
        "--feed-tolerance",
        type=float,
        default=defaults.tolerance,
        help="relative change of the feed that ends a window",
    )
    parser.add_argument(
        "--ripple-period",
        type=float,
        default=defaults.ripple_period,
        help="s between idler passes (idler spacing / belt speed); 0: average every sample",
    )
    parser.add_argument("--params-file", type=Path, help="plant parameters to start from")
    parser.add_argument(
        "--belt-speed",
        type=float,
        help="belt speed of rows without their own, m/s (default: params file, else 2.0)",
    )
    parser.add_argument("--output", type=Path, help="write the fitted parameters file here")
    parser.add_argument("--evaluate", type=Path, help="CSV of further points to predict")
    parser.add_argument(
        "--predict",
        type=float,
        nargs="+",
        action="append",
        metavar="VALUE",
        help="SIZE_M MASS_FLOW_KG_S [BELT_SPEED_M_S]: also the fitted model's prediction for "
        "this feed, with its intervals (may be given again)",
    )
    parser.add_argument("--rows", action="store_true", help="also report every row")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--stations", action="store_true", help="learn the station's rollers' band (--mcap)"
    )
    parser.add_argument(
        "--held-out", type=Path, nargs="+", help="recordings the band is checked on (--stations)"
    )
    parser.add_argument(
        "--confidence", type=float, default=0.95, help="the band's coverage (--stations)"
    )
    return parser


def _bounds(base: ModelParameters) -> FeedBounds:
    return FeedBounds.of_tube(inner_diameter=base.inner_diameter, bulk_density=base.bulk_density)


def _run(arguments: argparse.Namespace) -> CalibrationReport | BandReport:
    if (arguments.data is None) == (arguments.mcap is None):
        raise ToolInputError("give either a CSV file or --mcap FILE...")
    if arguments.stations or arguments.held_out:
        return _learn_band(arguments)
    recordings = Recordings(arguments.mcap) if arguments.mcap else None
    recorded = recorded_windows(recordings, _window_settings(arguments)) if recordings else None
    node_parameters: dict[str, Any] = (
        read_node_parameters(arguments.params_file)
        if arguments.params_file
        else recorded_model_parameters(recordings, *recorded)
        if recordings and recorded
        else {}
    )
    base = model_parameters_from(node_parameters)
    LateralForceModel(base)  # the base must be a model before any row is read
    bounds = _bounds(base)
    belt_speed = (
        arguments.belt_speed
        if arguments.belt_speed is not None
        else node_parameters.get("belt_speed", DEFAULT_BELT_SPEED)
    )
    if (
        isinstance(belt_speed, bool)
        or not isinstance(belt_speed, int | float)
        or not bounds.min_belt_speed <= belt_speed <= bounds.max_belt_speed
    ):
        raise ToolInputError(
            f"belt speed must lie in [{bounds.min_belt_speed:g}, {bounds.max_belt_speed:g}] "
            f"m/s, got {belt_speed!r}"
        )
    belt_speed = float(belt_speed)
    if recorded is not None:
        windows = recorded[0]
        table = window_table(windows, default_belt_speed=belt_speed, bounds=bounds)
    else:
        windows = None
        table = read_calibration_csv(arguments.data, default_belt_speed=belt_speed, bounds=bounds)
    result = fit(table.data, base)
    evaluation = None
    if arguments.evaluate:
        other = read_calibration_csv(
            arguments.evaluate, default_belt_speed=belt_speed, bounds=bounds
        )
        evaluation = (other, *evaluate(LateralForceModel(result.parameters), other.data))
    scatter = (
        replicate_scatter(table.data)
        if windows is None
        else pooled_scatter(
            [w.point.lateral_force for w in windows],
            [w.scatter_n for w in windows],
            [w.samples for w in windows],
        )
    )
    if arguments.output:
        write_node_parameters(
            arguments.output,
            node_parameters
            | model_parameters_to_mapping(result.parameters)
            | {"belt_speed": belt_speed, "uncertainty": _uncertainty_mapping(result, scatter)},
            comment="lateral_force_model parameters calibrated by "
            f"`calibrate {_source(arguments)}`",
        )
    feeds = _feeds(arguments.predict or [], belt_speed, bounds)
    report = calibration_report(
        result,
        table,
        evaluation,
        data=_source(arguments),
        belt_speed=belt_speed,
        output=None if arguments.output is None else str(arguments.output),
        rows=arguments.rows,
        windows=windows,
        measurement_scatter=scatter,
    )
    if feeds is None:
        return report
    return dataclasses.replace(report, predictions=feed_predictions(result, feeds))


def _feeds(
    asked: list[list[float]], belt_speed: float, bounds: FeedBounds
) -> list[tuple[float, float, float]] | None:
    """The feeds of ``--predict`` (size m, flow kg/s, speed m/s or ``belt_speed``), each
    value inside the model's bounds; None when none was asked for.

    Raises:
        ToolInputError: a feed of other than two or three values, or a value outside.
    """
    if not asked:
        return None
    rows = []
    for values in asked:
        if len(values) not in (2, 3):
            raise ToolInputError(
                f"--predict takes SIZE_M MASS_FLOW_KG_S [BELT_SPEED_M_S], got {len(values)} values"
            )
        size, flow, speed = (*values, belt_speed)[:3]
        for name, value, good, allowed in (
            (
                "particle size",
                size,
                0 < size < bounds.max_particle_size,
                f"(0, {bounds.max_particle_size:g}) m",
            ),
            (
                "mass flow",
                flow,
                0 < flow <= bounds.max_mass_flow,
                f"(0, {bounds.max_mass_flow:g}] kg/s",
            ),
            (
                "belt speed",
                speed,
                bounds.min_belt_speed <= speed <= bounds.max_belt_speed,
                f"[{bounds.min_belt_speed:g}, {bounds.max_belt_speed:g}] m/s",
            ),
        ):
            if not good:  # NaN too
                raise ToolInputError(f"--predict: {name} must lie in {allowed}, got {value:g}")
        rows.append((size, flow, speed))
    return rows


def _uncertainty_mapping(
    result: CalibrationResult, scatter: MeasuredScatter | None
) -> dict[str, float | int]:
    """The fit's covariance as the node's ``uncertainty.*`` parameters, with the measured
    ``scatter`` of one measurement where there is one (without degrees of freedom: 0 of
    them, and the node publishes no interval).
    """
    fitted = result.parameters
    known = result.uncertainty or FitUncertainty(
        q_variance=0.0,
        q_log_scale_covariance=0.0,
        log_scale_variance=0.0,
        residual_scatter=0.0,
        measurement_scatter=0.0,
        degrees_of_freedom=0,
        fractal_dimension=fitted.fractal_dimension,
        scale=fitted.scale,
    )
    if scatter is not None:
        known = dataclasses.replace(known, measurement_scatter=scatter.relative)
    return {setting.name: setting.default for setting in declared_settings(known)}


def _learn_band(arguments: argparse.Namespace) -> BandReport:
    if not arguments.stations or arguments.mcap is None:
        raise ToolInputError("--held-out goes with --stations, and --stations with --mcap")
    if not 0.5 <= arguments.confidence < 1.0:
        raise ToolInputError(f"--confidence must lie in [0.5, 1), got {arguments.confidence}")
    windows = _window_settings(arguments)
    document = None
    if arguments.params_file:
        document = read_parameters_document(arguments.params_file)
        parameters = read_node_parameters(arguments.params_file, SUPERVISOR)
        station = station_settings(parameters, str(arguments.params_file))
    else:
        station = station_in_recording(Recordings(arguments.mcap))
    learning = band_samples(Recordings(arguments.mcap), station, windows)
    band = learned_band(learning, arguments.confidence)
    held_out = (
        band_samples(Recordings(arguments.held_out), station, windows)
        if arguments.held_out
        else None
    )
    if arguments.output:
        _write_band(arguments, document, station, band)
    return band_report(
        band,
        learning,
        held_out,
        data=_source(arguments),
        held_out_data=None
        if arguments.held_out is None
        else " ".join(map(str, arguments.held_out)),
        output=None if arguments.output is None else str(arguments.output),
    )


def _write_band(
    arguments: argparse.Namespace,
    document: dict[str, Any] | None,
    station: StationSettings,
    band: RollerBand,
) -> None:
    """The parameters file (every section of ``--params-file``, else the supervisor's with
    the recording's station) with the supervisor's ``station.band`` set to ``band``.
    """
    learned = {name: _plain(value) for name, value in asdict(band.settings()).items()}
    if document is None:
        station_values = {k: _plain(v) for k, v in asdict(station).items() if k != "band"}
        document = {node_key(SUPERVISOR): {"ros__parameters": {"station": station_values}}}
    key = section_key(document, SUPERVISOR)
    assert key is not None  # the station was read from it
    parameters = document[key]["ros__parameters"]
    parameters["station"] = {**parameters.get("station", {}), "band": learned}
    write_parameters_document(
        arguments.output,
        document,
        comment="the station's parameters"
        + ("" if arguments.params_file is None else f" of {arguments.params_file}")
        + f" with its rollers' band, learned by `calibrate {_source(arguments)} --stations "
        f"--steady-for {arguments.steady_for:g}`",
    )


def _plain(value: object) -> object:
    return list(value) if isinstance(value, tuple) else value


def _source(arguments: argparse.Namespace) -> str:
    return (
        str(arguments.data)
        if arguments.mcap is None
        else "--mcap " + " ".join(map(str, arguments.mcap))
    )


def _window_settings(arguments: argparse.Namespace) -> WindowSettings:
    if not arguments.steady_for > arguments.settle >= 0:
        raise ToolInputError(
            f"--steady-for ({arguments.steady_for:g} s) must exceed --settle "
            f"({arguments.settle:g} s), and --settle be >= 0"
        )
    if not 0 <= arguments.feed_tolerance < 1:
        raise ToolInputError(f"--feed-tolerance must lie in [0, 1), got {arguments.feed_tolerance}")
    if not 0 <= arguments.ripple_period < arguments.steady_for - arguments.settle:
        raise ToolInputError(
            f"--ripple-period must lie in [0, --steady-for - --settle), got "
            f"{arguments.ripple_period}"
        )
    return WindowSettings(
        steady_for=arguments.steady_for,
        settle=arguments.settle,
        tolerance=arguments.feed_tolerance,
        ripple_period=arguments.ripple_period,
    )


if __name__ == "__main__":
    sys.exit(main())
