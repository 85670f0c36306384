"""Opening the bridge source the strain_sensor node's settings select."""

from __future__ import annotations

from collections.abc import Callable

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.sources.modbus_tcp import ModbusTcpSource
from pipe_conveyor_monitor.acquisition.sources.scenario import load_scenario
from pipe_conveyor_monitor.acquisition.sources.simulated_rig import RigSettings, SimulatedRig
from pipe_conveyor_monitor.acquisition.sources.source import BridgeSource
from pipe_conveyor_monitor.acquisition.sources.tdms_replay import TdmsReplay
from pipe_conveyor_monitor.detection.feed_health import FeedBounds
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import SourceKind, StrainSensorSettings
from pipe_conveyor_monitor.physics.idler_ring import IdlerRing
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

__all__ = ["open_source", "simulated_feed_bounds", "simulated_rig_from"]


def open_source(settings: StrainSensorSettings, clock_ns: Callable[[], int]) -> BridgeSource:
    """The source ``settings.source`` names, built from its settings.

    Raises:
        SourceConfigError: the source cannot start from these settings (the reason).
        ChainSettingsError: the bridge or calibration settings are out of their domain.
    """
    kind = settings.source
    if kind is SourceKind.SIMULATED:
        return simulated_rig_from(settings)
    if kind is SourceKind.MODBUS:
        source: BridgeSource = ModbusTcpSource(settings.modbus_settings(), clock_ns)
    else:
        source = TdmsReplay(settings.tdms_settings())
    if source.channels != len(settings.gauges):
        source.close()
        raise SourceConfigError(
            f"the {kind.value} source has {source.channels} channels but "
            f"{len(settings.gauges)} gauges are configured"
        )
    return source


def simulated_feed_bounds() -> FeedBounds:
    """The feed the simulated rig (the study rig's tube and coal) takes as plausible."""
    study = ModelParameters()
    return FeedBounds.of_tube(inner_diameter=study.inner_diameter, bulk_density=study.bulk_density)


def simulated_rig_from(settings: StrainSensorSettings) -> SimulatedRig:
    """The simulated rig: the study rig's calibrated model, the plant's gains as the gauges'
    true sensitivity, and every gauge zeroed at ``simulated.zero_offset``.
    """
    plant = settings.calibration()
    simulated = settings.simulated
    scenario = load_scenario(simulated.scenario) if simulated.scenario else None
    rig = RigSettings(
        sample_rate_hz=settings.sample_rate,
        bridge=settings.bridge,
        calibration=ForceCalibration(
            gains=plant.gains, offsets=(simulated.zero_offset,) * len(plant.gains)
        ),
        plant_bias=simulated.plant_bias,
        full_scale_ratio=settings.full_scale,
        seed=simulated.seed,
        ring=IdlerRing.evenly_spaced(
            simulated.forming_forces, simulated.overlap_gain, simulated.overlap_angle
        )
        if simulated.forming_forces
        else None,
    )
    return SimulatedRig(rig, LateralForceModel(ModelParameters()), scenario)
