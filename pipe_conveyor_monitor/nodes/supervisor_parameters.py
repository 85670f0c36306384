"""The supervisor node's parameters, and the settings they make (SI units throughout)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipe_conveyor_monitor.detection.input_screen import ScreenLimits
from pipe_conveyor_monitor.detection.overload import DetectionLimits
from pipe_conveyor_monitor.fieldbus.alarm_settings import AlarmServerSettings
from pipe_conveyor_monitor.nodes.diagnostics import DIAGNOSTICS_PARAMETERS
from pipe_conveyor_monitor.nodes.ros_parameters import NodeParameter, node_parameter
from pipe_conveyor_monitor.recording.files import RetentionSettings
from pipe_conveyor_monitor.recording.mcap_recorder import RecordingSettings
from pipe_conveyor_monitor.visualisation.rerun_sink import RerunSettings, SinkMode

__all__ = [
    "SUPERVISOR_PARAMETERS",
    "alarm_server_settings_from",
    "detection_limits_from",
    "recording_settings_from",
    "rerun_settings_from",
    "screen_limits_from",
]

_LIMITS = DetectionLimits()
_SCREEN = ScreenLimits()
_RERUN = RerunSettings()
_ALARMS = AlarmServerSettings()


SUPERVISOR_PARAMETERS: dict[str, NodeParameter] = {
    "absolute_limit": node_parameter(
        _LIMITS.absolute_limit,
        "measured force above which the belt is at risk (ERROR)",
        "N",
        0.0,
        1000000.0,
    ),
    "prediction_tolerance": node_parameter(
        _LIMITS.prediction_tolerance,
        "share by which measured may exceed predicted before a WARN; above the model's error",
        "1",
        0.0,
        10.0,
    ),
    "debounce": node_parameter(
        _LIMITS.debounce,
        "time measured must exceed the prediction before the WARN",
        "s",
        0.0,
        600.0,
    ),
    "fill_ratio_limit": node_parameter(
        _LIMITS.fill_ratio_limit,
        "fill ratio above which the feed is an overfeed (WARN)",
        "1",
        0.0,
        5.0,
    ),
    "max_lump_size": node_parameter(
        _LIMITS.max_lump_size, "particle size above which lumps are oversize (WARN)", "m", 0.0, 1.0
    ),
    "stale_timeout": node_parameter(
        _LIMITS.stale_timeout,
        "silence of measurement or prediction after which it is STALE",
        "s",
        0.01,
        3600.0,
    ),
    "hysteresis": node_parameter(
        _LIMITS.hysteresis,
        "share of a threshold the value must fall below it to clear",
        "1",
        0.0,
        0.5,
    ),
    "gauges": node_parameter(
        list(_SCREEN.gauges),
        "frame ids of the gauges supervised (empty: learn them from belt/lateral_force)",
        read_only=True,
        min_items=0,
        distinct=True,
    ),
    "stamp_tolerance": node_parameter(
        _SCREEN.stamp_tolerance,
        "largest distance between a measurement's stamp and the clock; beyond it, refused",
        "s",
        0.001,
        1.0e9,
    ),
    "forget_gauge_after": node_parameter(
        _SCREEN.forget_after,
        "silence after which a learnt gauge is let go (gauges empty only)",
        "s",
        1.0,
        1.0e6,
    ),
    "input_fault_hold": node_parameter(
        10.0,
        "how long the inputs status stays WARN after a refused input",
        "s",
        0.0,
        3600.0,
    ),
    "suite_nodes": node_parameter(
        ["strain_sensor", "lateral_force_model"],
        "nodes of the suite in this namespace that must report on /diagnostics (any other "
        "heard there is watched too)",
        read_only=True,
    ),
    "node_timeout": node_parameter(
        5.0,
        "silence on /diagnostics after which a node of the suite is reported missing (STALE)",
        "s",
        0.1,
        3600.0,
        read_only=True,
    ),
    **DIAGNOSTICS_PARAMETERS,
    # recording
    "recording.enabled": node_parameter(True, "record every topic to MCAP", read_only=True),
    "recording.all_topics": node_parameter(
        False, "also record every other topic in the graph", read_only=True
    ),
    "recording.directory": node_parameter(
        "recordings", "directory of the MCAP files", read_only=True
    ),
    "recording.prefix": node_parameter(
        "pipe_conveyor", "start of the MCAP file names", read_only=True
    ),
    "recording.split_size": node_parameter(
        512 * 1024 * 1024,
        "file size after which a new file starts",
        "byte",
        1024,
        2**40,
        read_only=True,
    ),
    "recording.split_duration": node_parameter(
        3600.0, "duration after which a new file starts", "s", 1.0, 604800.0, read_only=True
    ),
    "recording.max_total_size": node_parameter(
        10 * 1024**3,
        "total size of this recorder's files beyond which the oldest go (0: no limit)",
        "byte",
        0,
        2**50,
        read_only=True,
    ),
    "recording.max_age": node_parameter(
        30 * 86400.0,
        "age beyond which this recorder's files go (0: no limit)",
        "s",
        0.0,
        1.0e9,
        read_only=True,
    ),
    "recording.incident_retention": node_parameter(
        365 * 86400.0,
        "age up to which a file that holds an incident is kept, whatever the size (0: always)",
        "s",
        0.0,
        1.0e9,
        read_only=True,
    ),
    "recording.max_lost_fraction": node_parameter(
        0.0,
        "share of a topic's messages lost before the supervisor took them, per report, above "
        "which recording is WARN (0: any loss)",
        "1",
        0.0,
        1.0,
    ),
    "recording.flush_period": node_parameter(
        0.5,
        "period of writing buffered messages out (what a crash can lose)",
        "s",
        0.05,
        1.0,
        read_only=True,
    ),
    # alarm server
    "alarm_server.enabled": node_parameter(
        False, "serve the alarm registers to a PLC or SCADA over Modbus TCP", read_only=True
    ),
    "alarm_server.address": node_parameter(
        _ALARMS.address,
        "IP address to listen on (127.0.0.1: this machine only; the plant network "
        "interface's address lets the PLC in)",
        read_only=True,
    ),
    "alarm_server.port": node_parameter(
        _ALARMS.port,
        "TCP port (502, the Modbus port, needs privileges)",
        "1",
        1,
        65535,
        read_only=True,
    ),
    "alarm_server.unit_id": node_parameter(
        _ALARMS.unit_id,
        "Modbus unit (device) id that answers (others get exception 0B, broadcasts to 0 no answer)",
        "1",
        1,
        255,
        read_only=True,
    ),
    "alarm_server.hold": node_parameter(
        5.0,
        "how long each held level register keeps the most severe level it saw (at least "
        "twice the PLC's poll; 0: held = live)",
        "s",
        0.0,
        60.0,
        read_only=True,
    ),
    "alarm_server.max_connections": node_parameter(
        _ALARMS.max_connections,
        "clients at once; one more closes the connection idle the longest",
        "1",
        1,
        256,
        read_only=True,
    ),
    "alarm_server.idle_timeout": node_parameter(
        _ALARMS.idle_timeout_s,
        "a client that sends nothing for this long is disconnected",
        "s",
        1.0,
        86400.0,
        read_only=True,
    ),
    # rerun
    "rerun.mode": node_parameter(  # bytes: the exports' own writing, not a node's sink
        "none",
        "rerun sink",
        choices=tuple(m.value for m in SinkMode if m is not SinkMode.BYTES),
        read_only=True,
    ),
    "rerun.url": node_parameter(_RERUN.url, "viewer gRPC URL (mode connect)", read_only=True),
    "rerun.path": node_parameter(str(_RERUN.path), ".rrd file (mode save)", read_only=True),
    "rerun.grpc_port": node_parameter(
        _RERUN.grpc_port, "gRPC port on 127.0.0.1 (mode serve)", "1", 1, 65535, read_only=True
    ),
    "rerun.web_port": node_parameter(
        _RERUN.web_port, "web viewer port on 127.0.0.1 (mode serve)", "1", 1, 65535, read_only=True
    ),
}


def detection_limits_from(values: Mapping[str, Any]) -> DetectionLimits:
    """The detector's thresholds."""
    return DetectionLimits(
        absolute_limit=float(values["absolute_limit"]),
        prediction_tolerance=float(values["prediction_tolerance"]),
        debounce=float(values["debounce"]),
        fill_ratio_limit=float(values["fill_ratio_limit"]),
        max_lump_size=float(values["max_lump_size"]),
        stale_timeout=float(values["stale_timeout"]),
        hysteresis=float(values["hysteresis"]),
    )


