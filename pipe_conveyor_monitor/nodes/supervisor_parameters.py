"""The supervisor node's settings, each declared once (SI units throughout): the
detector's thresholds and input screen, the suite it watches, its diagnostics, the
recording, the alarm server and the rerun view. Its ROS parameters are these declarations
(:func:`node_parameters`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.detection.input_screen import ScreenLimits
from pipe_conveyor_monitor.detection.overload import DetectionLimits
from pipe_conveyor_monitor.detection.station_monitor import StationSettings
from pipe_conveyor_monitor.fieldbus.alarm_settings import AlarmParameters
from pipe_conveyor_monitor.nodes.diagnostics import DiagnosticsSettings
from pipe_conveyor_monitor.nodes.ros_parameters import NodeParameter, node_parameters
from pipe_conveyor_monitor.recording.files import RetentionSettings
from pipe_conveyor_monitor.recording.mcap_recorder import RecordingSettings
from pipe_conveyor_monitor.visualisation.rerun_sink import RerunSettings

__all__ = [
    "SUPERVISOR_PARAMETERS",
    "RecordingParameters",
    "SupervisorSettings",
]

DAY_S = 86400.0


def plant_recording() -> RecordingSettings:
    """What a plant keeps: 10 GiB and 30 days of recordings, incidents for a year."""
    return RecordingSettings(
        directory=Path("recordings"),
        retention=RetentionSettings(
            max_total_bytes=10 * 1024**3, max_age_s=30 * DAY_S, incident_retention_s=365 * DAY_S
        ),
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecordingParameters:
    """Whether to record, what, the recorder's files, and the loss that is a WARN."""

    enabled: bool = setting(True, "record every topic to MCAP", read_only=True)
    all_topics: bool = setting(False, "also record every other topic in the graph", read_only=True)
    files: RecordingSettings = group(plant_recording)
    max_lost_fraction: float = setting(
        0.0,
        "share of a topic's messages lost before the supervisor took them, per report, above "
        "which recording is WARN (0: any loss)",
        "1",
        0.0,
        1.0,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class SupervisorSettings:
    """Everything the supervisor node is set with."""

    detection: DetectionLimits = group(DetectionLimits)
    screen: ScreenLimits = group(ScreenLimits)
    input_fault_hold: float = setting(
        10.0, "how long the inputs status stays WARN after a refused input", "s", 0.0, 3600.0
    )
    suite_nodes: tuple[str, ...] = setting(
        ("strain_sensor", "lateral_force_model"),
        "nodes of the suite in this namespace that must report on /diagnostics (any other "
        "heard there is watched too)",
        read_only=True,
    )
    node_timeout: float = setting(
        5.0,
        "silence on /diagnostics after which a node of the suite is reported missing (STALE)",
        "s",
        0.1,
        3600.0,
        read_only=True,
    )
    diagnostics: DiagnosticsSettings = group(DiagnosticsSettings)
    recording: RecordingParameters = group(RecordingParameters, "recording.")
    alarm_server: AlarmParameters = group(AlarmParameters, "alarm_server.")
    rerun: RerunSettings = group(RerunSettings, "rerun.")
    station: StationSettings = group(StationSettings, "station.")


SUPERVISOR_PARAMETERS: dict[str, NodeParameter] = node_parameters(SupervisorSettings())
