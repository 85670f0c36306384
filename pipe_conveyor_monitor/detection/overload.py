"""Overload detection: measured lateral force against the prediction and the limits.

Pure: times are handed in (s; the node hands in ROS time, so ``use_sim_time`` and playback
work). Each rule watches one value of one subject (a gauge, the feed, the prediction):

- ``absolute_limit`` (ERROR, at once): measured force (N) above ``absolute_limit``;
- ``exceeds_prediction`` (WARN, after ``debounce``): measured / predicted above
  1 + ``prediction_tolerance``; with ``prediction_tolerance: auto``, the tolerance is the
  half-width of a measurement's 95 % interval over the prediction of the same stamp (the
  model's ``model/lateral_force_interval``, :meth:`OverloadDetector.prediction_interval`),
  at least ``prediction_tolerance_floor``, and the floor while no interval was heard within
  ``stale_timeout``;
- ``overfeed`` (WARN, at once): fill ratio above ``fill_ratio_limit``;
- ``oversize`` (WARN, at once): particle size (m) above ``max_lump_size``;
- ``stale_measurement``, ``stale_prediction`` (STALE, at once): no input for longer than
  ``stale_timeout`` (s);
- a station's (:meth:`OverloadDetector.station`, from its pattern: station_pattern.py):
  ``belt_rotation`` (WARN, after ``belt_rotation_debounce``): the overlap further than
  ``belt_rotation_limit`` (rad) from its set place, judged while the station is in balance;
  ``belt_rotation_rate`` (WARN, after ``belt_rotation_debounce``): the overlap turning
  faster than ``belt_rotation_rate_limit`` (rad/s, its offset's slope over
  ``belt_rotation_rate_window``: overlap_trend.py), judged while it is; both only while the
  overlap's reading got where it is by turning (a jump is a roller elsewhere standing out,
  a misset roller opposite the overlap reading as the overlap half a turn away);
  ``station_imbalance`` (WARN, after
  ``station_imbalance_debounce``): the net radial force above ``station_imbalance_limit``
  times the rollers' mean force; these two with load on the belt. ``gauge_drift`` (WARN,
  after ``gauge_drift_debounce``, on the gauge): with the belt empty, a roller's force
  over its baseline further than ``gauge_drift_limit`` from 0: its zero has moved, whatever
  the load (a belt or roller fault needs load to show); while one is open on a station's
  roller its pattern is not trusted for ``belt_rotation``. With a learned band
  (roller_band.py) and the station otherwise normal, one roller alone further from its
  band's centre than the band's edge for ``roller_band_debounce``: ``roller_out_of_band``
  (WARN, on the gauge) when the departure came suddenly, as a belt or roller fault moves a
  roller with the load, ``gauge_drift`` when it came slowly; the event says which.

A firing rule stays open until its value falls below the threshold less ``hysteresis`` (a
fraction of the threshold; staleness clears on the next input). The force rules run on the
measurement's stamps (acquisition time), the feed rules on arrival times, staleness on
:meth:`OverloadDetector.tick`'s clock. Every opening and clearing is a :class:`Transition`
of an :class:`Incident` with its start, end and peak values.

Inputs pass an :class:`~.input_screen.InputScreen` first: what it refuses (a foreign gauge,
a non-finite value, a stamp off its arrival or out of order, a message that is no message)
is counted there and never opens, extends or clears an incident, nor refreshes staleness. A
gauge's own clock stepping back (three readings on an earlier base) restarts that gauge's
force rules on the new base. Detection's clock is when an input is handled (the node's
clock; a measurement's stamp is checked against its arrival instead, so a backlog handled
late is no clock going back) and only moves forward: a time a little before the latest is
taken at the latest. The clock jumping (ROS time under a replay: its start, a loop, another
replay) is no incident: a step back of more than ``stamp_tolerance``, or ahead of more than
``stamp_tolerance + stale_timeout`` plus the tick period (no live clock skips that much
between ticks), ends every open incident and starts detection afresh at the new time. A
clock at 0 (``use_sim_time`` before the first /clock) has not started yet. The parts'
levels roll up as ros/diagnostics' aggregator rolls them (:meth:`OverloadDetector.level`).

A measurement from a gauge reported saturated (:meth:`OverloadDetector.mark_saturated`:
the strain_sensor says so on /diagnostics) marks the incident it opens or peaks as
saturated: the value is the converter's full scale, not the force.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from collections.abc import Callable

from pipe_conveyor_monitor.core.levels import Level, rolled_up
from pipe_conveyor_monitor.core.settings import NUMBER_OR_WORD, setting
from pipe_conveyor_monitor.detection.input_screen import InputScreen, ScreenLimits
from pipe_conveyor_monitor.detection.numbers import fixed
from pipe_conveyor_monitor.detection.overlap_trend import OverlapContinuity, OverlapTrend
from pipe_conveyor_monitor.detection.roller_band import (
    BandReading,
    DepartureOnset,
    departed_roller,
)
from pipe_conveyor_monitor.detection.station_pattern import (
    StationGeometry,
    StationPattern,
)

__all__ = [
    "AUTO_TOLERANCE",
    "STATION_RULES",
    "DetectionLimits",
    "Incident",
    "Judgement",
    "OverloadDetector",
    "Rule",
    "Transition",
]

AUTO_TOLERANCE = "auto"
"""``prediction_tolerance``'s word: the tolerance from the model's interval."""
BEFORE_FIRST_MEASUREMENT = "measurement"
"""The subject of staleness while no gauge is known (gauges learnt from traffic)."""


class Rule(enum.Enum):
    """What fired, with the level it fires at."""

    ABSOLUTE_LIMIT = "absolute_limit"
    EXCEEDS_PREDICTION = "exceeds_prediction"
    OVERFEED = "overfeed"
    OVERSIZE = "oversize"
    STALE_MEASUREMENT = "stale_measurement"
    STALE_PREDICTION = "stale_prediction"
    BELT_ROTATION = "belt_rotation"
    BELT_ROTATION_RATE = "belt_rotation_rate"
    STATION_IMBALANCE = "station_imbalance"
    GAUGE_DRIFT = "gauge_drift"
    ROLLER_OUT_OF_BAND = "roller_out_of_band"

    @property
    def level(self) -> Level:
        """ERROR for the absolute limit, STALE for silence, WARN otherwise."""
        if self is Rule.ABSOLUTE_LIMIT:
            return Level.ERROR
        if self in (Rule.STALE_MEASUREMENT, Rule.STALE_PREDICTION):
            return Level.STALE
        return Level.WARN


FORCE_RULES = (Rule.ABSOLUTE_LIMIT, Rule.EXCEEDS_PREDICTION)
STATION_RULES = frozenset(
    {
        Rule.BELT_ROTATION,
        Rule.BELT_ROTATION_RATE,
        Rule.STATION_IMBALANCE,
        Rule.GAUGE_DRIFT,
        Rule.ROLLER_OUT_OF_BAND,
    }
)
"""The rules of a station (on it, or on its rollers' gauges)."""
MIN_ONSET_SPAN = 10.0
"""s: the shortest span a departure's onset is judged over (a debounce of 0 included)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class DetectionLimits:
    """Thresholds: force (N), tolerance over the prediction (1; above the model's known
    error, 3.2 % on the study's DEM table and 13 % between the DEM and the rig), debounce (s),
    fill ratio (1), lump size (m), silence (s), clearing hysteresis (share of a threshold).
    """

    absolute_limit: float = setting(
        150.0, "measured force above which the belt is at risk (ERROR)", "N", 0.0, 1.0e6
    )
    prediction_tolerance: NUMBER_OR_WORD = setting(
        0.2,
        "share by which measured may exceed predicted before a WARN; above the model's error. "
        "auto: a measurement's 95 % interval over the prediction, from the model's "
        "calibration (model/lateral_force_interval), at least prediction_tolerance_floor",
        "1",
        0.0,
        10.0,
        choices=(AUTO_TOLERANCE,),
    )
    prediction_tolerance_floor: float = setting(
        0.05,
        "the least tolerance auto takes, and the one it takes while the model publishes no "
        "interval",
        "1",
        0.0,
        10.0,
    )
    debounce: float = setting(
        0.5, "time measured must exceed the prediction before the WARN", "s", 0.0, 600.0
    )
    fill_ratio_limit: float = setting(
        0.75, "fill ratio above which the feed is an overfeed (WARN)", "1", 0.0, 5.0
    )
    max_lump_size: float = setting(
        0.05, "particle size above which lumps are oversize (WARN)", "m", 0.0, 1.0
    )
    stale_timeout: float = setting(
        2.0, "silence of measurement or prediction after which it is STALE", "s", 0.01, 3600.0
    )
    hysteresis: float = setting(
        0.05, "share of a threshold the value must fall below it to clear", "1", 0.0, 0.5
    )
    belt_rotation_limit: float = setting(
        math.pi / 6.0,
        "a station's overlap this far from its set place is belt rotation (WARN); half the "
        "roller spacing of a hexagonal station by default",
        "rad",
        0.0,
        math.pi,
    )
    belt_rotation_debounce: float = setting(
        10.0,
        "time the overlap must stay beyond the limit, or turn faster than the rate limit, "
        "before the WARN",
        "s",
        0.0,
        3600.0,
    )
    belt_rotation_rate_limit: float = setting(
        math.radians(5.0) / 60.0,
        "a station's overlap turning faster than this is belt rotation under way (WARN), "
        "before it is off by the limit; 5 degrees a minute by default",
        "rad/s",
        0.0,
        1.0,
    )
    belt_rotation_rate_window: float = setting(
        120.0, "the overlap's turning rate is its offset's slope over this", "s", 1.0, 3600.0
    )
    station_imbalance_limit: float = setting(
        0.35,
        "a station's net radial force above this share of its rollers' mean force is an "
        "imbalance (WARN): an eccentric load or a misset roller",
        "1",
        0.0,
        10.0,
    )
    station_imbalance_debounce: float = setting(
        5.0, "time the imbalance must last before the WARN", "s", 0.0, 3600.0
    )
    gauge_drift_limit: float = setting(
        3.0,
        "a station roller's force with the belt empty further than this from its tare is "
        "its gauge's zero drifting (WARN)",
        "N",
        0.0,
        1.0e6,
    )
    gauge_drift_debounce: float = setting(
        60.0, "time the empty-belt reading must stay off before the WARN", "s", 0.0, 86400.0
    )
    roller_band_debounce: float = setting(
        30.0,
        "time a station roller must stay outside its learned band before the WARN; also "
        "the span over which its departure's onset tells a roller fault from a drift",
        "s",
        0.0,
        3600.0,
    )

    def __post_init__(self) -> None:
        tolerance = self.prediction_tolerance
        if isinstance(tolerance, str) and tolerance != AUTO_TOLERANCE:
            raise ValueError(
                f"prediction_tolerance must be a number or {AUTO_TOLERANCE}, got {tolerance!r}"
            )


@dataclasses.dataclass
class Incident:
    """One firing of ``rule`` on ``subject``: when the condition began (s), when it cleared
    (None while open), the peak of the watched value with the threshold it crossed, and the
    measured and predicted force (N) at the peak where they apply.
    """

    rule: Rule
    subject: str
    start: float
    limit: float
    peak: float
    measured: float | None = None
    predicted: float | None = None
    end: float | None = None
    saturated: bool = False
    """A reading at the peak or the opening came from a gauge reported saturated."""
    cause: str = ""
    """Why detection ended it without the value falling back (empty: open, or cleared)."""
    detail: str = ""
    """What a station rule saw at the peak (the overlap's angle, the roller that stands out)."""

    @property
    def level(self) -> Level:
        """The rule's level."""
        return self.rule.level

    def describe(self) -> str:
        """One line for logs and diagnostics."""
        saturated = " (saturated: the converter read its full scale)" if self.saturated else ""
        return f"{self.rule.value} on {self.subject}: {self._what()}{saturated}"

    def _what(self) -> str:  # noqa: PLR0911 (one case per rule)
        match self.rule:
            case Rule.ABSOLUTE_LIMIT:
                return f"measured {fixed(self.peak)} N above the limit {self.limit:g} N"
            case Rule.EXCEEDS_PREDICTION:
                return (
                    f"measured {fixed(self.measured or 0.0)} N is {fixed(self.peak, 2)} x the "
                    f"predicted {fixed(self.predicted or 0.0)} N (limit {self.limit:.2f} x)"
                )
            case Rule.OVERFEED:
                return f"fill ratio {fixed(self.peak, 3)} above the limit {self.limit:g}"
            case Rule.OVERSIZE:
                return (
                    f"particle size {fixed(self.peak * 1e3, 0)} mm above "
                    f"{fixed(self.limit * 1e3, 0)} mm"
                )
            case Rule.STALE_MEASUREMENT:
                return f"no measured force for {fixed(self.peak)} s"
            case Rule.STALE_PREDICTION:
                return f"no prediction for {fixed(self.peak)} s"
            case Rule.BELT_ROTATION_RATE:
                return (
                    f"the overlap turning {fixed(math.degrees(self.peak) * 60.0, 1)} degrees a "
                    f"minute (limit {fixed(math.degrees(self.limit) * 60.0, 1)}): {self.detail}"
                )
            case Rule.BELT_ROTATION:
                return (
                    f"the overlap {fixed(math.degrees(self.peak), 1)} degrees from its set "
                    f"place (limit {fixed(math.degrees(self.limit), 1)}): {self.detail}"
                )
            case Rule.STATION_IMBALANCE:
                return (
                    f"net radial force {fixed(self.peak, 2)} x the rollers' mean "
                    f"(limit {self.limit:g}): {self.detail}"
                )
            case Rule.GAUGE_DRIFT | Rule.ROLLER_OUT_OF_BAND:
                return (
                    f"{fixed(self.peak, 2)} N off what it should read (limit "
                    f"{fixed(self.limit, 2)} N): {self.detail}"
                )


@dataclasses.dataclass(frozen=True)
class Transition:
    """An incident opened (``opened``) or closed, at ``time`` (s); ``incident`` is a copy.

    A closing with a ``cause`` is not a clearing: detection ended the incident without the
    value falling back (the clock went back, a learnt gauge was let go).
    """

    time: float
    incident: Incident
    opened: bool
    cause: str = ""


@dataclasses.dataclass(frozen=True)
class Judgement:
    """What one input (or tick) did: whether the screen let the input through (a tick:
    always), the transitions it caused, in order, and the lines it has for the log (first
    refusals, restarts, gauges let go).
    """

    used: bool
    transitions: list[Transition]
    notices: list[str]


@dataclasses.dataclass
class _Watch:
    """The state of one rule on one subject; ``last_time``: of its latest input (s)."""

    pending_since: float | None = None
    incident: Incident | None = None
    last_time: float | None = None


class OverloadDetector:
    """Feeds each usable input to its rules; each input returns its :class:`Judgement`."""

    def __init__(
        self,
        limits: DetectionLimits,
        start_time: float,
        screen: ScreenLimits | None = None,
        *,
        tick_period: float = 1.0,
    ) -> None:
        self.limits = limits
        self.tick_period = tick_period
        self._saturated: set[str] = set()
        self.screen = InputScreen(screen or ScreenLimits())
        self.incidents: list[Incident] = []
        """Every incident so far, open and closed, in opening order."""
        self._notices: list[str] = []
        """The lines of the input being judged."""
        self._now = start_time
        self._start(start_time)

    def _start(self, now: float) -> None:
        self.started_at = now
        """When detection (re)started: the clock began, or jumped, to this time (s)."""
        self._watches: dict[tuple[Rule, str], _Watch] = {}
        self._predicted: float | None = None
        self._prediction_stamp: float | None = None
        self._last_prediction = now
        self._interval: tuple[float, float] | None = None
        """A measurement's interval over the prediction (1), and when it was heard (s)."""
        self._pending_interval: tuple[float, float] | None = None
        """An interval (stamp s, half-width N) heard before its prediction."""
        self._last_measurement = dict.fromkeys(self.screen.limits.gauges, now)
        self._no_gauge_since = now
        self._onset = DepartureOnset(max(self.limits.roller_band_debounce, MIN_ONSET_SPAN))
        self._trends: dict[str, OverlapTrend] = {}
        self._continuity: dict[str, OverlapContinuity] = {}

    # --- inputs ------------------------------------------------------------------------

    def measure(
        self, gauge: str, force: float, stamp: float, arrival: float, now: float | None = None
    ) -> Judgement:
        """A measured force (N) of ``gauge`` acquired at ``stamp``, received at ``arrival``
        and handled at ``now`` (s; by default ``arrival``). The stamp is screened against the
        arrival; detection's clock moves to ``now``, so a message handled late (a backlog)
        is no clock going back.
        """
        transitions = self._advance(arrival if now is None else now)
        screened = self.screen.measurement(gauge, force, stamp, arrival)
        if not screened.readings:
            return self._judged(False, transitions)
        if screened.step_back is not None:
            transitions += self._clock_stepped(gauge, screened.step_back)
        for reading_stamp, reading in screened.readings:
            transitions += self._use_measurement(gauge, reading, reading_stamp)
        return self._judged(True, transitions)

    def _use_measurement(self, gauge: str, force: float, stamp: float) -> list[Transition]:
        self._last_measurement[gauge] = self._now
        limits = self.limits
        transitions: list[Transition] = []
        transitions += self._step(
            Rule.ABSOLUTE_LIMIT,
            gauge,
            stamp,
            force,
            limits.absolute_limit,
            debounce=0.0,
            measured=force,
            predicted=self._predicted,
        )
        ratio = _ratio(force, self._predicted)
        if ratio is not None:
            transitions += self._step(
                Rule.EXCEEDS_PREDICTION,
                gauge,
                stamp,
                ratio,
                1.0 + self.prediction_tolerance(),
                debounce=limits.debounce,
                measured=force,
                predicted=self._predicted,
            )
        transitions += self._refresh(Rule.STALE_MEASUREMENT, BEFORE_FIRST_MEASUREMENT, self._now)
        return transitions + self._refresh(Rule.STALE_MEASUREMENT, gauge, self._now)

    def predict(self, force: float, arrival: float, stamp: float | None = None) -> Judgement:
        """A predicted force (N) received at ``arrival``, stamped ``stamp`` (s)."""
        transitions = self._advance(arrival)
        if not self.screen.value("prediction", force, self._now, positive=False):
            return self._judged(False, transitions)
        self._predicted = force
        self._prediction_stamp = stamp
        self._last_prediction = self._now
        pending = self._pending_interval
        if pending is not None and stamp is not None and pending[0] == stamp:
            self._take_interval(pending[1])
        transitions += self._refresh(Rule.STALE_PREDICTION, "prediction", self._now)
        return self._judged(True, transitions)

    def prediction_interval(self, half_width: float, stamp: float, arrival: float) -> Judgement:
        """The half-width (N) of a measurement's 95 % interval about the prediction stamped
        ``stamp`` (s), received at ``arrival``: before or after that prediction, it is
        taken with it, as a share of it (:meth:`prediction_tolerance`).
        """
        transitions = self._advance(arrival)
        if not self.screen.value("prediction_interval", half_width, self._now, positive=False):
            return self._judged(False, transitions)
        if stamp == self._prediction_stamp:
            self._take_interval(half_width)
        else:
            self._pending_interval = (stamp, half_width)
        return self._judged(True, transitions)

    def _take_interval(self, half_width: float) -> None:
        self._pending_interval = None
        if self._predicted is not None and self._predicted > 0.0:
            self._interval = (half_width / self._predicted, self._now)

    def prediction_tolerance(self) -> float:
        """The tolerance the relative rule takes now (1): ``prediction_tolerance``; for
        ``auto``, the latest interval's share heard within ``stale_timeout``, at least the
        floor, and the floor without one.
        """
        tolerance = self.limits.prediction_tolerance
        if not isinstance(tolerance, str):
            return tolerance
        floor = self.limits.prediction_tolerance_floor
        interval = self.interval_share()
        return floor if interval is None else max(floor, interval)

    def interval_share(self) -> float | None:
        """The latest measurement interval's share of its prediction (1), if it was heard
        within ``stale_timeout``.
        """
        if self._interval is None or self._now - self._interval[1] > self.limits.stale_timeout:
            return None
        return self._interval[0]

    def fill_ratio(self, value: float, arrival: float) -> Judgement:
        """The feed's fill ratio (1), received at ``arrival``."""
        transitions = self._advance(arrival)
        if not self.screen.value("fill_ratio", value, self._now, positive=False):
            return self._judged(False, transitions)
        threshold = self.limits.fill_ratio_limit
        transitions += self._step(Rule.OVERFEED, "feed", self._now, value, threshold)
        return self._judged(True, transitions)

    def particle_size(self, value: float, arrival: float) -> Judgement:
        """The feed's particle size (m), received at ``arrival``."""
        transitions = self._advance(arrival)
        if not self.screen.value("particle_size", value, self._now, positive=True):
            return self._judged(False, transitions)
        threshold = self.limits.max_lump_size
        transitions += self._step(Rule.OVERSIZE, "feed", self._now, value, threshold)
        return self._judged(True, transitions)

    def station(
        self,
        geometry: StationGeometry,
        pattern: StationPattern,
        now: float,
        *,
        loaded: bool,
        band: BandReading | None = None,
    ) -> Judgement:
        """A station's pattern at ``now`` (s; the rollers' forces over their baselines,
        averaged over the pattern's window). ``loaded``: the belt carries enough to judge
        the belt rules: the net radial force over the rollers' mean force, and, while that
        is within its limit (an imbalance hides where the overlap is) and no roller's gauge
        is drifting, the overlap's distance from its set place; with a learned ``band``
        holding at the feed, while the station is otherwise normal, each roller alone out
        of its band (:meth:`_band`). Empty: each roller's reading, which should be its tare,
        for ``gauge_drift``.
        """
        transitions = self._advance(now)
        if not loaded:
            for gauge, force in zip(geometry.gauges, pattern.forces, strict=True):
                if self._open_on(Rule.ROLLER_OUT_OF_BAND, gauge):
                    continue  # its drift is known already, from the band
                transitions += self._step(
                    Rule.GAUGE_DRIFT,
                    gauge,
                    self._now,
                    abs(force),
                    self.limits.gauge_drift_limit,
                    debounce=self.limits.gauge_drift_debounce,
                    detail=(
                        f"reads {fixed(force, 2)} N with the belt empty, where its tare says 0: "
                        "its zero has moved, not the load"
                    ),
                )
            return self._judged(True, transitions)
        limits, name = self.limits, geometry.name
        imbalance = pattern.imbalance
        offset = pattern.overlap_offset(geometry)
        drifting = any(
            i.rule is Rule.GAUGE_DRIFT and i.subject in geometry.gauges
            for i in self.open_incidents()
        )
        # a station out of balance hides where its overlap is, and so does a drifting gauge
        trusted = not drifting and (
            imbalance is None or imbalance <= limits.station_imbalance_limit
        )
        turned = self._continuity.setdefault(name, OverlapContinuity()).follow(
            offset, limits.belt_rotation_limit, self._now
        )
        trend = self._trends.setdefault(name, OverlapTrend(limits.belt_rotation_rate_window))
        trend.window = limits.belt_rotation_rate_window  # a setting changed live takes effect
        if offset is None or not trusted or not turned:
            trend.forget()
        else:
            trend.take(offset, self._now)
        rate = trend.rate()
        if rate is not None:
            transitions += self._step(
                Rule.BELT_ROTATION_RATE,
                name,
                self._now,
                abs(rate),
                limits.belt_rotation_rate_limit,
                debounce=limits.belt_rotation_debounce,
                detail=(
                    f"its offset {fixed(math.degrees(offset or 0.0), 1)} degrees now, over the "
                    f"last {limits.belt_rotation_rate_window:g} s"
                ),
            )
        if offset is not None and pattern.overlap_angle is not None and trusted and turned:
            transitions += self._step(
                Rule.BELT_ROTATION,
                name,
                self._now,
                abs(offset),
                limits.belt_rotation_limit,
                debounce=limits.belt_rotation_debounce,
                detail=(
                    f"at {fixed(math.degrees(pattern.overlap_angle), 1)} degrees, set at "
                    f"{fixed(math.degrees(geometry.overlap_angle), 1)}"
                ),
            )
        if imbalance is not None:
            strongest = pattern.strongest
            transitions += self._step(
                Rule.STATION_IMBALANCE,
                name,
                self._now,
                imbalance,
                limits.station_imbalance_limit,
                debounce=limits.station_imbalance_debounce,
                detail=(
                    f"{geometry.gauges[strongest]} pressing "
                    f"{fixed(pattern.deviations[strongest], 1)} N over the ring's median"
                ),
            )
        if band is not None:
            normal = (
                trusted
                and (offset is None or not turned or abs(offset) <= limits.belt_rotation_limit)
                and not any(
                    self._open_on(rule, name)
                    for rule in (Rule.BELT_ROTATION, Rule.STATION_IMBALANCE)
                )
            )
            transitions += self._band(geometry, band, normal=normal)
        return self._judged(True, transitions)

    def _band(
        self, geometry: StationGeometry, band: BandReading, *, normal: bool
    ) -> list[Transition]:
        """The roller out of its band on its own (:func:`departed_roller`; its excess over
        the band's centre beyond the band's edge, both N) for ``roller_band_debounce``:
        ``roller_out_of_band`` when the opposite roller is out the other way (a misset
        roller) or the departure came suddenly, ``gauge_drift`` when it came slowly
        (:class:`DepartureOnset`). While the station is not ``normal`` (its belt rules
        firing or about to) no roller's debounce runs; an open incident runs on until its
        roller is back in its band.
        """
        now = self._now
        self._onset.span = max(self.limits.roller_band_debounce, MIN_ONSET_SPAN)  # set live
        for k, gauge in enumerate(geometry.gauges):
            self._onset.take(gauge, band.excess(k), now)
        found = departed_roller(band) if normal else None
        transitions: list[Transition] = []
        for k, gauge in enumerate(geometry.gauges):
            chosen = found is not None and found[0] == k
            if not chosen and not self._open_on(Rule.ROLLER_OUT_OF_BAND, gauge):
                self._hold(Rule.ROLLER_OUT_OF_BAND, gauge)
                continue
            pair = found[1] if found is not None and chosen else None
            transitions += self._step(
                Rule.ROLLER_OUT_OF_BAND,
                gauge,
                now,
                abs(band.excess(k)),
                band.edge(k),
                debounce=self.limits.roller_band_debounce,
                classify=functools.partial(self._evidence, geometry, band, k, pair),
            )
        return transitions

    def _evidence(
        self, geometry: StationGeometry, band: BandReading, roller: int, pair: int | None
    ) -> tuple[Rule, str]:
        """The rule a roller's departure opens, and the evidence that decided it."""
        if pair is not None:
            return Rule.ROLLER_OUT_OF_BAND, (
                f"{band.excess(roller):+.2f} N off its band and the opposite "
                f"{geometry.gauges[pair]} {band.excess(pair):+.2f} N off its own: a misset "
                "roller, not a gauge's drift"
            )
        sudden, evidence = self._onset.sudden(geometry.gauges[roller], self._now)
        return (Rule.ROLLER_OUT_OF_BAND if sudden else Rule.GAUGE_DRIFT), evidence

    def _open_on(self, rule: Rule, subject: str) -> bool:
        """Whether ``rule``'s watch on ``subject`` has an incident open."""
        watch = self._watches.get((rule, subject))
        return watch is not None and watch.incident is not None

    def _hold(self, rule: Rule, subject: str) -> None:
        """Stop ``rule``'s debounce on ``subject`` (an open incident stays as it is)."""
        watch = self._watches.get((rule, subject))
        if watch is not None and watch.incident is None:
            watch.pending_since = None

    def malformed(self, topic: str, arrival: float, detail: str) -> Judgement:
        """A message on ``topic`` that could not be decoded: counted by the screen, and no
        input of detection.
        """
        self.screen.malformed(topic, arrival, detail)
        return self._judged(False, [])

    def tick(self, now: float) -> Judgement:
        """Staleness at ``now`` (s): of each supervised gauge (or of any measurement, while
        none is known) and of the prediction; learnt gauges silent too long are let go.
        """
        transitions = self._advance(now)
        now = self._now
        for gauge in self.screen.forget_silent(now):
            transitions += self._let_go(gauge, now)
        timeout = self.limits.stale_timeout
        arrivals = self._last_measurement or {BEFORE_FIRST_MEASUREMENT: self._no_gauge_since}
        for gauge, arrival in arrivals.items():
            transitions += self._stale(Rule.STALE_MEASUREMENT, gauge, now, now - arrival, timeout)
        age = now - self._last_prediction
        transitions += self._stale(Rule.STALE_PREDICTION, "prediction", now, age, timeout)
        return self._judged(True, transitions)

    # --- state ------------------------------------------------------------------------

    def open_incidents(self) -> list[Incident]:
        """The incidents not closed yet."""
        return [w.incident for w in self._watches.values() if w.incident is not None]

    def part_levels(self) -> dict[str, Level]:
        """The level of each part detection watches: every supervised gauge (or
        ``measurement`` while none is known) and the prediction, OK unless an incident is open
        on it; the feed while one is open on it. A part's own incidents roll up as parts do.
        """
        subjects = [*(self._last_measurement or [BEFORE_FIRST_MEASUREMENT]), "prediction"]
        levels: dict[str, list[Level]] = {subject: [] for subject in subjects}
        for incident in self.open_incidents():
            levels.setdefault(incident.subject, []).append(incident.level)
        return {subject: rolled_up(part) for subject, part in levels.items()}

    def level(self) -> Level:
        """The parts' levels rolled up (:func:`~.levels.rolled_up`): ERROR if any part is in
        error, STALE only when every part is stale, at least WARN when some are.
        """
        return rolled_up(self.part_levels().values())

    def _judged(self, used: bool, transitions: list[Transition]) -> Judgement:
        notices = self._notices + self.screen.take_notices()
        self._notices = []
        return Judgement(used, transitions, notices)

    @property
    def saturated_gauges(self) -> frozenset[str]:
        """The gauges reported saturated now."""
        return frozenset(self._saturated)

    def mark_saturated(self, gauge: str, saturated: bool) -> None:
        """Whether ``gauge``'s readings are at the converter's full scale now."""
        if saturated:
            self._saturated.add(gauge)
        else:
            self._saturated.discard(gauge)

    def _advance(self, now: float) -> list[Transition]:
        """Move detection's clock to ``now`` (s), never back; restart when it jumps."""
        tolerance = self.screen.limits.stamp_tolerance
        if self._now <= 0.0 < now:  # the clock starts
            self._now = now
            self._start(now)
            return []
        if now >= self._now:
            ahead = now - self._now
            if ahead <= tolerance + self.limits.stale_timeout + self.tick_period:
                self._now = now
                return []
            cause = f"the clock jumped ahead {fixed(ahead, 3)} s"
        else:
            behind = self._now - now
            if behind <= tolerance:
                return []  # a little late: taken at the latest time
            cause = f"the clock went back {fixed(behind, 3)} s"
        self._notices.append(f"{cause}: detection starts afresh")
        transitions = [
            self._end(watch, cause) for watch in self._watches.values() if watch.incident
        ]
        self._now = now
        self.screen.restart(now)
        self._start(now)
        return transitions

    def _clock_stepped(self, gauge: str, step: float) -> list[Transition]:
        """``gauge``'s clock went back ``step`` s: its force rules start afresh on the new
        time base (an open incident ends, to open again at once if the force is still over).
        """
        cause = f"{gauge}'s clock went back {fixed(step, 3)} s"
        transitions = []
        for (rule, subject), watch in self._watches.items():
            if subject != gauge or rule not in FORCE_RULES:
                continue
            if watch.incident is not None:
                transitions.append(self._end(watch, cause))
            watch.pending_since = watch.last_time = None
        return transitions

    def _let_go(self, gauge: str, now: float) -> list[Transition]:
        self._notices.append(
            f"{gauge} let go: silent for more than {self.screen.limits.forget_after:g} s"
        )
        self._last_measurement.pop(gauge, None)
        if not self._last_measurement:
            self._no_gauge_since = now
        cause = f"{gauge} let go after {self.screen.limits.forget_after:g} s of silence"
        transitions = []
        for (_, subject), watch in list(self._watches.items()):
            if subject == gauge and watch.incident is not None:
                transitions.append(self._end(watch, cause))
        self._watches = {key: w for key, w in self._watches.items() if key[1] != gauge}
        return transitions

    def _step(
        self,
        rule: Rule,
        subject: str,
        time: float,
        value: float,
        threshold: float,
        *,
        debounce: float = 0.0,
        measured: float | None = None,
        predicted: float | None = None,
        detail: str = "",
        classify: Callable[[], tuple[Rule, str]] | None = None,
    ) -> list[Transition]:
        """One value of ``rule``'s on ``subject`` at ``time``. ``classify``: the rule (of
        the same level) and the detail an incident opens with, decided then and kept.
        """
        watch = self._watches.setdefault((rule, subject), _Watch())
        watch.last_time = time
        incident = watch.incident
        saturated = subject in self._saturated and rule in FORCE_RULES
        if incident is not None:
            if value > incident.peak:
                incident.peak, incident.measured, incident.predicted = value, measured, predicted
                incident.saturated |= saturated
                if classify is None:
                    incident.detail = detail
            if value < threshold * (1.0 - self.limits.hysteresis):
                return [self._close(watch, incident, time)]
            return []
        if value <= threshold:
            watch.pending_since = None
            return []
        if watch.pending_since is None:
            watch.pending_since = time
        if time - watch.pending_since < debounce:
            return []
        if classify is not None:
            rule, detail = classify()
        opened = Incident(
            rule=rule,
            subject=subject,
            start=watch.pending_since,
            limit=threshold,
            peak=value,
            measured=measured,
            predicted=predicted,
            saturated=saturated,
            detail=detail,
        )
        watch.incident = opened
        self.incidents.append(opened)
        return [Transition(time, dataclasses.replace(opened), opened=True)]

    def _stale(
        self, rule: Rule, subject: str, now: float, age: float, timeout: float
    ) -> list[Transition]:
        watch = self._watches.setdefault((rule, subject), _Watch())
        if watch.incident is not None:
            watch.last_time = now
            watch.incident.peak = max(watch.incident.peak, age)
            return []
        if age <= timeout:
            return []
        return self._step(rule, subject, now, age, timeout)

    def _refresh(self, rule: Rule, subject: str, time: float) -> list[Transition]:
        watch = self._watches.get((rule, subject))
        if watch is None or watch.incident is None:
            return []
        return [self._close(watch, watch.incident, time)]

    @staticmethod
    def _close(watch: _Watch, incident: Incident, time: float, cause: str = "") -> Transition:
        incident.end, incident.cause = time, cause
        closed = dataclasses.replace(incident)
        watch.incident = None
        watch.pending_since = None
        return Transition(time, closed, opened=False, cause=cause)

    def _end(self, watch: _Watch, cause: str) -> Transition:
        """Close ``watch``'s incident at its latest input, for ``cause``."""
        assert watch.incident is not None
        end = max(watch.incident.start, watch.last_time or watch.incident.start)
        return self._close(watch, watch.incident, end, cause)


def _ratio(force: float, predicted: float | None) -> float | None:
    """Measured / predicted where the relative rule applies: a prediction above 0 N and a
    finite ratio (a force so large that the ratio overflows is the absolute limit's).
    """
    if predicted is None or not predicted > 0.0:
        return None
    ratio = force / predicted
    return ratio if math.isfinite(ratio) else None
