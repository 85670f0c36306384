"""Opening the bridge source the strain_sensor node's parameters select."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge
from pipe_conveyor_monitor.acquisition.sources.modbus_tcp import ModbusTcpSource
from pipe_conveyor_monitor.acquisition.sources.scenario import load_scenario
from pipe_conveyor_monitor.acquisition.sources.simulated_rig import RigSettings, SimulatedRig
from pipe_conveyor_monitor.acquisition.sources.source import BridgeSource
from pipe_conveyor_monitor.acquisition.sources.tdms_replay import TdmsReplay
from pipe_conveyor_monitor.detection.feed_health import FeedBounds
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import (
    calibration_from,
    modbus_settings_from,
    tdms_settings_from,
)
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

__all__ = ["open_source", "simulated_feed_bounds", "simulated_rig_from"]


def open_source(values: Mapping[str, Any], clock_ns: Callable[[], int]) -> BridgeSource:
    """The source named by ``values["source"]``, built from its parameters.

    Raises:
        SourceConfigError: the source cannot start from these parameters (the reason).
        ChainSettingsError: the bridge or calibration parameters are out of their domain.
    """
    kind = values["source"]
    if kind == "simulated":
        return simulated_rig_from(values)
    if kind == "modbus":
        source: BridgeSource = ModbusTcpSource(modbus_settings_from(values), clock_ns)
    elif kind == "tdms":
        source = TdmsReplay(tdms_settings_from(values))
    else:
        raise SourceConfigError(f"unknown source {kind!r}")
    if source.channels != len(values["gauges"]):
        source.close()
        raise SourceConfigError(
            f"the {kind} source has {source.channels} channels but {len(values['gauges'])} "
            "gauges are configured"
        )
    return source


def simulated_feed_bounds() -> FeedBounds:
    """The feed the simulated rig (the study rig's tube and coal) takes as plausible."""
    study = ModelParameters()
    return FeedBounds.of_tube(inner_diameter=study.inner_diameter, bulk_density=study.bulk_density)


def simulated_rig_from(values: Mapping[str, Any]) -> SimulatedRig:
    """The simulated rig: the study rig's calibrated model, the plant's gains as the gauges'
    true sensitivity, and every gauge zeroed at ``simulated.zero_offset``.
    """
    plant = calibration_from(values)
    gauges = len(plant.gains)
    scenario = load_scenario(values["simulated.scenario"]) if values["simulated.scenario"] else None
    settings = RigSettings(
        sample_rate_hz=float(values["sample_rate"]),
        bridge=QuarterBridge(
            gauge_factor=float(values["gauge_factor"]),
            gauge_resistance=float(values["gauge_resistance"]),
            lead_resistance=float(values["lead_resistance"]),
        ),
        calibration=ForceCalibration(
            gains=plant.gains, offsets=(float(values["simulated.zero_offset"]),) * gauges
        ),
        plant_bias=float(values["simulated.plant_bias"]),
        full_scale_ratio=float(values["full_scale"]),
        seed=int(values["simulated.seed"]),
    )
    return SimulatedRig(settings, LateralForceModel(ModelParameters()), scenario)
