"""A station's normal band learned from the supervisor's recordings: the station's
patterns in the recording's steady windows, read as the supervisor reads them, and the
rollers' relative forces against the feed they were read at.

The station (its gauges, angles, baselines, window and period) is the supervisor's: from a
parameters file, else from the parameters the recording holds for its supervisor. Each
roller's measured forces feed the same :class:`StationMonitor` the supervisor runs, and a
pattern is read every ``period`` s of their stamps. A pattern is a sample of the band when
the belt carries enough to judge it (``min_mean_force``), a fill ratio has been heard, and
it lies inside a steady window (the feed steady, no incident open) after the window's first
``settle`` s and the station's own ``window`` s (so that its average saw only that feed).
"""

from __future__ import annotations

import dataclasses
import statistics
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np

from pipe_conveyor_monitor.calibration.errors import CalibrationInputError
from pipe_conveyor_monitor.calibration.recorded_windows import recorded_windows
from pipe_conveyor_monitor.detection.roller_band import (
    BandError,
    FeedPoint,
    RollerBand,
    fit_band,
    relative_forces,
)
from pipe_conveyor_monitor.detection.station_monitor import StationMonitor, StationSettings
from pipe_conveyor_monitor.detection.station_pattern import StationGeometry
from pipe_conveyor_monitor.review.recorded_station import recorded_station, station_of
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.steady_windows import WindowSettings
from pipe_conveyor_monitor.review.streams import Sample, Signal, samples
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics

__all__ = [
    "BandSamples",
    "BandWindow",
    "RollerCoverage",
    "band_samples",
    "coverage",
    "learned_band",
    "station_in_recording",
    "station_settings",
]

SUPERVISOR = "supervisor"


@dataclasses.dataclass(frozen=True)
class BandWindow:
    """A steady window the band learned from: its number, span (s), the feed (1, m/s;
    None: no belt speed heard) and how many of the station's patterns it gave.
    """

    number: int
    start_s: float
    end_s: float
    fill_ratio: float
    belt_speed: float | None
    samples: int


@dataclasses.dataclass(frozen=True)
class BandSamples:
    """The station's patterns usable as band samples, in time order: each one's relative
    forces (samples x rollers), the feed it was read at, the ring's median force (N), and
    the windows they came from.
    """

    geometry: StationGeometry
    relative: np.ndarray
    feeds: list[FeedPoint]
    medians: list[float]
    windows: list[BandWindow]


@dataclasses.dataclass(frozen=True)
class RollerCoverage:
    """How many of a roller's samples lay inside its band's interval, of how many."""

    gauge: str
    inside: int
    samples: int

    @property
    def share(self) -> float:
        return self.inside / self.samples if self.samples else 0.0


def station_settings(parameters: Mapping[str, Any], where: str) -> StationSettings:
    """The station in a supervisor's parameters (nested as in a file, or by dotted name).

    Raises:
        CalibrationInputError: no station named there.
        ReviewError: one that is no ring.
    """
    station = station_of(parameters, where)
    if station is None:
        raise CalibrationInputError(f"{where}: the supervisor names no station (station.name)")
    return station


def station_in_recording(recordings: Recordings) -> StationSettings:
    """The station of the supervisor whose parameters the recording holds.

    Raises:
        CalibrationInputError: the recording holds no supervisor's parameters, or no station.
    """
    recordings.span_ns()
    suite = SuiteTopics.of(recordings.channels())
    node = f"{suite.namespace}/{SUPERVISOR}"
    held: Mapping[str, str] = {}
    for summary in recordings.files:
        held = summary.metadata.get(f"parameters {node}", held)
    where = ", ".join(map(str, recordings.paths))
    if not held:
        raise CalibrationInputError(
            f"{where}: no parameters of {node} in the recording: give the supervisor's "
            "parameters file (--params-file)"
        )
    station = recorded_station(held, where)
    if station is None:
        raise CalibrationInputError(f"{where}: the supervisor names no station (station.name)")
    return station


