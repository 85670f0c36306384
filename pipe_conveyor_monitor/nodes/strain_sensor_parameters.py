"""The strain_sensor node's settings, each declared once, and the pure settings of the
signal chain and the sources they make.

Every value is SI (REP 103); bridge readings are ratios Vout / Vex (V/V). Names with a dot
belong to one source and are read only when that source is selected.
"""

from __future__ import annotations

import dataclasses
import enum
from pathlib import Path

from pipe_conveyor_monitor.acquisition.errors import ChainSettingsError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge
from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.signal_chain import ChainSettings
from pipe_conveyor_monitor.acquisition.sources.modbus_poller import RegisterMap
from pipe_conveyor_monitor.acquisition.sources.modbus_tcp import ModbusSettings
from pipe_conveyor_monitor.acquisition.sources.simulated_rig import PLANT_BIAS
from pipe_conveyor_monitor.acquisition.sources.tdms_replay import TdmsReplaySettings
from pipe_conveyor_monitor.core.feed import BELT_SPEED_RANGE
from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.detection.gauge_health import GaugeLimits
from pipe_conveyor_monitor.nodes.diagnostics import DiagnosticsSettings
from pipe_conveyor_monitor.nodes.modbus_parameters import ModbusClientParameters
from pipe_conveyor_monitor.nodes.ros_parameters import NodeParameter, node_parameters

__all__ = [
    "STRAIN_SENSOR_PARAMETERS",
    "ModbusSourceParameters",
    "SimulatedSourceParameters",
    "SourceKind",
    "StrainSensorSettings",
    "TdmsSourceParameters",
]


class SourceKind(enum.Enum):
    """Where bridge samples come from."""

    SIMULATED = "simulated"
    MODBUS = "modbus"
    TDMS = "tdms"


