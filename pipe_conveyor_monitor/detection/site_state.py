"""A site's conveyors as its control room sees them: per conveyor, the statuses its nodes
publish on ``/diagnostics``, rolled up as the aggregator rolls them up, with its
supervisor's overload counts; STALE once the conveyor has been silent for
``stale_after_s``, or its supervisor has (never heard, or silent while its other nodes
still talk: nothing judges its overloads then), except that a conveyor last heard in ERROR
stays ERROR (an error that stops reporting has not gone away); the site is every conveyor
rolled up.

A conveyor is a namespace (``/conveyor_1``): a status belongs to the conveyor of the node
that published it, whose name the status carries (``/conveyor_1/supervisor: overload``).
Its supervisor's overload events (transient local: a site that restarts gets the last ones
again at once) are counted and the newest kept.

A conveyor's gauges are those its nodes report a ``gauge <frame>`` status for, or its
supervisor a force for: each with its force (the supervisor's, else the strain sensor's
latest, N) and its level, the sensor's status and the supervisor's rules on it rolled up, so
that an overloaded gauge is never shown better than its rules say; a silent conveyor's
gauges are stale with it (ERROR stays ERROR).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

from pipe_conveyor_monitor.core.levels import HealthReport, Level, rolled_up
from pipe_conveyor_monitor.detection.numbers import fixed

__all__ = ["ConveyorView", "GaugeView", "SiteSnapshot", "SiteState", "conveyor_of"]

MAX_CONVEYORS = 256
"""More namespaces than a site has conveyors: statuses of further ones are not kept."""
MAX_STATUSES = 256
"""Statuses kept per conveyor (its nodes' parts)."""
OVERLOAD_PART = "supervisor: overload"
GAUGE_PART = "gauge "


@dataclasses.dataclass(frozen=True)
class GaugeView:
    """One gauge of a conveyor now: its force (N; None: not known) and level."""

    force_n: float | None
    level: Level


def conveyor_of(status_name: str) -> str | None:
    """The namespace of the node that published a status named ``/<ns>/<node>: <part>``
    (None: not a node's status, or a node at the root, which no conveyor owns).
    """
    node, separator, _ = status_name.partition(": ")
    if not separator or not node.startswith("/"):
        return None
    namespace = node.rsplit("/", 1)[0]
    return namespace or None


@dataclasses.dataclass(frozen=True)
class ConveyorView:
    """One conveyor now: its level and why, its statuses' levels by name, its supervisor's
    open and total incidents and newest prediction (N; None: not heard), how many status
    messages came (its heartbeat), and when it was last heard (s; None: never).
    """

    name: str
    level: Level
    message: str
    statuses: dict[str, Level]
    open_incidents: int | None
    incident_count: int | None
    predicted_force_n: float | None
    heartbeat: int
    last_heard_s: float | None
    events: int = 0
    """Overload events of its supervisor heard (the last ones again after a restart)."""
    last_event: str = ""
    """The newest of them, in its words."""
    gauges: dict[str, GaugeView] = dataclasses.field(default_factory=dict)
    """Its gauges by frame id."""


@dataclasses.dataclass(frozen=True)
class SiteSnapshot:
    """The site now, as SCADA is shown it: its level and why, and every conveyor."""

    level: Level
    message: str
    conveyors: Sequence[ConveyorView]


@dataclasses.dataclass
class _Conveyor:
    statuses: dict[str, HealthReport] = dataclasses.field(default_factory=dict)
    heartbeat: int = 0
    last_heard_s: float | None = None
    supervisor_heard_s: float | None = None
    events: int = 0
    last_event: str = ""


class SiteState:
    """Every conveyor heard, or expected; their views and the site's roll-up."""

    def __init__(self, stale_after_s: float, expected: tuple[str, ...] = ()) -> None:
        self.stale_after_s = stale_after_s
        self._conveyors: dict[str, _Conveyor] = {name: _Conveyor() for name in expected}

    def expect(self, conveyor: str) -> None:
        """``conveyor`` is part of the site (found in the graph), heard or not."""
        if len(self._conveyors) < MAX_CONVEYORS:
            self._conveyors.setdefault(conveyor, _Conveyor())

    def take(self, status_name: str, report: HealthReport, now_s: float) -> bool:
        """A status from ``/diagnostics`` received at ``now_s``; whether it is a conveyor's."""
        conveyor = conveyor_of(status_name)
        if conveyor is None:
            return False
        self.expect(conveyor)
        state = self._conveyors.get(conveyor)
        if state is None:
            return False
        if status_name in state.statuses or len(state.statuses) < MAX_STATUSES:
            state.statuses[status_name] = report
        state.heartbeat += 1
        state.last_heard_s = now_s
        if status_name == f"{conveyor}/{OVERLOAD_PART}":
            state.supervisor_heard_s = now_s
        return True

    def take_event(self, conveyor: str, message: str) -> None:
        """An overload event of ``conveyor``'s supervisor (an incident opened or closed)."""
        state = self._conveyors.get(conveyor)
        if state is not None:
            state.events += 1
            state.last_event = message

    def views(self, now_s: float) -> list[ConveyorView]:
        """Every conveyor now, by name."""
        return [self._view(name, state, now_s) for name, state in sorted(self._conveyors.items())]

    def site_level(self, now_s: float) -> Level:
        """The conveyors rolled up (no conveyor: STALE, nothing is watched)."""
        views = self.views(now_s)
        return rolled_up(v.level for v in views) if views else Level.STALE

    def _view(self, name: str, state: _Conveyor, now_s: float) -> ConveyorView:
        live = rolled_up(report.level for report in state.statuses.values())
        worst = [
            f"{status}: {report.message}"
            for status, report in state.statuses.items()
            if report.level is live and live is not Level.OK
        ]
        silent = state.last_heard_s is None or now_s - state.last_heard_s > self.stale_after_s
        unjudged = "" if silent else _unjudged(state, now_s, self.stale_after_s)
        if state.last_heard_s is None:
            level, message = Level.STALE, "never heard"
        elif silent:
            silence = f"silent for {fixed(now_s - state.last_heard_s, 1)} s"
            level = Level.ERROR if live is Level.ERROR else Level.STALE
            message = f"{silence}; last heard in {live.name}" + (f": {worst[0]}" if worst else "")
        elif unjudged:
            level = Level.ERROR if live is Level.ERROR else Level.STALE
            message = "; ".join([unjudged, *worst])
        else:
            level, message = live, "; ".join(worst) or "every status OK"
        overload = state.statuses.get(f"{name}/{OVERLOAD_PART}")
        values: Mapping[str, str] = overload.values if overload else {}
        return ConveyorView(
            name=name,
            level=level,
            message=message,
            statuses={status: report.level for status, report in state.statuses.items()},
            open_incidents=_whole(values.get("open_incidents")),
            incident_count=_whole(values.get("incidents")),
            predicted_force_n=_number(values.get("predicted_force_n")),
            heartbeat=state.heartbeat,
            last_heard_s=state.last_heard_s,
            events=state.events,
            last_event=state.last_event,
            gauges=_gauges(name, state.statuses, values, silent=silent or bool(unjudged)),
        )


def _gauges(
    conveyor: str,
    statuses: Mapping[str, HealthReport],
    overload: Mapping[str, str],
    *,
    silent: bool,
) -> dict[str, GaugeView]:
    """A conveyor's gauges from its statuses (see the module's docstring)."""
    sensed: dict[str, HealthReport] = {}
    for status, status_report in statuses.items():
        _, _, part = status.removeprefix(conveyor).partition(": ")
        if part.startswith(GAUGE_PART):
            sensed[part.removeprefix(GAUGE_PART)] = status_report
    measured = {
        key.removeprefix("measured_force_n."): _number(text)
        for key, text in overload.items()
        if key.startswith("measured_force_n.")
    }
    gauges = {}
    for gauge in sorted(sensed.keys() | measured.keys()):
        report = sensed.get(gauge)
        levels = [report.level] if report else []
        rules = overload.get(f"level.{gauge}", "")
        if rules in Level.__members__:
            levels.append(Level[rules])
        level = rolled_up(levels) if levels else Level.STALE
        if silent:
            level = Level.ERROR if level is Level.ERROR else Level.STALE
        force = measured.get(gauge)
        if force is None and report is not None:
            force = _number(report.values.get("latest_force_n"))
        gauges[gauge] = GaugeView(force_n=force, level=level)
    return gauges


def _unjudged(state: _Conveyor, now_s: float, stale_after_s: float) -> str:
    """Why nothing judges the overloads of a conveyor heard (its supervisor never heard, or
    silent for longer than ``stale_after_s``), or "" if its supervisor is live.
    """
    if state.supervisor_heard_s is None:
        return "its supervisor never heard: nothing judges its overloads"
    silence = now_s - state.supervisor_heard_s
    if silence > stale_after_s:
        return f"its supervisor silent for {fixed(silence, 1)} s: nothing judges its overloads"
    return ""


def _whole(text: str | None) -> int | None:
    return int(text) if text is not None and text.isdigit() else None


def _number(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None
