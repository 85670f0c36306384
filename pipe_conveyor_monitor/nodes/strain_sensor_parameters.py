"""The strain_sensor node's parameters, and the pure settings each group of them makes.

Every value is SI (REP 103); bridge readings are ratios Vout / Vex (V/V). Names with a dot
belong to one source and are read only when that source is selected.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError, SourceConfigError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge
from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.signal_chain import ChainSettings
from pipe_conveyor_monitor.acquisition.sources.modbus_poller import (
    RegisterDataType,
    RegisterMap,
    RegisterType,
)
from pipe_conveyor_monitor.acquisition.sources.modbus_tcp import ModbusSettings
from pipe_conveyor_monitor.acquisition.sources.simulated_rig import PLANT_BIAS
from pipe_conveyor_monitor.acquisition.sources.tdms_replay import TdmsReplaySettings
from pipe_conveyor_monitor.core.feed import BELT_SPEED_RANGE
from pipe_conveyor_monitor.detection.gauge_health import GaugeLimits
from pipe_conveyor_monitor.nodes.diagnostics import DIAGNOSTICS_PARAMETERS
from pipe_conveyor_monitor.nodes.modbus_parameters import (
    MODBUS_PARAMETERS,
    modbus_connection_from,
)
from pipe_conveyor_monitor.nodes.ros_parameters import NodeParameter, node_parameter

__all__ = [
    "SOURCES",
    "STRAIN_SENSOR_PARAMETERS",
    "calibration_from",
    "chain_settings_from",
    "gauge_limits_from",
    "modbus_settings_from",
    "tdms_settings_from",
]

SOURCES = ("simulated", "modbus", "tdms")
UNITS = tuple(unit.value for unit in ReadingUnit)


STRAIN_SENSOR_PARAMETERS: dict[str, NodeParameter] = {
    "source": node_parameter(
        "simulated", "where bridge samples come from", choices=SOURCES, read_only=True
    ),
    "gauges": node_parameter(
        ["gauge_0"],
        "frame id of each gauge channel, in channel order",
        read_only=True,
        min_items=1,
        distinct=True,
    ),
    "force_gains": node_parameter(
        [1.0e5], "k, lateral force per unit strain of each gauge (plant calibration)", "N"
    ),
    "strain_offsets": node_parameter(
        [0.0], "strain_0, strain of each gauge with the belt running empty (~/tare)", "1"
    ),
    "gauge_factor": node_parameter(2.0, "GF, gauge factor", "1", 0.5, 10.0),
    "gauge_resistance": node_parameter(120.0, "R_gauge, gauge resistance", "ohm", 1.0, 100000.0),
    "lead_resistance": node_parameter(
        0.0, "R_lead, resistance of one lead wire", "ohm", 0.0, 1000.0
    ),
    "excitation": node_parameter(
        5.0, "Vex, bridge excitation (for readings in V)", "V", 0.1, 50.0, read_only=True
    ),
    "sample_rate": node_parameter(
        1000.0,
        "rate of the samples (simulated rig, Modbus poll); TDMS files state theirs",
        "Hz",
        1.0,
        100000.0,
        read_only=True,
    ),
    "cutoff_frequency": node_parameter(
        20.0, "low-pass cut-off (-3 dB), below half the sample rate", "Hz", 0.01, 50000.0
    ),
    "filter_order": node_parameter(4, "order of the Butterworth low-pass", "1", 1, 12),
    "publish_rate": node_parameter(
        100.0,
        "rate of belt/strain and belt/lateral_force; divides the sample rate",
        "Hz",
        0.1,
        10000.0,
    ),
    "full_scale": node_parameter(
        0.002, "abs(Vout / Vex) at the converter's full scale (saturation)", "V/V", 1e-06, 1.0
    ),
    "gap_timeout": node_parameter(
        0.1, "gap in the sample stamps that restarts the filter", "s", 0.0001, 60.0
    ),
    "read_period": node_parameter(
        0.01, "period of taking samples from the source", "s", 0.001, 1.0, read_only=True
    ),
    "tare_window": node_parameter(
        2.0, "length of the unloaded signal ~/tare averages", "s", 0.1, 600.0
    ),
    "tare_max_deviation": node_parameter(
        5e-06, "largest standard deviation of strain ~/tare accepts as steady", "1", 0.0, 1.0
    ),
    "state_directory": node_parameter(
        "state",
        "directory of the kept tare (tare_<namespace>_<node>.yaml), loaded at start; "
        "empty: the tare is not kept",
        read_only=True,
    ),
    "stale_timeout": node_parameter(
        1.0, "sample silence after which a gauge is STALE", "s", 0.01, 3600.0
    ),
    "max_dropped_fraction": node_parameter(
        0.01, "share of non-finite samples per report above which a gauge is WARN", "1", 0.0, 1.0
    ),
    **DIAGNOSTICS_PARAMETERS,
    # source: simulated
    "simulated.scenario": node_parameter(
        "", "scenario file of gauge events (empty: none)", read_only=True
    ),
    "simulated.plant_bias": node_parameter(
        PLANT_BIAS, "true force over the model's prediction", "1", 0.1, 10.0, read_only=True
    ),
    "simulated.zero_offset": node_parameter(
        3e-05,
        "true strain of each simulated gauge on an empty belt",
        "1",
        -0.01,
        0.01,
        read_only=True,
    ),
    "simulated.belt_speed": node_parameter(
        2.0, "belt speed until belt/speed arrives", "m/s", *BELT_SPEED_RANGE, read_only=True
    ),
    "simulated.seed": node_parameter(
        0, "seed of the gauge noise", "1", 0, 2**31 - 1, read_only=True
    ),
    # source: modbus
    **MODBUS_PARAMETERS,
    "modbus.addresses": node_parameter(
        [0], "first register of each gauge channel (0-based)", "1", read_only=True
    ),
    "modbus.scales": node_parameter(
        [0.001], "per channel, modbus.unit per raw count", "modbus.unit", read_only=True
    ),
    "modbus.unit": node_parameter(
        "mV/V", "unit of the scaled readings", choices=UNITS, read_only=True
    ),
    # source: tdms
    "tdms.path": node_parameter("", "TDMS file to replay", read_only=True),
    "tdms.group": node_parameter("bridge", "group holding the channels", read_only=True),
    "tdms.channels": node_parameter(
        [""], "channels in gauge order (['']: all of the group)", read_only=True
    ),
    "tdms.unit": node_parameter("mV/V", "unit of the scaled values", choices=UNITS, read_only=True),
    "tdms.scale": node_parameter(1.0, "tdms.unit per stored value", "tdms.unit", read_only=True),
    "tdms.realtime": node_parameter(
        True,
        "replay at the recorded pace (false: 0.5 s of recording per read, as fast as possible)",
        read_only=True,
    ),
}


E = TypeVar("E", bound=enum.Enum)


def _floats(values: Mapping[str, Any], name: str) -> tuple[float, ...]:
    return tuple(float(x) for x in values[name])


def _choice(kind: type[E], values: Mapping[str, Any], name: str) -> E:
    """The member of ``kind`` parameter ``name`` names; SourceConfigError if none does."""
    try:
        return kind(values[name])
    except ValueError:
        choices = ", ".join(str(member.value) for member in kind)
        raise SourceConfigError(f"{name} must be one of {choices}, got {values[name]!r}") from None


def chain_settings_from(values: Mapping[str, Any], sample_rate_hz: float) -> ChainSettings:
    """The signal chain's settings; raises ChainSettingsError with the reason."""
    return ChainSettings(
        bridge=QuarterBridge(
            gauge_factor=float(values["gauge_factor"]),
            gauge_resistance=float(values["gauge_resistance"]),
            lead_resistance=float(values["lead_resistance"]),
        ),
        low_pass=LowPassDesign(
            cutoff_hz=float(values["cutoff_frequency"]),
            order=int(values["filter_order"]),
            sample_rate_hz=sample_rate_hz,
        ),
        publish_rate_hz=float(values["publish_rate"]),
        full_scale_ratio=float(values["full_scale"]),
        gap_timeout_s=float(values["gap_timeout"]),
    )