@dataclasses.dataclass(frozen=True, kw_only=True)
class SimulatedSourceParameters:
    """The simulated rig: its gauge events, the plant it stands for, its noise."""

    scenario: str = setting("", "scenario file of gauge events (empty: none)", read_only=True)
    plant_bias: float = setting(
        PLANT_BIAS, "true force over the model's prediction", "1", 0.1, 10.0, read_only=True
    )
    zero_offset: float = setting(
        3e-05,
        "true strain of each simulated gauge on an empty belt",
        "1",
        -0.01,
        0.01,
        read_only=True,
    )
    belt_speed: float = setting(
        2.0, "belt speed until belt/speed arrives", "m/s", *BELT_SPEED_RANGE, read_only=True
    )
    seed: int = setting(0, "seed of the gauge noise", "1", 0, 2**31 - 1, read_only=True)
    forming_forces: tuple[float, ...] = setting(
        (),
        "the gauges as a station's rollers, in order around the ring and evenly spaced: "
        "each one's forming force (the belt pressing it closed, what tare sees); empty: "
        "each gauge carries the model's force",
        "N",
        0.0,
        1.0e6,
        read_only=True,
        min_items=0,
    )
    overlap_gain: float = setting(
        0.2,
        "a station's overlap: the share of the material's force it adds on its roller",
        "1",
        0.0,
        10.0,
        read_only=True,
    )
    overlap_angle: float = setting(
        0.0,
        "a station's overlap: its angle about the pipe axis when the belt runs right "
        "(the first roller at 0)",
        "rad",
        0.0,
        6.283185307179586,
        read_only=True,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class ModbusSourceParameters:
    """A Modbus TCP transmitter: the client, and where each channel's reading is."""

    client: ModbusClientParameters = group(ModbusClientParameters)
    addresses: tuple[int, ...] = setting(
        (0,), "first register of each gauge channel (0-based)", "1", read_only=True
    )
    scales: tuple[float, ...] = setting(
        (0.001,), "per channel, modbus.unit per raw count", "modbus.unit", read_only=True
    )
    unit: ReadingUnit = setting(
        ReadingUnit.MILLIVOLT_PER_VOLT, "unit of the scaled readings", read_only=True
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class TdmsSourceParameters:
    """A TDMS recording replayed: the file, its channels and their scaling, the pace."""

    path: str = setting("", "TDMS file to replay", read_only=True)
    group: str = setting("bridge", "group holding the channels", read_only=True)
    channels: tuple[str, ...] = setting(
        (), "channels in gauge order (['']: all of the group)", read_only=True, min_items=1
    )
    unit: ReadingUnit = setting(
        ReadingUnit.MILLIVOLT_PER_VOLT, "unit of the scaled values", read_only=True
    )
    scale: float = setting(1.0, "tdms.unit per stored value", "tdms.unit", read_only=True)
    realtime: bool = setting(
        True,
        "replay at the recorded pace (false: 0.5 s of recording per read, as fast as possible)",
        read_only=True,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class StrainSensorSettings:
    """Everything the strain_sensor node is set with."""

    source: SourceKind = setting(
        SourceKind.SIMULATED, "where bridge samples come from", read_only=True
    )
    gauges: tuple[str, ...] = setting(
        ("gauge_0",),
        "frame id of each gauge channel, in channel order",
        read_only=True,
        min_items=1,
        distinct=True,
    )
    force_gains: tuple[float, ...] = setting(
        (1.0e5,), "k, lateral force per unit strain of each gauge (plant calibration)", "N"
    )
    strain_offsets: tuple[float, ...] = setting(
        (0.0,), "strain_0, strain of each gauge with the belt running empty (~/tare)", "1"
    )
    bridge: QuarterBridge = group(QuarterBridge)
    excitation: float = setting(
        5.0, "Vex, bridge excitation (for readings in V)", "V", 0.1, 50.0, read_only=True
    )
    sample_rate: float = setting(
        1000.0,
        "rate of the samples (simulated rig, Modbus poll); TDMS files state theirs",
        "Hz",
        1.0,
        100000.0,
        read_only=True,
    )
    cutoff_frequency: float = setting(
        20.0, "low-pass cut-off (-3 dB), below half the sample rate", "Hz", 0.01, 50000.0
    )
    filter_order: int = setting(4, "order of the Butterworth low-pass", "1", 1, 12)
    publish_rate: float = setting(
        100.0,
        "rate of belt/strain and belt/lateral_force; divides the sample rate",
        "Hz",
        0.1,
        10000.0,
    )
    full_scale: float = setting(
        0.002, "abs(Vout / Vex) at the converter's full scale (saturation)", "V/V", 1e-06, 1.0
    )
    gap_timeout: float = setting(
        0.1, "gap in the sample stamps that restarts the filter", "s", 0.0001, 60.0
    )
    read_period: float = setting(
        0.01, "period of taking samples from the source", "s", 0.001, 1.0, read_only=True
    )
    tare_window: float = setting(
        2.0, "length of the unloaded signal ~/tare averages", "s", 0.1, 600.0
    )
    tare_max_deviation: float = setting(
        5e-06, "largest standard deviation of strain ~/tare accepts as steady", "1", 0.0, 1.0
    )
    state_directory: str = setting(
        "state",
        "directory of the kept tare (tare_<namespace>_<node>.yaml), loaded at start; "
        "empty: the tare is not kept",
        read_only=True,
    )
    gauge_limits: GaugeLimits = group(GaugeLimits)
    diagnostics: DiagnosticsSettings = group(DiagnosticsSettings)
    simulated: SimulatedSourceParameters = group(SimulatedSourceParameters, "simulated.")
    modbus: ModbusSourceParameters = group(ModbusSourceParameters, "modbus.")
    tdms: TdmsSourceParameters = group(TdmsSourceParameters, "tdms.")

    def chain_settings(self, sample_rate_hz: float) -> ChainSettings:
        """The signal chain's settings at the source's ``sample_rate_hz`` (Hz).

        Raises:
            ChainSettingsError: the chain cannot run with them (the reason).
        """
        return ChainSettings(
            bridge=self.bridge,
            low_pass=LowPassDesign(
                cutoff_hz=self.cutoff_frequency,
                order=self.filter_order,
                sample_rate_hz=sample_rate_hz,
            ),
            publish_rate_hz=self.publish_rate,
            full_scale_ratio=self.full_scale,
            gap_timeout_s=self.gap_timeout,
        )

    def calibration(self) -> ForceCalibration:
        """Gains and zero offsets, one per gauge.

        Raises:
            ChainSettingsError: not one of each per gauge.
        """
        gauges = len(self.gauges)
        gains, offsets = self.force_gains, self.strain_offsets
        if len(gains) != gauges or len(offsets) != gauges:
            raise ChainSettingsError(
                f"force_gains ({len(gains)}) and strain_offsets ({len(offsets)}) need one entry "
                f"per gauge ({gauges})"
            )
        return ForceCalibration(gains=gains, offsets=offsets)

    def modbus_settings(self) -> ModbusSettings:
        """The Modbus source's settings.

        Raises:
            SourceConfigError: its register map cannot be read (the reason).
        """
        modbus = self.modbus
        return ModbusSettings(
            connection=modbus.client.connection,
            registers=RegisterMap(
                register_type=modbus.client.register_type,
                addresses=modbus.addresses,
                data_type=modbus.client.data_type,
                scales=modbus.scales,
            ),
            unit=modbus.unit,
            poll_rate_hz=self.sample_rate,
            excitation=self.excitation,
        )

    def tdms_settings(self) -> TdmsReplaySettings:
        """The TDMS replay's settings."""
        tdms = self.tdms
        return TdmsReplaySettings(
            path=Path(tdms.path),
            group=tdms.group,
            channels=tdms.channels,
            unit=tdms.unit,
            scale=tdms.scale,
            excitation=self.excitation,
            realtime=tdms.realtime,
            sample_rate_hz=self.sample_rate,
        )


STRAIN_SENSOR_PARAMETERS: dict[str, NodeParameter] = node_parameters(StrainSensorSettings())
