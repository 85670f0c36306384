"""Overload detection: measured lateral force against the prediction and the limits.

Pure: times are handed in (s; the node hands in ROS time, so ``use_sim_time`` and playback
work). Each rule watches one value of one subject (a gauge, the feed, the prediction):

- ``absolute_limit`` (ERROR, at once): measured force (N) above ``absolute_limit``;
- ``exceeds_prediction`` (WARN, after ``debounce``): measured / predicted above
  1 + ``prediction_tolerance``;
- ``overfeed`` (WARN, at once): fill ratio above ``fill_ratio_limit``;
- ``oversize`` (WARN, at once): particle size (m) above ``max_lump_size``;
- ``stale_measurement``, ``stale_prediction`` (STALE, at once): no input for longer than
  ``stale_timeout`` (s).

A firing rule stays open until its value falls below the threshold less ``hysteresis`` (a
fraction of the threshold; staleness clears on the next input). The force rules run on the
measurement's stamps (acquisition time), the feed rules on arrival times, staleness on
:meth:`OverloadDetector.tick`'s clock. Every opening and clearing is a :class:`Transition`
of an :class:`Incident` with its start, end and peak values.
"""

from __future__ import annotations

import dataclasses
import enum

from pipe_conveyor_monitor.detection.levels import Level

__all__ = ["DetectionLimits", "Incident", "OverloadDetector", "Rule", "Transition"]

BEFORE_FIRST_MEASUREMENT = "measurement"
"""The subject of staleness before any gauge has been heard of."""


class Rule(enum.Enum):
    """What fired, with the level it fires at."""

    ABSOLUTE_LIMIT = "absolute_limit"
    EXCEEDS_PREDICTION = "exceeds_prediction"
    OVERFEED = "overfeed"
    OVERSIZE = "oversize"
    STALE_MEASUREMENT = "stale_measurement"
    STALE_PREDICTION = "stale_prediction"

    @property
    def level(self) -> Level:
        """ERROR for the absolute limit, STALE for silence, WARN otherwise."""
        if self is Rule.ABSOLUTE_LIMIT:
            return Level.ERROR
        if self in (Rule.STALE_MEASUREMENT, Rule.STALE_PREDICTION):
            return Level.STALE
        return Level.WARN


@dataclasses.dataclass(frozen=True, kw_only=True)
class DetectionLimits:
    """Thresholds: force (N), tolerance over the prediction (1; above the model's known
    error, 3.2 % on the study's DEM table and 13 % between the DEM and the rig), debounce (s),
    fill ratio (1), lump size (m), silence (s), clearing hysteresis (share of a threshold).
    """

    absolute_limit: float = 150.0
    prediction_tolerance: float = 0.2
    debounce: float = 0.5
    fill_ratio_limit: float = 0.75
    max_lump_size: float = 0.05
    stale_timeout: float = 2.0
    hysteresis: float = 0.05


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

    @property
    def level(self) -> Level:
        """The rule's level."""
        return self.rule.level

    def describe(self) -> str:
        """One line for logs and diagnostics."""
        return f"{self.rule.value} on {self.subject}: {self._what()}"

    def _what(self) -> str:
        match self.rule:
            case Rule.ABSOLUTE_LIMIT:
                return f"measured {self.peak:.1f} N above the limit {self.limit:g} N"
            case Rule.EXCEEDS_PREDICTION:
                return (
                    f"measured {self.measured or 0.0:.1f} N is {self.peak:.2f} x the predicted "
                    f"{self.predicted or 0.0:.1f} N (limit {self.limit:.2f} x)"
                )
            case Rule.OVERFEED:
                return f"fill ratio {self.peak:.3f} above the limit {self.limit:g}"
            case Rule.OVERSIZE:
                return f"particle size {self.peak * 1e3:.0f} mm above {self.limit * 1e3:.0f} mm"
            case Rule.STALE_MEASUREMENT:
                return f"no measured force for {self.peak:.1f} s"
            case Rule.STALE_PREDICTION:
                return f"no prediction for {self.peak:.1f} s"


@dataclasses.dataclass(frozen=True)
class Transition:
    """An incident opened (``opened``) or cleared, at ``time`` (s); ``incident`` is a copy."""

    time: float
    incident: Incident
    opened: bool


@dataclasses.dataclass
class _Watch:
    """The state of one rule on one subject."""

    pending_since: float | None = None
    incident: Incident | None = None


