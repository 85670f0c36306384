"""The station a supervisor's parameters name (a parameters file's, or the ones a recording
holds for it), for what reads its patterns again offline: calibrate and review.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipe_conveyor_monitor.core.config_files import flattened
from pipe_conveyor_monitor.core.settings import SettingValueError, settings_from
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor, StationSettings
from pipe_conveyor_monitor.detection.station_pattern import StationGeometryError
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.setting_changes import recorded_value

__all__ = ["recorded_station", "station_of"]


def station_of(parameters: Mapping[str, Any], where: str) -> StationSettings | None:
    """The station in a supervisor's parameters (nested as in a file, or by dotted name);
    None when they name none.

    Raises:
        ReviewError: a station that is no ring, a band that is none for it, or a value its
            setting cannot take.
    """
    try:
        station = settings_from(StationSettings, flattened(parameters), "station.")
        geometry = station.geometry()
        if geometry is None:
            return None
        StationMonitor(station, geometry)  # its baselines and band fit its rollers
    except (SettingValueError, StationGeometryError) as error:
        raise ReviewError(f"{where}: {error}") from None
    except ValueError as error:  # a BandError among them
        raise ReviewError(f"{where}: station {station.name!r}: {error}") from None
    return station


def recorded_station(recorded: Mapping[str, str], where: str) -> StationSettings | None:
    """The station in the parameters a recording holds for its supervisor (their texts)."""
    return station_of({name: recorded_value(text) for name, text in recorded.items()}, where)
