"""Scenario files: what the feed does and what happens at the gauges, on one timeline.

Shared by the simulated rig (the events) and the ``monitor`` demo (the feed). YAML, SI
units, times in s from the start of the run::

    duration: 40.0                 # s; the run ends here
    feed:                          # piecewise constant: each step holds until the next
      - {time: 0.0, particle_size: 0.03, mass_flow: 111.0}     # m, kg/s
      - {time: 20.0, particle_size: 0.08, mass_flow: 150.0}
    events:                        # what the gauges see; gauges: indices, omitted = all
      - {kind: lump, start: 12.0, duration: 1.5, force: 40.0, gauges: [0]}  # + N
      - {kind: surge, start: 25.0, duration: 3.0, factor: 1.6}              # x force
      - {kind: dropout, start: 30.0, duration: 0.5}   # no samples at all (acquisition lost)
      - {kind: nan_burst, start: 32.0, duration: 0.2, gauges: [0]}  # converter gives NaN
      - {kind: saturation, start: 34.0, duration: 0.3, gauges: [0]}  # reads full scale
      # a station's (the rig with forming forces, physics/idler_ring.py):
      - {kind: overlap_rotation, start: 40.0, duration: 600.0, rate: 8.7e-4}  # rad/s
      - {kind: misset_roller, start: 50.0, duration: 60.0, force: 15.0, gauges: [1]}  # N
      - {kind: eccentric_fill, start: 60.0, duration: 30.0, factor: 0.3, angle: 3.14}
      - {kind: zero_drift, start: 70.0, duration: 3600.0, rate: 1.0e-9, gauges: [2]}  # 1/s

A lump is a force the feed measurement does not explain (an oversize lump wedged at the
gauge); a surge scales the force (a slug of material the flow meter averages away). The
overlap turns at ``rate`` while the event lasts and stays where it got to; a misset roller
presses ``force`` more and the one opposite that much less while it lasts; an eccentric fill
puts ``factor`` more of the material towards ``angle`` (rad); a gauge's zero drifts at
``rate`` (strain per s) while the event lasts and stays where it got to.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.acquisition.errors import ScenarioError
from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml

__all__ = ["EventKind", "FeedStep", "RigEvent", "Scenario", "load_scenario"]


class EventKind(enum.Enum):
    """What an event does to the simulated gauges."""

    LUMP = "lump"
    SURGE = "surge"
    DROPOUT = "dropout"
    NAN_BURST = "nan_burst"
    SATURATION = "saturation"
    OVERLAP_ROTATION = "overlap_rotation"
    MISSET_ROLLER = "misset_roller"
    ECCENTRIC_FILL = "eccentric_fill"
    ZERO_DRIFT = "zero_drift"

    @property
    def needs_station(self) -> bool:
        """Whether the event acts on a station's ring of rollers."""
        return self in STATION_EVENTS


STATION_EVENTS = frozenset(
    {EventKind.OVERLAP_ROTATION, EventKind.MISSET_ROLLER, EventKind.ECCENTRIC_FILL}
)