def calibration_from(values: Mapping[str, Any]) -> ForceCalibration:
    """Gains and zero offsets, one per gauge; raises ChainSettingsError with the reason."""
    gauges = len(values["gauges"])
    gains, offsets = _floats(values, "force_gains"), _floats(values, "strain_offsets")
    if len(gains) != gauges or len(offsets) != gauges:
        raise ChainSettingsError(
            f"force_gains ({len(gains)}) and strain_offsets ({len(offsets)}) need one entry "
            f"per gauge ({gauges})"
        )
    return ForceCalibration(gains=gains, offsets=offsets)


def gauge_limits_from(values: Mapping[str, Any]) -> GaugeLimits:
    """Thresholds of the gauge diagnostics."""
    return GaugeLimits(
        stale_timeout=float(values["stale_timeout"]),
        max_dropped_fraction=float(values["max_dropped_fraction"]),
    )


def modbus_settings_from(values: Mapping[str, Any]) -> ModbusSettings:
    """The Modbus source's settings; raises SourceConfigError with the reason."""
    return ModbusSettings(
        connection=modbus_connection_from(values),
        registers=RegisterMap(
            register_type=_choice(RegisterType, values, "modbus.register_type"),
            addresses=tuple(int(a) for a in values["modbus.addresses"]),
            data_type=_choice(RegisterDataType, values, "modbus.data_type"),
            scales=_floats(values, "modbus.scales"),
        ),
        unit=_choice(ReadingUnit, values, "modbus.unit"),
        poll_rate_hz=float(values["sample_rate"]),
        excitation=float(values["excitation"]),
    )


def tdms_settings_from(values: Mapping[str, Any]) -> TdmsReplaySettings:
    """The TDMS replay's settings; raises SourceConfigError with the reason."""
    return TdmsReplaySettings(
        path=Path(str(values["tdms.path"])),
        group=str(values["tdms.group"]),
        channels=tuple(str(c) for c in values["tdms.channels"] if c),
        unit=_choice(ReadingUnit, values, "tdms.unit"),
        scale=float(values["tdms.scale"]),
        excitation=float(values["excitation"]),
        realtime=bool(values["tdms.realtime"]),
        sample_rate_hz=float(values["sample_rate"]),
    )
