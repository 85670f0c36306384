"""The tare kept on disk, so that a restart keeps the belt's zero.

One YAML file per strain_sensor: the gauges, their zero offsets strain_0 (dimensionless),
the standard deviation of each over the tare window (the belt's steadiness when it was
taken), the number of samples, and when (UTC). Written to a temporary file, synced and
renamed over the old one: a crash or a full disk leaves the old tare or the new one, never
half of either.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from pipe_conveyor_monitor.acquisition.errors import TareFileError
from pipe_conveyor_monitor.acquisition.force_calibration import tare_offsets
from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml

__all__ = ["KeptTare", "TareRecord", "Zero", "read_tare", "tare_path", "tare_record", "write_tare"]

FORMAT = 1


@dataclasses.dataclass(frozen=True, kw_only=True)
class TareRecord:
    """A tare: per gauge its offset and standard deviation (strain), the samples, when."""

    gauges: tuple[str, ...]
    offsets: tuple[float, ...]
    deviations: tuple[float, ...]
    samples: int
    time_utc: str

    def describe(self) -> str:
        """One line for a log or a status."""
        worst = max(self.deviations, default=0.0)
        return f"tared {self.time_utc} ({self.samples} samples, deviation <= {worst:.3g})"


def tare_record(
    window: npt.ArrayLike,
    gauges: tuple[str, ...],
    *,
    min_samples: int,
    max_deviation: float,
    now: datetime.datetime,
) -> TareRecord:
    """The tare of an unloaded strain window shaped (samples, gauges).

    Raises:
        TareRefusedError: the window is too short, not finite or not steady.
    """
    strain = np.asarray(window, dtype=np.float64)
    offsets = tare_offsets(strain, min_samples=min_samples, max_deviation=max_deviation)
    return TareRecord(
        gauges=gauges,
        offsets=tuple(float(x) for x in offsets),
        deviations=tuple(float(x) for x in strain.std(axis=0)),
        samples=int(strain.shape[0]),
        time_utc=now.astimezone(datetime.UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
    )


def write_tare(path: Path, record: TareRecord) -> None:
    """Keep ``record`` at ``path`` (its directory made if missing), atomically.

    Raises:
        OSError: the directory or the file cannot be written (the old file, if any, stays).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    document = {"format": FORMAT} | dataclasses.asdict(record)
    document = {k: list(v) if isinstance(v, tuple) else v for k, v in document.items()}
    text = "# strain_sensor tare: zero offsets (strain) per gauge, written by ~/tare\n"
    text += yaml.safe_dump(document, sort_keys=False)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with temporary.open("w", encoding="utf-8") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        temporary.replace(path)
    finally:
        temporary.unlink(missing_ok=True)
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def read_tare(path: Path) -> TareRecord | None:
    """The tare kept at ``path``; None if there is none.

    Raises:
        TareFileError: the file cannot be read or is not a tare (not YAML, a missing or
            malformed entry, lengths that differ, values that are not finite).
    """
    if not path.exists() and not path.is_symlink():
        return None
    try:
        document = load_yaml(path)
    except ConfigFileError as error:
        raise TareFileError(str(error)) from None
    if not isinstance(document, dict):
        raise TareFileError(f"{path}: not a tare (expected a mapping)")
    return _record(path, document)


def _record(path: Path, document: dict[str, Any]) -> TareRecord:
    try:
        gauges = tuple(str(g) for g in document["gauges"])
        offsets = tuple(float(x) for x in document["offsets"])
        deviations = tuple(float(x) for x in document["deviations"])
        samples = int(document["samples"])
        time_utc = str(document["time_utc"])
    except KeyError as error:
        raise TareFileError(f"{path}: no {error.args[0]!r} entry") from None
    except (TypeError, ValueError) as error:
        raise TareFileError(f"{path}: malformed entry: {error}") from None
    if not len(gauges) == len(offsets) == len(deviations) or not gauges:
        raise TareFileError(
            f"{path}: {len(gauges)} gauges, {len(offsets)} offsets, {len(deviations)} "
            "deviations: one of each per gauge"
        )
    if not all(math.isfinite(x) for x in (*offsets, *deviations)):
        raise TareFileError(f"{path}: offsets and deviations must be finite")
    return TareRecord(
        gauges=gauges,
        offsets=offsets,
        deviations=deviations,
        samples=samples,
        time_utc=time_utc,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class Zero:
    """Where the gauges' zero offsets come from, and what is wrong with them ("": nothing)."""

    source: str
    problem: str = ""


def tare_path(directory: str, namespace: str, node: str) -> Path | None:
    """``<directory>/tare_<namespace>_<node>.yaml`` (None: no directory, nothing kept)."""
    if not directory:
        return None
    parts = [p for p in namespace.split("/") if p] + [node]
    return Path(directory) / f"tare_{'_'.join(parts)}.yaml"


class KeptTare:
    """A strain_sensor's tare on disk and the state of its zero."""

    def __init__(self, path: Path | None, gauges: tuple[str, ...]) -> None:
        self.path = path
        self.gauges = gauges
        self.zero = Zero(source="none", problem="not tared")

    def load(self) -> tuple[TareRecord | None, str]:
        """The kept tare to apply (None: none or unusable) and a line for the log."""
        if self.path is None:
            return None, "no tare is kept (state_directory is empty)"
        try:
            record = read_tare(self.path)
        except TareFileError as error:
            self.zero = Zero(source="none", problem=f"not tared: {error}")
            return None, f"kept tare not used: {error}"
        if record is None:
            return None, f"no kept tare in {self.path}"
        if record.gauges != self.gauges:
            self.zero = Zero(
                source="none",
                problem=f"not tared: {self.path} holds a tare of gauges {list(record.gauges)}, "
                f"not of {list(self.gauges)}",
            )
            return None, f"kept tare not used: {self.zero.problem}"
        self.zero = Zero(source=f"{record.describe()}, kept in {self.path}")
        return record, f"{record.describe()}: loaded from {self.path}"

    def set_by_parameter(self, offsets: tuple[float, ...]) -> None:
        """The offsets came from the strain_offsets parameter (a file or ``ros2 param set``)."""
        if any(offset != 0.0 for offset in offsets):
            self.zero = Zero(source="strain_offsets parameter")
        else:
            self.zero = Zero(
                source="none",
                problem="not tared: strain_offsets are 0 and no tare is kept; call ~/tare "
                "with the belt running empty",
            )

    def keep(self, record: TareRecord) -> str:
        """Keep a tare just taken; "" or why it could not be kept (it applies until a restart)."""
        if self.path is None:
            self.zero = Zero(source=f"{record.describe()}, not kept (state_directory is empty)")
            return ""
        try:
            write_tare(self.path, record)
        except OSError as error:
            why = f"{self.path}: {error.strerror or error}"
            self.zero = Zero(
                source=record.describe(), problem=f"tare not kept, lost at a restart: {why}"
            )
            return why
        self.zero = Zero(source=f"{record.describe()}, kept in {self.path}")
        return ""