@dataclasses.dataclass(frozen=True, kw_only=True)
class FeedStep:
    """From ``time`` (s) on, the feed has this particle size (m) and mass flow (kg/s)."""

    time: float
    particle_size: float
    mass_flow: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class RigEvent:
    """An event from ``start`` for ``duration`` (s) on ``gauges`` (None: every gauge).

    ``magnitude``: the added force (N) of a lump or a misset roller, the factor of a surge
    or an eccentric fill (1), the rate of an overlap's rotation (rad/s) or of a zero's drift
    (1/s); ``angle``: an eccentric fill's direction (rad).
    """

    kind: EventKind
    start: float
    duration: float
    gauges: tuple[int, ...] | None = None
    magnitude: float = 0.0
    angle: float = 0.0

    def elapsed(self, times_s: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Time into the event at each of the times (s): 0 before, its duration after."""
        return np.clip(times_s - self.start, 0.0, self.duration)

    def active(self, times_s: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Which of the times (s from the start) fall inside the event."""
        return (times_s >= self.start) & (times_s < self.start + self.duration)

    def columns(self, channels: int) -> npt.NDArray[np.intp]:
        """The gauge columns the event touches."""
        if self.gauges is None:
            return np.arange(channels)
        return np.asarray(self.gauges, dtype=np.intp)

    def cells(
        self, times_s: npt.NDArray[np.float64], channels: int
    ) -> tuple[npt.NDArray[np.intp], ...]:
        """Index of the (row, gauge) cells the event touches in a block at ``times_s``."""
        return np.ix_(np.flatnonzero(self.active(times_s)), self.columns(channels))


@dataclasses.dataclass(frozen=True, kw_only=True)
class Scenario:
    """A run: its duration (s), the feed schedule and the gauge events."""

    duration: float
    feed: tuple[FeedStep, ...] = ()
    events: tuple[RigEvent, ...] = ()

    def feed_at(self, time_s: float) -> FeedStep | None:
        """The feed step in force at ``time_s``; None before the first step."""
        current = None
        for step in self.feed:
            if step.time <= time_s:
                current = step
        return current

    def of_kind(self, kind: EventKind) -> list[RigEvent]:
        """The events of one kind."""
        return [event for event in self.events if event.kind is kind]


_MAGNITUDE_KEY = {
    EventKind.LUMP: "force",
    EventKind.SURGE: "factor",
    EventKind.OVERLAP_ROTATION: "rate",
    EventKind.MISSET_ROLLER: "force",
    EventKind.ECCENTRIC_FILL: "factor",
    EventKind.ZERO_DRIFT: "rate",
}
_ANGLE_KINDS = {EventKind.ECCENTRIC_FILL}


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file.

    Raises:
        ScenarioError: the file is missing, not YAML, or an entry is wrong (named in the message).
    """
    try:
        document = load_yaml(path)
    except ConfigFileError as error:
        raise ScenarioError(str(error)) from None
    try:
        return scenario_from_mapping(document)
    except ScenarioError as error:
        raise ScenarioError(f"{path}: {error}") from error


def scenario_from_mapping(document: Any) -> Scenario:  # noqa: ANN401 (parsed YAML)
    """A :class:`Scenario` from parsed YAML; raises :class:`ScenarioError`."""
    if not isinstance(document, Mapping):
        raise ScenarioError("a scenario is a mapping with duration, feed and events")
    unknown = set(document) - {"duration", "feed", "events"}
    if unknown:
        raise ScenarioError(f"unknown key(s) {sorted(unknown)}")
    duration = _number(document, "duration", "scenario", low=0.0, open_low=True)
    feed = tuple(
        _feed_step(entry, f"feed[{i}]") for i, entry in enumerate(document.get("feed") or [])
    )
    times = [step.time for step in feed]
    if times != sorted(times):
        raise ScenarioError(f"feed steps must be in time order, got times {times}")
    events = tuple(
        _event(entry, f"events[{i}]") for i, entry in enumerate(document.get("events") or [])
    )
    return Scenario(duration=duration, feed=feed, events=events)


def _feed_step(entry: Any, where: str) -> FeedStep:  # noqa: ANN401
    _require_mapping(entry, where, {"time", "particle_size", "mass_flow"})
    return FeedStep(
        time=_number(entry, "time", where, low=0.0),
        particle_size=_number(entry, "particle_size", where, low=0.0, open_low=True),
        mass_flow=_number(entry, "mass_flow", where, low=0.0),
    )


def _event(entry: Any, where: str) -> RigEvent:  # noqa: ANN401
    if not isinstance(entry, Mapping) or "kind" not in entry:
        raise ScenarioError(f"{where}: an event is a mapping with a kind")
    try:
        kind = EventKind(entry["kind"])
    except ValueError:
        kinds = ", ".join(k.value for k in EventKind)
        raise ScenarioError(f"{where}: kind {entry['kind']!r} is not one of {kinds}") from None
    magnitude_key = _MAGNITUDE_KEY.get(kind)
    required = {"kind", "start", "duration"} | ({magnitude_key} if magnitude_key else set())
    required |= {"angle"} if kind in _ANGLE_KINDS else set()
    _require_mapping(entry, where, required, allowed=required | {"gauges"})
    gauges = entry.get("gauges")
    if gauges is not None and (
        not isinstance(gauges, list)
        or not all(isinstance(g, int) and not isinstance(g, bool) and g >= 0 for g in gauges)
    ):
        raise ScenarioError(f"{where}: gauges must be a list of indices >= 0, got {gauges!r}")
    return RigEvent(
        kind=kind,
        start=_number(entry, "start", where, low=0.0),
        duration=_number(entry, "duration", where, low=0.0, open_low=True),
        gauges=None if gauges is None else tuple(gauges),
        magnitude=0.0 if magnitude_key is None else _number(entry, magnitude_key, where),
        angle=_number(entry, "angle", where) if kind in _ANGLE_KINDS else 0.0,
    )


def _require_mapping(
    entry: Any,  # noqa: ANN401
    where: str,
    required: set[str],
    *,
    allowed: set[str] | None = None,
) -> None:
    if not isinstance(entry, Mapping):
        raise ScenarioError(f"{where}: expected a mapping, got {entry!r}")
    missing = required - set(entry)
    extra = set(entry) - (allowed if allowed is not None else required)
    problems = [f"missing {sorted(missing)}"] if missing else []
    problems += [f"unknown key(s) {sorted(extra)}"] if extra else []
    if problems:
        raise ScenarioError(f"{where}: {'; '.join(problems)}")


def _number(
    entry: Mapping[str, Any],
    key: str,
    where: str,
    *,
    low: float = -math.inf,
    open_low: bool = False,
) -> float:
    value = entry.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ScenarioError(f"{where}: {key} must be a finite number, got {value!r}")
    if value < low or (open_low and value == low):
        bound = ">" if open_low else ">="
        raise ScenarioError(f"{where}: {key} must be {bound} {low:g}, got {value!r}")
    return float(value)
