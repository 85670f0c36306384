"""A station watched as one: its settings, and its rollers' forces averaged over a window
into the station pattern (station_pattern.py) that detection judges. Pure: times are
handed in (s).

Each roller's measured forces of the last ``window`` seconds are averaged (the pattern's
overlap angle wants the noise averaged down) and its baseline taken off (0 N for a gauge
tared with the belt running empty), and the pattern read from those forces over the
baselines: what the material and the overlap put on each roller. It is judged only while
every roller has been heard within the window and their mean is at least
``min_mean_force`` (an empty belt has no overlap to see).
"""

from __future__ import annotations

import collections
import dataclasses
import math

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import group, setting
from pipe_conveyor_monitor.detection.overload import Judgement, OverloadDetector
from pipe_conveyor_monitor.detection.roller_band import (
    BandReading,
    BandSettings,
    FeedPoint,
    RollerBand,
)
from pipe_conveyor_monitor.detection.station_pattern import (
    StationGeometry,
    StationPattern,
    station_pattern,
)

__all__ = ["StationMonitor", "StationReading", "StationSettings", "station_report"]

TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True, kw_only=True)
class StationSettings:
    """Which gauges are a station's rollers, where they sit, and how its pattern is read."""

    name: str = setting(
        "", "the station the gauges below are the rollers of (empty: none)", read_only=True
    )
    gauges: tuple[str, ...] = setting(
        (),
        "the station's rollers' gauges, in order around the ring, counter-clockwise seen "
        "along the belt's travel",
        read_only=True,
        min_items=0,
        distinct=True,
    )
    angles: tuple[float, ...] = setting(
        (),
        "each roller's angle about the pipe axis (empty: evenly spaced from 0)",
        "rad",
        0.0,
        TWO_PI,
        read_only=True,
        min_items=0,
    )
    overlap_angle: float = setting(
        0.0, "the overlap's angle when the belt runs right", "rad", 0.0, TWO_PI, read_only=True
    )
    baselines: tuple[float, ...] = setting(
        (),
        "each roller's force with the belt running empty, if its gauge is not tared that "
        "way (empty: tared, 0 N each)",
        "N",
        -1.0e6,
        1.0e6,
        read_only=True,
        min_items=0,
    )
    window: float = setting(
        2.0, "the rollers' forces are averaged over this for the pattern", "s", 0.1, 600.0
    )
    period: float = setting(0.5, "period of the station's pattern", "s", 0.05, 60.0, read_only=True)
    min_mean_force: float = setting(
        5.0,
        "the rollers' mean force below which the pattern is not judged (the belt empty)",
        "N",
        0.0,
        1.0e6,
    )
    band: BandSettings = group(BandSettings, "band.")

    def geometry(self) -> StationGeometry | None:
        """The station's ring (None: no station).

        Raises:
            StationGeometryError: the gauges and angles are no ring (the reason).
        """
        if not self.name:
            return None
        if not self.angles:
            return StationGeometry.evenly_spaced(self.name, self.gauges, self.overlap_angle)
        return StationGeometry(self.name, self.gauges, self.angles, self.overlap_angle)


@dataclasses.dataclass(frozen=True)
class StationReading:
    """A station's pattern at one moment (None: a roller unheard), its rollers against the
    band (None: off, ``band_state`` says why) and what detection made of it.
    """

    pattern: StationPattern | None
    band: BandReading | None
    band_state: str
    judgement: Judgement | None


