"""What-if: the overload detection run again, offline, on a recording's streams, with its
recorded settings or others, beside the incidents the supervisor raised.

The streams go in as the supervisor took them: forces with their stamps and receipt times,
predictions, fill ratio and particle size at their receipt, the gauges' saturation reports;
the detector ticks every ``diagnostic_period`` of recorded time, as the supervisor's timer
did. Start and end of arrival-based rules (feed, staleness) can differ from the recorded
ones by the time between receipt by DDS (the recording's log time) and by the supervisor.
A station's patterns are the ones the supervisor published (its station/pattern statuses:
each roller's mean force over its window, as it had them), judged at their receipt with
the band at the fill ratio and belt speed heard within ``stale_timeout``. (The forces
alone cannot give the live patterns exactly: the recording's times are the forces'
receipts, and the supervisor took some a few milliseconds later, after a pattern; with a
10 % idler ripple, one force more or less in a window moves a roller's mean by 0.06 N.)
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Mapping

from pipe_conveyor_monitor.core.settings import NUMBER_OR_WORD, declared_settings, settings_from
from pipe_conveyor_monitor.detection.input_screen import ScreenLimits
from pipe_conveyor_monitor.detection.overload import DetectionLimits, Incident, OverloadDetector
from pipe_conveyor_monitor.detection.roller_band import FeedPoint
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor, StationSettings
from pipe_conveyor_monitor.detection.station_pattern import station_pattern
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.streams import Sample, Signal

__all__ = ["DETECTION_SETTINGS", "Setting", "detection_settings", "redetect"]

DETECTION_SETTINGS = (
    *(f.name for f in dataclasses.fields(DetectionLimits)),
    "stamp_tolerance",
    "diagnostic_period",
)
"""The supervisor parameters detection depends on (``--set`` takes these)."""


Setting = float | str
"""A detection setting's value: a number, or a word a setting takes (``auto``)."""


def detection_settings(
    recorded: Mapping[str, str], overrides: Mapping[str, str]
) -> dict[str, Setting]:
    """The detection settings: the recorded supervisor parameters, then ``overrides``.

    Raises:
        ReviewError: an override that is not a detection setting, or a value its setting
            cannot take.
    """
    defaults = DetectionLimits()
    values: dict[str, Setting] = {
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
                values[name] = _setting_value(name, text)
            except ValueError as error:
                raise ReviewError(f"{source} {name}={text!r}: {error}") from None
    return values


def _setting_value(name: str, text: str) -> Setting:
    """``text`` as the value of the detection setting ``name``: a number, or a word the
    setting takes.

    Raises:
        ValueError: neither, saying what it takes.
    """
    try:
        return float(text)
    except ValueError:
        words = WORDS.get(name, ())
        if text in words:
            return text
        raise ValueError(" or ".join(("not a number", *words))) from None


LIMIT_NAMES = frozenset(f.name for f in dataclasses.fields(DetectionLimits))
WORDS = {
    s.name: s.spec.choices for s in declared_settings(DetectionLimits()) if s.kind == NUMBER_OR_WORD
}
"""The words the settings that are a number or a word take, by name."""


def redetect(
    samples: Iterable[Sample],
    settings: Mapping[str, Setting],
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
    period = float(settings["diagnostic_period"])
    next_tick = 0.0
    ring = None if station is None else _Ring(station)
    for sample in samples:
        if sample.signal is Signal.SETTING:
            if _takes(sample, supervisor, fixed, settings):
                limits = _limits(settings)
                if detector is not None:
                    detector.limits = limits
                    detector.screen.limits = ScreenLimits(
                        gauges=gauges, stamp_tolerance=float(settings["stamp_tolerance"])
                    )
            continue
        if sample.signal is Signal.EVENT:
            continue
        if detector is None:
            detector = OverloadDetector(
                limits,
                sample.received_s,
                ScreenLimits(gauges=gauges, stamp_tolerance=float(settings["stamp_tolerance"])),
                tick_period=period,
            )
            next_tick = sample.received_s + period
        while sample.received_s >= next_tick:
            detector.tick(next_tick)
            next_tick += period
        used = _feed(detector, sample)
        if ring is not None and (used or sample.signal is Signal.STATION_PATTERN):
            ring.take(sample, detector, float(settings["stale_timeout"]))
    return [] if detector is None else list(detector.incidents)


class _Ring:
    """A station as the supervisor read it: its published patterns, and the feed it heard
    (value, receipt s).
    """

    def __init__(self, station: StationSettings) -> None:
        geometry = station.geometry()
        assert geometry is not None
        self.monitor = StationMonitor(station, geometry)
        self.feed: dict[Signal, tuple[float, float]] = {}

    def take(self, sample: Sample, detector: OverloadDetector, stale_timeout: float) -> None:
        """The feed the band is read at, and each published pattern, judged."""
        if sample.signal in (Signal.FILL_RATIO, Signal.BELT_SPEED):
            self.feed[sample.signal] = (sample.value, sample.received_s)
            return
        geometry = self.monitor.geometry
        if sample.signal is not Signal.STATION_PATTERN or sample.gauge != geometry.name:
            return
        forces = _published_forces(sample.text, geometry.gauges)
        pattern = None if forces is None else station_pattern(geometry, forces, [0.0] * len(forces))
        at = sample.received_s
        fresh = {k: v for k, (v, t) in self.feed.items() if at - t <= stale_timeout}
        feed = (
            FeedPoint(fresh[Signal.FILL_RATIO], fresh.get(Signal.BELT_SPEED))
            if Signal.FILL_RATIO in fresh
            else None
        )
        self.monitor.judge_pattern(detector, pattern, at, feed)


def _published_forces(text: str, gauges: tuple[str, ...]) -> list[float] | None:
    """Each roller's mean force over its baseline in a published pattern (N; None: none,
    a roller unheard, or values that are no forces).
    """
    try:
        values = json.loads(text)
        forces = [float(values[f"{gauge}_n"]) for gauge in gauges]
    except (ValueError, KeyError, TypeError):
        return None
    return forces if all(math.isfinite(f) for f in forces) else None


def _limits(settings: Mapping[str, Setting]) -> DetectionLimits:
    return settings_from(DetectionLimits, {name: settings[name] for name in LIMIT_NAMES})


def _takes(
    sample: Sample, supervisor: str, fixed: frozenset[str], settings: dict[str, Setting]
) -> bool:
    """Whether the setting ``sample`` changes a detection setting of ``supervisor`` (then
    in ``settings``).
    """
    name = sample.rule
    if sample.gauge != supervisor or name not in DETECTION_SETTINGS or name in fixed:
        return False
    try:
        settings[name] = _setting_value(name, sample.text)
    except ValueError:
        return False
    return True


def _feed(detector: OverloadDetector, sample: Sample) -> bool:  # noqa: PLR0911 (one a signal)
    """Hand one sample to ``detector`` as the supervisor hands the message it came in;
    whether it was used (a belt speed is: the supervisor takes any finite one above 0).
    """
    match sample.signal:
        case Signal.MEASURED:
            return detector.measure(
                sample.gauge, sample.value, sample.time_s, sample.received_s
            ).used
        case Signal.PREDICTED:
            return detector.predict(sample.value, sample.received_s, sample.time_s).used
        case Signal.PREDICTION_INTERVAL:
            return detector.prediction_interval(sample.value, sample.time_s, sample.received_s).used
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
