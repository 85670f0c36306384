"""Calibration points from a recording: the windows in which the feed held steady, with the
mean measured force in each.

A window is a stretch in which particle size, mass flow and belt speed each stay within
``tolerance`` (relative) of their value at its start, for at least ``steady_for`` s, while
no incident is open. The first ``settle`` s of it are left out (the filter and the material
settling after the change), and its mean measured force per gauge, over the measurements
stamped in the rest, is one :class:`CalibrationPoint`.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Iterable

from pipe_conveyor_monitor.physics.calibration import CalibrationPoint
from pipe_conveyor_monitor.review.streams import Sample, Signal

__all__ = ["SteadyWindow", "WindowSettings", "steady_windows"]


@dataclasses.dataclass(frozen=True)
class WindowSettings:
    """What makes a steady window: duration (s), settling time left out (s), and how far
    the feed may drift within it (relative).
    """

    steady_for: float = 3.0
    settle: float = 1.0
    tolerance: float = 0.02
    end_margin: float = 0.2
    """Measurements stamped this close to the window's end may have seen the next feed."""
    ripple_period: float = 0.0
    """s: the idler-passing period (idler spacing / belt speed); when above 0, each window
    is averaged over a whole number of periods, so that the ripple cancels."""
    min_samples: int = 10


@dataclasses.dataclass(frozen=True)
class SteadyWindow:
    """One steady window: from, to (s), the gauge, the feed, the mean force, how many
    measurements it averages and their standard deviation (N; what one measurement
    scatters by at a steady feed).
    """

    start_s: float
    end_s: float
    gauge: str
    point: CalibrationPoint
    samples: int
    scatter_n: float


FEED_SIGNALS = (Signal.PARTICLE_SIZE, Signal.MASS_FLOW, Signal.BELT_SPEED)


@dataclasses.dataclass
class _Window:
    """A window being gathered: its start (s), the feed it holds, the measurements
    (stamp, s; force, N) per gauge.
    """

    start_s: float
    feed: dict[Signal, float]
    forces: dict[str, list[tuple[float, float]]] = dataclasses.field(default_factory=dict)

    def holds(self, signal: Signal, value: float, tolerance: float) -> bool:
        held = self.feed.get(signal)
        return held is None or abs(value - held) <= tolerance * abs(held)

    def points(self, end_s: float, settings: WindowSettings) -> list[SteadyWindow]:
        """One point per gauge with enough measurements, if the window lasted long enough."""
        if end_s - self.start_s < settings.steady_for:
            return []
        first, last = self.start_s + settings.settle, end_s - settings.end_margin
        if settings.ripple_period > 0:
            periods = math.floor((last - first) / settings.ripple_period)
            last = first + periods * settings.ripple_period
        found = []
        for gauge, measured in sorted(self.forces.items()):
            kept = [force for stamp, force in measured if first <= stamp < last]
            if len(kept) < settings.min_samples:
                continue
            point = CalibrationPoint(
                particle_size=self.feed[Signal.PARTICLE_SIZE],
                mass_flow=self.feed[Signal.MASS_FLOW],
                lateral_force=statistics.fmean(kept),
                belt_speed=self.feed.get(Signal.BELT_SPEED),
            )
            found.append(
                SteadyWindow(self.start_s, end_s, gauge, point, len(kept), statistics.stdev(kept))
            )
        return found


def steady_windows(
    samples: Iterable[Sample], settings: WindowSettings = WindowSettings()
) -> list[SteadyWindow]:
    """The steady windows of ``samples`` (in log-time order), one per gauge each."""
    found: list[SteadyWindow] = []
    feed: dict[Signal, float] = {}
    open_incidents: set[tuple[str, str]] = set()
    window: _Window | None = None
    now = 0.0
    for sample in samples:
        now = sample.received_s
        if sample.signal is Signal.EVENT:
            key = (sample.rule, sample.gauge)
            if sample.state == "opened":
                open_incidents.add(key)
            else:
                open_incidents.discard(key)
            if window is not None and open_incidents:
                found.extend(window.points(now, settings))
                window = None
        elif sample.signal in FEED_SIGNALS and math.isfinite(sample.value):
            feed[sample.signal] = sample.value
            if window is not None and not window.holds(
                sample.signal, sample.value, settings.tolerance
            ):
                found.extend(window.points(now, settings))
                window = None
            if window is not None:
                window.feed.setdefault(sample.signal, sample.value)
        elif (
            sample.signal is Signal.MEASURED and window is not None and math.isfinite(sample.value)
        ):
            window.forces.setdefault(sample.gauge, []).append((sample.time_s, sample.value))
        if (
            window is None
            and not open_incidents
            and Signal.PARTICLE_SIZE in feed
            and Signal.MASS_FLOW in feed
        ):
            window = _Window(now, dict(feed))
    if window is not None:
        found.extend(window.points(now, settings))
    return found