class StationMonitor:
    """The station's rollers' recent forces and the pattern they make."""

    def __init__(self, settings: StationSettings, geometry: StationGeometry) -> None:
        self.settings = settings
        self.geometry = geometry
        rollers = len(geometry.gauges)
        if settings.baselines and len(settings.baselines) != rollers:
            raise ValueError(
                f"station {geometry.name!r}: {len(settings.baselines)} baselines for "
                f"{rollers} rollers"
            )
        self.baselines: tuple[float, ...] = settings.baselines or (0.0,) * rollers
        self.band = RollerBand.from_settings(settings.band, rollers)
        self._recent: dict[str, collections.deque[tuple[float, float]]] = {
            gauge: collections.deque() for gauge in geometry.gauges
        }

    def take(self, gauge: str, force: float, stamp: float) -> None:
        """A measured force (N) of ``gauge`` at ``stamp`` (s); other gauges are ignored."""
        recent = self._recent.get(gauge)
        if recent is None:
            return
        if recent and stamp < recent[-1][0]:  # its clock went back: start its window again
            recent.clear()
        recent.append((stamp, force))
        while recent and recent[0][0] < stamp - self.settings.window:
            recent.popleft()

    def means(self, now: float) -> list[float] | None:
        """Each roller's mean force over the window ending at ``now`` (N); None while some
        roller has not been heard within it.
        """
        start = now - self.settings.window
        means = []
        for recent in self._recent.values():
            forces = [force for stamp, force in recent if start <= stamp <= now]
            if not forces:
                return None
            means.append(sum(forces) / len(forces))
        return means

    def pattern(self, now: float) -> StationPattern | None:
        """The pattern of the forces over the baselines, over the window ending at ``now``;
        None while some roller is unheard.
        """
        means = self.means(now)
        if means is None:
            return None
        over = [m - b for m, b in zip(means, self.baselines, strict=True)]
        return station_pattern(self.geometry, over, [0.0] * len(over))

    def band_reading(
        self, pattern: StationPattern, feed: FeedPoint | None
    ) -> tuple[BandReading | None, str]:
        """The rollers against their learned band at ``feed``, or None and why the band
        does not hold (the second: its state in words).
        """
        if self.band is None:
            return None, "off: no band learned (calibrate --mcap --stations learns one)"
        if feed is None:
            return None, "off: no fill ratio heard"
        outside = self.band.outside(feed)
        if outside:
            return None, f"off: {outside}"
        reading = BandReading.of(self.band, feed, pattern.forces)
        if reading is None:
            return None, "off: the ring's median force is not above 0 N"
        return reading, "on"

    def judge(
        self, detector: OverloadDetector, now: float, feed: FeedPoint | None
    ) -> StationReading:
        """The pattern over the window ending at ``now`` (s), judged by ``detector`` with
        the band at ``feed`` while the belt carries enough (what the supervisor's station
        timer does).
        """
        return self.judge_pattern(detector, self.pattern(now), now, feed)

    def judge_pattern(
        self,
        detector: OverloadDetector,
        pattern: StationPattern | None,
        now: float,
        feed: FeedPoint | None,
    ) -> StationReading:
        """``pattern`` (None: a roller unheard) judged as :meth:`judge` judges its own (review's
        redetection, on the patterns the supervisor published).
        """
        if pattern is None:
            return StationReading(None, None, "", None)
        loaded = self.judged(pattern)
        band, band_state = self.band_reading(pattern, feed)
        judgement = detector.station(
            self.geometry, pattern, now, loaded=loaded, band=band if loaded else None
        )
        return StationReading(pattern, band, band_state, judgement)

    def judged(self, pattern: StationPattern) -> bool:
        """Whether the belt carries enough for detection to judge the pattern."""
        return pattern.mean_force >= self.settings.min_mean_force


def _text(value: float | None, digits: int = 6) -> str:
    return "none" if value is None else f"{value:.{digits}g}"


def station_report(
    monitor: StationMonitor,
    pattern: StationPattern | None,
    level: Level,
    band: BandReading | None = None,
    band_state: str = "",
) -> HealthReport:
    """The station's status: ``level`` (its rules rolled up), the pattern in words and its
    values (N, rad, 1; ``none`` where not known), or why there is none; the learned band's
    state (``band``: on, or off and why) and each roller's departure from it in half-widths
    (``<gauge>_band``; above 1: outside).
    """
    geometry = monitor.geometry
    if pattern is None:
        return HealthReport(
            level=level,
            message=f"no pattern: a roller not heard within {monitor.settings.window:g} s",
            values={"judged": "false", "band": "off: no pattern"},
        )
    imbalance = pattern.imbalance
    offset = pattern.overlap_offset(geometry)
    strongest = geometry.gauges[pattern.strongest]
    judged = monitor.judged(pattern)
    values = {
        "judged": str(judged).lower(),
        "mean_force_n": _text(pattern.mean_force),
        "net_force_n": _text(pattern.net_magnitude),
        "net_angle_rad": _text(pattern.net_angle),
        "imbalance": _text(imbalance, 4),
        "ovalisation_n": _text(pattern.ovalisation),
        "overlap_angle_rad": _text(pattern.overlap_angle),
        "overlap_offset_rad": _text(offset),
        "strongest": strongest,
    }
    values |= {
        f"{gauge}_n": _text(force)
        for gauge, force in zip(geometry.gauges, pattern.forces, strict=True)
    }
    values["band"] = band_state
    if band is not None:
        values |= {
            f"{gauge}_band": _text(band.departure(k), 3) for k, gauge in enumerate(geometry.gauges)
        }
    overlap = (
        "no roller stands out"
        if offset is None
        else f"overlap {math.degrees(offset):+.1f} degrees from its set place"
    )
    shown = "" if judged else " (not judged: the belt nearly empty)"
    return HealthReport(
        level=level,
        message=(
            f"mean {pattern.mean_force:.1f} N, net {pattern.net_magnitude:.1f} N, {overlap}; "
            f"band {band_state or 'off'}{shown}"
        ),
        values=values,
    )
