"""A simulated gauge station on a running pipe conveyor, so the node runs with nothing attached.

The true lateral force at each gauge is the calibrated physics model at the current feed,
times a plant bias (the real plant sits off the model, as the study's rig sat 6-13 % below
its DEM runs), with the idler-passing ripple at f = v / idler spacing (2 Hz on the study rig):

    F(t) = bias F_model(d, m_dot, v) (1 + r sin(2 pi f t)) x surge(t) + lump(t)   (N)

The gauges turn force into strain with their true calibration (strain = F / k + strain_0), the
quarter bridge turns strain into Vout / Vex, and the bridge output picks up 50 Hz mains and
white noise; the converter clips at its full scale. Scenario events add lumps, surges,
dropouts (no rows at all), NaN bursts and saturated channels. With no feed yet the belt
runs empty (F = 0).

With a ``ring`` the gauges are a station's rollers (physics/idler_ring.py): each carries
its forming force, the material's share (the force above, ripple included) and the
overlap's, and scenario events turn the overlap, misset a roller or fill eccentrically; any
gauge's zero may drift.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.quarter_bridge import QuarterBridge
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.sources.scenario import EventKind, Scenario
from pipe_conveyor_monitor.acquisition.sources.source import SourceStatus
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.physics.idler_ring import IdlerRing, ring_forces
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

__all__ = ["RigSettings", "SimulatedRig"]

FloatArray = npt.NDArray[np.float64]
MAX_CATCH_UP_S = 1.0
"""Longest stretch generated in one read; after a longer stall the rig skips ahead (a gap),
as a DAQ buffer would overrun."""


PLANT_BIAS = 1.08
"""The simulated plant's true force over the model's prediction (1): a plant the study rig's
calibration misjudges by 8 %, which a plant calibration would find."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class RigSettings:
    """The rig's gauges, their true calibration and the disturbances on the bridge output."""

    sample_rate_hz: float = 1000.0
    bridge: QuarterBridge = dataclasses.field(default_factory=QuarterBridge)
    calibration: ForceCalibration = dataclasses.field(
        default_factory=lambda: ForceCalibration.uniform(1, 1.0e5)
    )
    """True gain (N per unit strain) and zero strain of each gauge."""
    plant_bias: float = PLANT_BIAS
    """True force over the calibrated model's prediction (1)."""
    idler_spacing: float = 1.0
    """m; the ripple frequency is belt speed / idler spacing."""
    ripple_fraction: float = 0.1
    """Amplitude of the idler-passing ripple relative to the force (1)."""
    mains_amplitude: float = 5.0e-6
    """Amplitude of 50 Hz pickup on Vout / Vex (V/V)."""
    mains_frequency_hz: float = 50.0
    noise_ratio: float = 1.0e-6
    """Standard deviation of white noise on Vout / Vex (V/V)."""
    full_scale_ratio: float = 2.0e-3
    """|Vout / Vex| at which the converter clips (V/V)."""
    seed: int = 0
    ring: IdlerRing | None = None
    """The station the gauges are the rollers of (None: each gauge carries the force)."""

    @property
    def channels(self) -> int:
        """Number of gauges."""
        return len(self.calibration.gains)


@dataclasses.dataclass(frozen=True)
class _Feed:
    particle_size: float
    mass_flow: float
    belt_speed: float


