"""Reading calibration rows from CSV: one clear error, naming the file and line, for every
row or file that cannot be used.

The header names ``particle_size_m,mass_flow_kg_s,lateral_force_n`` (m, kg/s, N) and, if
the rows were measured at different belt speeds, ``belt_speed_m_s`` (m/s; an empty cell takes
the default). Other columns are ignored and named. UTF-8, with or without the byte-order
mark spreadsheet programs write. Every value must be finite and plausible: a particle
smaller than the tube, a mass flow above 0 (an empty belt predicts no force to fit) and
within the model's bounds, a force above 0, a belt speed in the model's range.
"""

from __future__ import annotations

import array
import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.calibration.errors import CalibrationInputError
from pipe_conveyor_monitor.core.config_files import ConfigFileError, check_regular
from pipe_conveyor_monitor.detection.feed_health import FeedBounds
from pipe_conveyor_monitor.physics.calibration import CalibrationData

MAX_CSV_BYTES = 1024**3
"""The largest calibration table read (streamed: about 20 million rows)."""
__all__ = ["COLUMNS", "SPEED_COLUMN", "CalibrationTable", "check_bounds", "read_calibration_csv"]

COLUMNS = ("particle_size_m", "mass_flow_kg_s", "lateral_force_n")
SPEED_COLUMN = "belt_speed_m_s"


@dataclasses.dataclass(frozen=True)
class CalibrationTable:
    """The rows of one file, the file line of each row, and the columns it ignored."""

    path: Path
    data: CalibrationData
    lines: npt.NDArray[np.int64]
    ignored_columns: tuple[str, ...]


def read_calibration_csv(
    path: Path, *, default_belt_speed: float, bounds: FeedBounds
) -> CalibrationTable:
    """The rows of a calibration CSV, in file order.

    Raises:
        CalibrationInputError: unreadable or not UTF-8 or not CSV, a missing column, a value that
            is not a finite number or lies outside its bounds, or no data rows.
    """
    columns: list[array.array[float]] = [array.array("d") for _ in (*COLUMNS, SPEED_COLUMN)]
    lines = array.array("q")
    line = 0
    try:
        check_regular(path, max_bytes=MAX_CSV_BYTES)
        with path.open(newline="", encoding="utf-8-sig") as stream:
            reader = csv.reader(stream)
            header = [name.strip() for name in next(reader, [])]
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise CalibrationInputError(
                    f"{path}: missing column(s) {', '.join(missing)}; "
                    f"the header must name {','.join(COLUMNS)}"
                )
            wanted = [header.index(c) for c in COLUMNS]
            speed_at = header.index(SPEED_COLUMN) if SPEED_COLUMN in header else None
            for row in reader:
                line = reader.line_num
                if not any(cell.strip() for cell in row):
                    continue  # a blank line
                if len(row) < len(header):
                    raise CalibrationInputError(
                        f"{path}:{line}: {len(row)} value(s), the header names {len(header)}"
                    )
                for column, index, name in zip(columns, wanted, COLUMNS, strict=False):
                    column.append(_number(path, line, name, row[index]))
                speed = row[speed_at].strip() if speed_at is not None else ""
                columns[-1].append(
                    _number(path, line, SPEED_COLUMN, speed) if speed else default_belt_speed
                )
                lines.append(line)
    except UnicodeDecodeError as error:
        raise CalibrationInputError(
            f"{path}: not UTF-8 text (byte {error.start}); save the CSV as UTF-8"
        ) from None
    except csv.Error as error:
        raise CalibrationInputError(f"{path}:{line + 1}: not CSV: {error}") from None
    except OSError as error:
        raise CalibrationInputError(f"{path}: cannot read: {error.strerror}") from error
    except ConfigFileError as error:
        raise CalibrationInputError(str(error)) from None
    if not lines:
        raise CalibrationInputError(f"{path}: no data rows")
    line_numbers = np.frombuffer(lines, dtype=np.int64)
    data = CalibrationData(*(np.frombuffer(c, dtype=np.float64) for c in columns))
    check_bounds(path, data, line_numbers, bounds)
    ignored = tuple(name for name in header if name not in (*COLUMNS, SPEED_COLUMN))
    return CalibrationTable(path, data, line_numbers, ignored)


def _number(path: Path, line: int, name: str, text: str) -> float:
    """One cell as a finite number; CalibrationInputError naming the place otherwise."""
    try:
        value = float(text)
    except ValueError:
        shown = text if len(text) <= 40 else text[:40] + "..."
        raise CalibrationInputError(f"{path}:{line}: {name} is not a number: {shown!r}") from None
    if not math.isfinite(value):
        raise CalibrationInputError(f"{path}:{line}: {name} is not finite: {text.strip()!r}")
    return value


def check_bounds(
    path: Path, data: CalibrationData, lines: npt.NDArray[np.int64], bounds: FeedBounds
) -> None:
    """Every value within the model's bounds; CalibrationInputError naming the first row outside."""
    checks = (  # name, values, low, high, unit, whether low and high are excluded
        ("particle_size_m", data.particle_size, 0.0, bounds.max_particle_size, "m", True, True),
        ("mass_flow_kg_s", data.mass_flow, 0.0, bounds.max_mass_flow, "kg/s", True, False),
        ("lateral_force_n", data.lateral_force, 0.0, np.inf, "N", True, False),
        (
            SPEED_COLUMN,
            data.belt_speed,
            bounds.min_belt_speed,
            bounds.max_belt_speed,
            "m/s",
            False,
            False,
        ),
    )
    for name, values, low, high, unit, open_low, open_high in checks:
        outside = (values <= low) if open_low else (values < low)
        outside |= (values >= high) if open_high else (values > high)
        bad = np.flatnonzero(outside)
        if bad.size:
            interval = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
            raise CalibrationInputError(
                f"{path}:{lines[bad[0]]}: {name} must lie in {interval} {unit}, "
                f"got {values[bad[0]]:g}"
            )
