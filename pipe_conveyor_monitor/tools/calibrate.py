"""calibrate: fit the lateral-force model's Q and C to a CSV of measured forces.

    calibrate DATA.csv [--params-file BASE.yaml] [--belt-speed V] [--output FIT.yaml]
              [--evaluate OTHER.csv] [--json]

The CSV header is ``particle_size_m,mass_flow_kg_s,lateral_force_n`` (m, kg/s, N). The
plant's other parameters (geometry, density, friction, ...) come from ``--params-file``
(the study rig's defaults without it); ``--output`` writes them back with the fitted Q and
C, as a file ``lateral_force_model --ros-args --params-file FIT.yaml`` accepts.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pipe_conveyor_monitor.physics.calibration import (
    CalibrationResult,
    PointPrediction,
    evaluate,
    fit,
)
from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.physics.parameters import (
    ModelParameters,
    model_parameters_from,
    model_parameters_to_mapping,
)
from pipe_conveyor_monitor.physics.predictor import LateralForceModel
from pipe_conveyor_monitor.tools.calibration_csv import read_calibration_csv
from pipe_conveyor_monitor.tools.errors import ToolError
from pipe_conveyor_monitor.tools.parameters_file import read_node_parameters, write_node_parameters

__all__ = ["main"]

DEFAULT_BELT_SPEED = 2.0


def main(argv: Sequence[str] | None = None) -> int:
    arguments = _parser().parse_args(argv)
    try:
        report = _run(arguments)
    except (ToolError, ModelDomainError) as error:
        print(f"calibrate: error: {type(error).__name__}: {error}", file=sys.stderr)
        return 1
    print(json.dumps(report, indent=2) if arguments.json else _text(report))
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="calibrate", description=__doc__.split("\n\n")[0])
    parser.add_argument("data", type=Path, help="CSV of measured points to fit")
    parser.add_argument("--params-file", type=Path, help="plant parameters to start from")
    parser.add_argument(
        "--belt-speed",
        type=float,
        help="belt speed of the data, m/s (default: params file, else 2.0)",
    )
    parser.add_argument("--output", type=Path, help="write the fitted parameters file here")
    parser.add_argument("--evaluate", type=Path, help="CSV of further points to predict")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def _run(arguments: argparse.Namespace) -> dict[str, Any]:
    node_parameters: dict[str, Any] = (
        read_node_parameters(arguments.params_file) if arguments.params_file else {}
    )
    base = model_parameters_from(node_parameters)
    belt_speed = float(
        arguments.belt_speed
        if arguments.belt_speed is not None
        else node_parameters.get("belt_speed", DEFAULT_BELT_SPEED)
    )
    result = fit(read_calibration_csv(arguments.data), base, belt_speed=belt_speed)
    evaluation: tuple[PointPrediction, ...] = ()
    if arguments.evaluate:
        evaluation = evaluate(
            LateralForceModel(result.parameters),
            read_calibration_csv(arguments.evaluate),
            belt_speed=belt_speed,
        )
    if arguments.output:
        write_node_parameters(
            arguments.output,
            node_parameters
            | model_parameters_to_mapping(result.parameters)
            | {"belt_speed": belt_speed},
            comment=f"lateral_force_model parameters calibrated by `calibrate {arguments.data}`",
        )
    return _report(result, evaluation, belt_speed, arguments)


def _report(
    result: CalibrationResult,
    evaluation: Sequence[PointPrediction],
    belt_speed: float,
    arguments: argparse.Namespace,
) -> dict[str, Any]:
    fitted: ModelParameters = result.parameters
    return {
        "fractal_dimension": {
            "value": fitted.fractal_dimension,
            "standard_error": result.fractal_dimension_stderr,
        },
        "scale": {"value": fitted.scale, "standard_error": result.scale_stderr},
        "fit": [_row(e) for e in result.fitted_points],
        "evaluation": [_row(e) for e in evaluation],
        "data": str(arguments.data),
        "belt_speed_m_s": belt_speed,
        "output": None if arguments.output is None else str(arguments.output),
    }


def _row(point: PointPrediction) -> dict[str, float]:
    return {
        "particle_size_m": point.particle_size,
        "mass_flow_kg_s": point.mass_flow,
        "measured_n": point.measured,
        "predicted_n": point.predicted,
        "relative_error": point.relative_error,
    }


def _text(report: dict[str, Any]) -> str:
    def estimate(entry: dict[str, Any]) -> str:
        se = entry["standard_error"]
        return f"{entry['value']:.6g}" + (
            " (no standard error: no degrees of freedom)" if se is None else f" +/- {se:.2g}"
        )

    lines = [
        f"calibrated on {report['data']} ({len(report['fit'])} points, "
        f"belt speed {report['belt_speed_m_s']:g} m/s)",
        f"  fractal dimension Q = {estimate(report['fractal_dimension'])}",
        f"  scale C             = {estimate(report['scale'])}",
    ]
    for title in ("fit", "evaluation"):
        if report[title]:
            lines.append(f"{title}:")
            lines.append(
                "  particle_size_m  mass_flow_kg_s  measured_n  predicted_n  relative_error"
            )
            lines.extend(
                f"  {r['particle_size_m']:15.4g}  {r['mass_flow_kg_s']:14.5g}"
                f"  {r['measured_n']:10.4g}  {r['predicted_n']:11.4g}"
                f"  {100 * r['relative_error']:+13.2f} %"
                for r in report[title]
            )
    if report["output"]:
        lines.append(f"parameters written to {report['output']}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