class SimulatedRig:
    """The rig as a :class:`~.source.BridgeSource`; its clock starts at the first read."""

    def __init__(
        self, settings: RigSettings, model: LateralForceModel, scenario: Scenario | None = None
    ) -> None:
        self.settings = settings
        self._model = model
        self._scenario = scenario or Scenario(duration=float("inf"))
        if settings.ring is not None and settings.ring.rollers != settings.channels:
            raise SourceConfigError(
                f"the station has {settings.ring.rollers} rollers (forming forces), but the rig "
                f"{settings.channels} gauges"
            )
        for event in self._scenario.events:
            if (event.columns(settings.channels) >= settings.channels).any():
                raise SourceConfigError(
                    f"scenario event {event.kind.value} at {event.start:g} s names gauges "
                    f"{event.gauges}, but the rig has {settings.channels}"
                )
            if event.kind.needs_station and settings.ring is None:
                raise SourceConfigError(
                    f"scenario event {event.kind.value} at {event.start:g} s acts on a "
                    "station: give the rig its rollers' forming forces"
                )
        self._rng = np.random.default_rng(settings.seed)
        self._feed: _Feed | None = None
        self._start_ns: int | None = None
        self._next_index = 0

    @property
    def channels(self) -> int:
        """Number of gauges."""
        return self.settings.channels

    @property
    def sample_rate_hz(self) -> float:
        """Rows per second."""
        return self.settings.sample_rate_hz

    def set_feed(self, particle_size: float, mass_flow: float, belt_speed: float) -> None:
        """The feed on the belt from now on: size (m), mass flow (kg/s), belt speed (m/s)."""
        self._feed = _Feed(particle_size, mass_flow, belt_speed)

    def true_force(self) -> float:
        """The force (N) the current feed puts on a gauge, before ripple and events."""
        if self._feed is None:
            return 0.0
        feed = self._feed
        predicted = self._model.predict(feed.particle_size, feed.mass_flow, feed.belt_speed)
        return self.settings.plant_bias * float(predicted)

    def read(self, now_ns: int) -> SampleBlock:
        """The rows due between the previous read and ``now_ns``."""
        if self._start_ns is None:
            self._start_ns = now_ns
        rate = self.settings.sample_rate_hz
        # rows 0 .. floor(elapsed x rate) are due: row 0 is taken at the start itself
        due = int((now_ns - self._start_ns) * rate // NS_PER_S) + 1
        self._next_index = max(self._next_index, due - int(MAX_CATCH_UP_S * rate))
        indices = np.arange(self._next_index, due, dtype=np.int64)
        self._next_index = max(self._next_index, due)
        times_s = indices / rate
        ratio = self._bridge_output(times_s)
        keep = np.ones(indices.shape[0], dtype=bool)
        for event in self._scenario.of_kind(EventKind.DROPOUT):
            keep &= ~event.active(times_s)
        times_ns = self._start_ns + np.round(indices * (NS_PER_S / rate)).astype(np.int64)
        return SampleBlock(times_ns[keep], ratio[keep])

    def status(self) -> SourceStatus:
        """Always up."""
        return SourceStatus(up=True, message="simulated rig")

    def close(self) -> None:
        """Nothing to release."""

    def _bridge_output(self, times_s: FloatArray) -> FloatArray:
        settings = self.settings
        channels = settings.channels
        speed = 0.0 if self._feed is None else self._feed.belt_speed
        ripple = settings.ripple_fraction * np.sin(
            2.0 * np.pi * speed / settings.idler_spacing * times_s
        )
        material = self.true_force() * (1.0 + ripple)
        if settings.ring is None:
            force = np.repeat(material[:, np.newaxis], channels, axis=1)
        else:
            force = self._station_forces(settings.ring, material, times_s)
        for event in self._scenario.of_kind(EventKind.SURGE):
            force[event.cells(times_s, channels)] *= event.magnitude
        for event in self._scenario.of_kind(EventKind.LUMP):
            force[event.cells(times_s, channels)] += event.magnitude
        strain = settings.calibration.strain(force)
        for event in self._scenario.of_kind(EventKind.ZERO_DRIFT):
            strain[:, event.columns(channels)] += (event.magnitude * event.elapsed(times_s))[
                :, np.newaxis
            ]
        ratio = settings.bridge.ratio(strain)
        ratio += (
            settings.mains_amplitude
            * np.sin(2.0 * np.pi * settings.mains_frequency_hz * times_s)[:, np.newaxis]
        )
        ratio += self._rng.normal(0.0, settings.noise_ratio, size=ratio.shape)
        np.clip(ratio, -settings.full_scale_ratio, settings.full_scale_ratio, out=ratio)
        for event in self._scenario.of_kind(EventKind.SATURATION):
            cells = event.cells(times_s, channels)
            ratio[cells] = np.copysign(settings.full_scale_ratio, ratio[cells])
        for event in self._scenario.of_kind(EventKind.NAN_BURST):
            ratio[event.cells(times_s, channels)] = np.nan
        return ratio

    def _station_forces(
        self, ring: IdlerRing, material: FloatArray, times_s: FloatArray
    ) -> FloatArray:
        """Each roller's force (N) at ``times_s`` with the station's events."""
        overlap = np.full_like(times_s, ring.overlap_angle)
        for event in self._scenario.of_kind(EventKind.OVERLAP_ROTATION):
            overlap += event.magnitude * event.elapsed(times_s)
        eccentricity = np.zeros_like(times_s)
        angle = 0.0
        for event in self._scenario.of_kind(EventKind.ECCENTRIC_FILL):
            eccentricity[event.active(times_s)] += event.magnitude
            angle = event.angle
        misset = np.zeros((times_s.shape[0], ring.rollers))
        for event in self._scenario.of_kind(EventKind.MISSET_ROLLER):
            active = event.active(times_s)
            for roller in event.columns(ring.rollers):
                misset[active, roller] += event.magnitude
                opposite = ring.opposite(int(roller))
                if opposite is not None:
                    misset[active, opposite] -= event.magnitude
        return ring_forces(
            ring,
            material,
            overlap,
            eccentricity=eccentricity,
            eccentric_angle=angle,
            misset=misset,
        )
