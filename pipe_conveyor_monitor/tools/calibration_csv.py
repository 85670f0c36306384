"""Reading calibration points from CSV.

The header is ``particle_size_m,mass_flow_kg_s,lateral_force_n`` (m, kg/s, N).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from pipe_conveyor_monitor.physics.calibration import CalibrationPoint
from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = ["COLUMNS", "read_calibration_csv"]

COLUMNS = ("particle_size_m", "mass_flow_kg_s", "lateral_force_n")


def read_calibration_csv(path: Path) -> list[CalibrationPoint]:
    """Points of a calibration CSV, in file order.

    Raises:
        ToolInputError: unreadable file, missing column, a value that is not a finite number,
            a size <= 0 m, a mass flow < 0 kg/s, or no data rows.
    """
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            reader = csv.DictReader(stream)
            header = reader.fieldnames or []
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise ToolInputError(
                    f"{path}: missing column(s) {', '.join(missing)}; "
                    f"the header must name {','.join(COLUMNS)}"
                )
            points = [_point(path, reader.line_num, row) for row in reader]
    except OSError as error:
        raise ToolInputError(f"{path}: cannot read: {error.strerror}") from error
    if not points:
        raise ToolInputError(f"{path}: no data rows")
    return points


def _point(path: Path, line: int, row: dict[str, str | None]) -> CalibrationPoint:
    size, flow, force = (_number(path, line, row, column) for column in COLUMNS)
    if size <= 0.0:
        raise ToolInputError(f"{path}:{line}: particle_size_m must be > 0 m, got {size:g}")
    if flow < 0.0:
        raise ToolInputError(f"{path}:{line}: mass_flow_kg_s must be >= 0 kg/s, got {flow:g}")
    return CalibrationPoint(particle_size=size, mass_flow=flow, lateral_force=force)


def _number(path: Path, line: int, row: dict[str, str | None], column: str) -> float:
    text = (row.get(column) or "").strip()
    try:
        value = float(text)
    except ValueError:
        raise ToolInputError(f"{path}:{line}: {column} is not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ToolInputError(f"{path}:{line}: {column} is not finite: {text!r}")
    return value
