"""What-if: the overload detection run again, offline, on a recording's streams, with its
recorded settings or others, beside the incidents the supervisor raised.

The streams go in as the supervisor took them: forces with their stamps and receipt times,
predictions, fill ratio and particle size at their receipt, the gauges' saturation reports;
the detector ticks every ``diagnostic_period`` of recorded time, as the supervisor's timer
did. Start and end of arrival-based rules (feed, staleness) can differ from the recorded
ones by the time between receipt by DDS (the recording's log time) and by the supervisor.
A station's pattern is read when the supervisor read it (the stamps of the recording's
station/net_force messages), or every ``station.period`` of recorded time in a recording
without them, from the forces detection took that had been received by then, and judged
with its band at the fill ratio and belt speed heard within ``stale_timeout``.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Iterable, Mapping

from pipe_conveyor_monitor.detection.input_screen import ScreenLimits
from pipe_conveyor_monitor.detection.overload import DetectionLimits, Incident, OverloadDetector
from pipe_conveyor_monitor.detection.roller_band import FeedPoint
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor, StationSettings
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.streams import Sample, Signal

__all__ = ["DETECTION_SETTINGS", "detection_settings", "redetect"]

DETECTION_SETTINGS = (
    *(f.name for f in dataclasses.fields(DetectionLimits)),
    "stamp_tolerance",
    "diagnostic_period",
)
"""The supervisor parameters detection depends on (``--set`` takes these)."""


def detection_settings(
    recorded: Mapping[str, str], overrides: Mapping[str, str]
) -> dict[str, float]:
    """The detection settings: the recorded supervisor parameters, then ``overrides``.

    Raises:
        ReviewError: an override that is not a detection setting or not a number.
    """
    defaults = DetectionLimits()
    values: dict[str, float] = {
        f.name: getattr(defaults, f.name) for f in dataclasses.fields(defaults)
    }
    values |= {"stamp_tolerance": ScreenLimits().stamp_tolerance, "diagnostic_period": 1.0}
    for source, entries in (("recorded", recorded), ("--set", overrides)):
        for name, text in entries.items():
            if name not in DETECTION_SETTINGS:
                if source == "--set":
                    known = ", ".join(DETECTION_SETTINGS)
                    raise ReviewError(f"--set {name}: not a detection setting; one of {known}")
                continue
            try:
                values[name] = float(text)
            except ValueError:
                raise ReviewError(f"{source} {name}={text!r}: not a number") from None
    return values


def redetect(
    samples: Iterable[Sample],
    settings: Mapping[str, float],
    gauges: tuple[str, ...],
    *,
    supervisor: str = "/supervisor",
    fixed: frozenset[str] = frozenset(),
    station: StationSettings | None = None,
) -> list[Incident]:
    """The incidents detection raises on ``samples`` with ``settings`` (every incident,
    closed or still open at the end), each change of a detection setting of ``supervisor``
    in the samples taking effect at its time, as it did live, unless it is ``fixed`` (a
    ``--set``); with ``station``, its pattern's rules too.
    """
    settings = dict(settings)
    limits = _limits(settings)
    detector: OverloadDetector | None = None
    period = settings["diagnostic_period"]
    next_tick = 0.0
    ring = None if station is None else _Ring(station)
    for sample in samples:
        if sample.signal is Signal.SETTING:
            if _takes(sample, supervisor, fixed, settings):
                limits = _limits(settings)
                if detector is not None:
                    detector.limits = limits
                    detector.screen.limits = ScreenLimits(
                        gauges=gauges, stamp_tolerance=settings["stamp_tolerance"]
                    )
            continue
        if sample.signal is Signal.EVENT:
            continue
        if detector is None:
            detector = OverloadDetector(
                limits,
                sample.received_s,
                ScreenLimits(gauges=gauges, stamp_tolerance=settings["stamp_tolerance"]),
                tick_period=period,
            )
            next_tick = sample.received_s + period
            if ring is not None:
                ring.next_s = sample.received_s + ring.monitor.settings.period
        while sample.received_s >= next_tick:
            detector.tick(next_tick)
            next_tick += period
        if ring is not None:
            ring.judge_until(detector, sample, settings["stale_timeout"])
        used = _feed(detector, sample)
        if ring is not None and used:
            ring.take(sample)
    return [] if detector is None else list(detector.incidents)


class _Ring:
    """A station read as the supervisor reads it: its rollers' forces detection took, the
    feed it heard (value, receipt s), and when its next pattern is due (s).
    """

    def __init__(self, station: StationSettings) -> None:
        geometry = station.geometry()
        assert geometry is not None
        self.monitor = StationMonitor(station, geometry)
        self.feed: dict[Signal, tuple[float, float]] = {}
        self.next_s = 0.0
        self.published = False
        """Whether the recording holds the station's published patterns: then their
        stamps are when the supervisor read them, and no grid is kept."""
        self._forces: collections.deque[Sample] = collections.deque()
        """Forces detection took, not yet in the monitor (received after the pattern due)."""

    def take(self, sample: Sample) -> None:
        if sample.signal is Signal.MEASURED:
            self._forces.append(sample)
        elif sample.signal in (Signal.FILL_RATIO, Signal.BELT_SPEED):
            self.feed[sample.signal] = (sample.value, sample.received_s)

    def judge_until(self, detector: OverloadDetector, sample: Sample, stale_timeout: float) -> None:
        """Every pattern due by ``sample`` (a published pattern, or the grid's), judged."""
        if sample.signal is Signal.STATION_PATTERN and sample.gauge == self.monitor.geometry.name:
            self.published = True
            self._judge(detector, sample.time_s, stale_timeout)
            return
        period = self.monitor.settings.period
        while not self.published and sample.received_s >= self.next_s:
            self._judge(detector, self.next_s, stale_timeout)
            self.next_s += period

    def _judge(self, detector: OverloadDetector, at: float, stale_timeout: float) -> None:
        forces = self._forces
        while forces and forces[0].received_s <= at:
            force = forces.popleft()
            self.monitor.take(force.gauge, force.value, force.time_s)
        fresh = {k: v for k, (v, t) in self.feed.items() if at - t <= stale_timeout}
        feed = (
            FeedPoint(fresh[Signal.FILL_RATIO], fresh.get(Signal.BELT_SPEED))
            if Signal.FILL_RATIO in fresh
            else None
        )
        self.monitor.judge(detector, at, feed)


def _limits(settings: Mapping[str, float]) -> DetectionLimits:
    return DetectionLimits(
        **{f.name: settings[f.name] for f in dataclasses.fields(DetectionLimits)}
    )


def _takes(
    sample: Sample, supervisor: str, fixed: frozenset[str], settings: dict[str, float]
) -> bool:
    """Whether the setting ``sample`` changes a detection setting of ``supervisor`` (then
    in ``settings``).
    """
    name = sample.rule
    if sample.gauge != supervisor or name not in DETECTION_SETTINGS or name in fixed:
        return False
    try:
        settings[name] = float(sample.text)
    except ValueError:
        return False
    return True


def _feed(detector: OverloadDetector, sample: Sample) -> bool:
    """Hand one sample to ``detector`` as the supervisor hands the message it came in;
    whether it was used (a belt speed is: the supervisor takes any finite one above 0).
    """
    match sample.signal:
        case Signal.MEASURED:
            return detector.measure(
                sample.gauge, sample.value, sample.time_s, sample.received_s
            ).used
        case Signal.PREDICTED:
            return detector.predict(sample.value, sample.received_s).used
        case Signal.FILL_RATIO:
            return detector.fill_ratio(sample.value, sample.received_s).used
        case Signal.PARTICLE_SIZE:
            return detector.particle_size(sample.value, sample.received_s).used
        case Signal.SATURATION:
            detector.mark_saturated(sample.gauge, bool(sample.value))
        case Signal.BELT_SPEED:
            return math.isfinite(sample.value) and sample.value > 0.0
        case _:
            pass
    return False