def band_samples(
    recordings: Recordings, station: StationSettings, settings: WindowSettings
) -> BandSamples:
    """The station's band samples in ``recordings`` (see the module's docstring).

    Raises:
        CalibrationInputError: no steady window, or none that gave the station a pattern.
    """
    geometry = station.geometry()
    assert geometry is not None
    try:
        monitor = StationMonitor(station, geometry)
    except ValueError as error:
        raise CalibrationInputError(f"station: {error}") from None
    steady, _ = recorded_windows(recordings, settings)
    spans = sorted({(w.start_s + settings.settle + station.window, w.end_s) for w in steady})
    spans = [(first, last - settings.end_margin) for first, last in spans]
    suite = SuiteTopics.of(recordings.channels())
    relative: list[list[float]] = []
    feeds: list[FeedPoint] = []
    medians: list[float] = []
    counts = [0] * len(spans)
    feed_of: dict[int, FeedPoint] = {}
    for when, pattern_feed, forces in _patterns(samples(recordings, suite), monitor):
        span = _span_of(spans, when)
        if span is None or pattern_feed is None:
            continue
        ratios = relative_forces(forces)
        if ratios is None:
            continue
        relative.append(ratios)
        feeds.append(pattern_feed)
        medians.append(statistics.median(forces))
        counts[span] += 1
        feed_of.setdefault(span, pattern_feed)
    windows = [
        BandWindow(number, first, last, feed_of[k].fill_ratio, feed_of[k].belt_speed, counts[k])
        for number, (k, (first, last)) in enumerate(
            ((k, s) for k, s in enumerate(spans) if counts[k]), start=1
        )
    ]
    if not windows:
        raise CalibrationInputError(
            f"station {geometry.name}: no pattern in a steady window with the belt loaded "
            f"(its rollers' mean at least {station.min_mean_force:g} N) and a fill ratio heard"
        )
    return BandSamples(geometry, np.array(relative), feeds, medians, windows)


def _patterns(
    found: Iterable[Sample], monitor: StationMonitor
) -> Iterator[tuple[float, FeedPoint | None, tuple[float, ...]]]:
    """Each judged pattern's time (s), the feed then and its forces (N), every period."""
    period = monitor.settings.period
    feed: dict[Signal, float] = {}
    due: float | None = None
    for sample in found:
        if sample.signal in (Signal.FILL_RATIO, Signal.BELT_SPEED):
            feed[sample.signal] = sample.value
            continue
        if sample.signal is not Signal.MEASURED:
            continue
        if due is not None and sample.time_s >= due:
            pattern = monitor.pattern(due)
            if pattern is not None and monitor.judged(pattern):
                point = (
                    FeedPoint(feed[Signal.FILL_RATIO], feed.get(Signal.BELT_SPEED))
                    if Signal.FILL_RATIO in feed
                    else None
                )
                yield due, point, pattern.forces
            due += period * max(1, int((sample.time_s - due) // period))
        monitor.take(sample.gauge, sample.value, sample.time_s)
        if due is None:
            due = sample.time_s + period


def _span_of(spans: list[tuple[float, float]], when: float) -> int | None:
    for k, (first, last) in enumerate(spans):
        if first <= when <= last:
            return k
    return None


def learned_band(found: BandSamples, confidence: float) -> RollerBand:
    """The band of the samples.

    Raises:
        CalibrationInputError: too few samples for the terms (the reason).
    """
    try:
        return fit_band(found.relative, found.feeds, found.medians, confidence)
    except BandError as error:
        raise CalibrationInputError(f"station {found.geometry.name}: {error}") from None


def coverage(band: RollerBand, found: BandSamples) -> list[RollerCoverage]:
    """Each roller's samples inside its band's interval at their feed."""
    inside = [0] * band.rollers
    total = [0] * band.rollers
    for ratios, feed, median in zip(found.relative, found.feeds, found.medians, strict=True):
        if band.outside(feed):
            continue
        for k, interval in enumerate(band.intervals(feed, median)):
            total[k] += 1
            inside[k] += interval.departure(float(ratios[k])) <= 1.0
    return [
        RollerCoverage(gauge, inside[k], total[k]) for k, gauge in enumerate(found.geometry.gauges)
    ]