def screen_limits_from(values: Mapping[str, Any]) -> ScreenLimits:
    """What the detector refuses; ``gauges`` empty (or unset, as ``[]`` in a parameters file
    leaves it) means: learn them.
    """
    return ScreenLimits(
        gauges=tuple(str(g) for g in values["gauges"] or ()),
        stamp_tolerance=float(values["stamp_tolerance"]),
        forget_after=float(values["forget_gauge_after"]),
    )


def recording_settings_from(values: Mapping[str, Any], identity: str) -> RecordingSettings:
    """The recorder's settings; ``identity`` (the node's namespace and name) in file names."""
    return RecordingSettings(
        directory=Path(str(values["recording.directory"])),
        prefix=str(values["recording.prefix"]),
        identity=identity,
        retention=RetentionSettings(
            max_total_bytes=int(values["recording.max_total_size"]),
            max_age_s=float(values["recording.max_age"]),
            incident_retention_s=float(values["recording.incident_retention"]),
        ),
        split_bytes=int(values["recording.split_size"]),
        split_seconds=float(values["recording.split_duration"]),
        flush_period_s=float(values["recording.flush_period"]),
    )


def rerun_settings_from(values: Mapping[str, Any]) -> RerunSettings:
    """The rerun sink's settings."""
    return RerunSettings(
        mode=SinkMode(values["rerun.mode"]),
        url=str(values["rerun.url"]),
        path=Path(str(values["rerun.path"])),
        grpc_port=int(values["rerun.grpc_port"]),
        web_port=int(values["rerun.web_port"]),
    )


def alarm_server_settings_from(values: Mapping[str, Any]) -> AlarmServerSettings:
    """Where the alarm server listens.

    Raises:
        AlarmServerSettingsError: an address that is not an IP address.
    """
    return AlarmServerSettings(
        address=str(values["alarm_server.address"]),
        port=int(values["alarm_server.port"]),
        unit_id=int(values["alarm_server.unit_id"]),
        max_connections=int(values["alarm_server.max_connections"]),
        idle_timeout_s=float(values["alarm_server.idle_timeout"]),
    )