class OverloadDetector:
    """Feeds each input to its rules and returns the transitions it causes."""

    def __init__(self, limits: DetectionLimits, start_time: float) -> None:
        self.limits = limits
        self._watches: dict[tuple[Rule, str], _Watch] = {}
        self._predicted: float | None = None
        self._last_measurement: dict[str, float] = {}
        self._last_prediction: float = start_time
        self._start_time = start_time
        self.incidents: list[Incident] = []
        """Every incident so far, open and cleared, in opening order."""

    # --- inputs ------------------------------------------------------------------------

    def measure(self, gauge: str, force: float, stamp: float, arrival: float) -> list[Transition]:
        """A measured force (N) of ``gauge`` acquired at ``stamp`` and received at ``arrival``."""
        self._last_measurement[gauge] = arrival
        limits = self.limits
        transitions = self._step(
            Rule.ABSOLUTE_LIMIT,
            gauge,
            stamp,
            force,
            limits.absolute_limit,
            debounce=0.0,
            measured=force,
            predicted=self._predicted,
        )
        if self._predicted is not None and self._predicted > 0.0:
            transitions += self._step(
                Rule.EXCEEDS_PREDICTION,
                gauge,
                stamp,
                force / self._predicted,
                1.0 + limits.prediction_tolerance,
                debounce=limits.debounce,
                measured=force,
                predicted=self._predicted,
            )
        transitions += self._refresh(Rule.STALE_MEASUREMENT, BEFORE_FIRST_MEASUREMENT, arrival)
        return transitions + self._refresh(Rule.STALE_MEASUREMENT, gauge, arrival)

    def predict(self, force: float, arrival: float) -> list[Transition]:
        """A predicted force (N) received at ``arrival``."""
        self._predicted = force
        self._last_prediction = arrival
        return self._refresh(Rule.STALE_PREDICTION, "prediction", arrival)

    def fill_ratio(self, value: float, arrival: float) -> list[Transition]:
        """The feed's fill ratio (1), received at ``arrival``."""
        return self._step(Rule.OVERFEED, "feed", arrival, value, self.limits.fill_ratio_limit)

    def particle_size(self, value: float, arrival: float) -> list[Transition]:
        """The feed's particle size (m), received at ``arrival``."""
        return self._step(Rule.OVERSIZE, "feed", arrival, value, self.limits.max_lump_size)

    def tick(self, now: float) -> list[Transition]:
        """Staleness at ``now`` (s): of each gauge seen (or of any measurement, before the
        first) and of the prediction.
        """
        timeout = self.limits.stale_timeout
        transitions: list[Transition] = []
        arrivals = self._last_measurement or {BEFORE_FIRST_MEASUREMENT: self._start_time}
        for gauge, arrival in arrivals.items():
            transitions += self._stale(Rule.STALE_MEASUREMENT, gauge, now, now - arrival, timeout)
        age = now - self._last_prediction
        return transitions + self._stale(Rule.STALE_PREDICTION, "prediction", now, age, timeout)

    # --- state ------------------------------------------------------------------------

    def open_incidents(self) -> list[Incident]:
        """The incidents not cleared yet."""
        return [w.incident for w in self._watches.values() if w.incident is not None]

    def level(self) -> Level:
        """The worst level of the open incidents (OK when none)."""
        return max((i.level for i in self.open_incidents()), default=Level.OK)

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
    ) -> list[Transition]:
        watch = self._watches.setdefault((rule, subject), _Watch())
        incident = watch.incident
        if incident is not None:
            if value > incident.peak:
                incident.peak, incident.measured, incident.predicted = value, measured, predicted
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
        opened = Incident(
            rule=rule,
            subject=subject,
            start=watch.pending_since,
            limit=threshold,
            peak=value,
            measured=measured,
            predicted=predicted,
        )
        watch.incident = opened
        self.incidents.append(opened)
        return [Transition(time, dataclasses.replace(opened), opened=True)]

    def _stale(
        self, rule: Rule, subject: str, now: float, age: float, timeout: float
    ) -> list[Transition]:
        watch = self._watches.setdefault((rule, subject), _Watch())
        if watch.incident is not None:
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
    def _close(watch: _Watch, incident: Incident, time: float) -> Transition:
        incident.end = time
        closed = dataclasses.replace(incident)
        watch.incident = None
        watch.pending_since = None
        return Transition(time, closed, opened=False)
