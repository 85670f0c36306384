"""What the supervisor says about overloads: one report per transition (for the event topic,
the log and the viewer) and the overload status of ``/diagnostics``. Pure formatting.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from pipe_conveyor_monitor.core.levels import HealthReport, Level, rolled_up
from pipe_conveyor_monitor.detection.numbers import fixed
from pipe_conveyor_monitor.detection.overload import (
    AUTO_TOLERANCE,
    DetectionLimits,
    Incident,
    Transition,
)

__all__ = [
    "TransitionReport",
    "incident_record",
    "incident_state",
    "overload_report",
    "transition_report",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class TransitionReport:
    """One incident opened or cleared.

    ``part``: ``<rule> on <subject>``; ``report.level``: the rule's level when it opens, OK
    when it closes; ``report.message``: the line to log; ``report.values``: rule, subject,
    state (opened, cleared, or ended when detection closed it for a cause), times (s) and the
    values at the peak, as text.
    """

    part: str
    opened: bool
    rule_level: Level
    report: HealthReport


def _number(value: float | None, digits: int = 6) -> str:
    return "" if value is None else f"{value:.{digits}g}"


def transition_report(transition: Transition) -> TransitionReport:
    """The report of one transition."""
    incident = transition.incident
    lasted = fixed((incident.end or transition.time) - incident.start, 2)
    if transition.opened:
        state, message = "opened", f"opened: {incident.describe()}"
    elif transition.cause:
        state = "ended"
        message = f"ended ({transition.cause}) after {lasted} s (peak: {incident.describe()})"
    else:
        state, message = "cleared", f"cleared after {lasted} s (peak: {incident.describe()})"
    values = {
        "rule": incident.rule.value,
        "subject": incident.subject,
        "state": state,
        "time_s": f"{transition.time:.6f}",
        "start_s": f"{incident.start:.6f}",
        "end_s": "" if incident.end is None else f"{incident.end:.6f}",
        "peak": _number(incident.peak),
        "limit": _number(incident.limit),
        "measured_force_n": _number(incident.measured),
        "predicted_force_n": _number(incident.predicted),
        "saturated": str(incident.saturated).lower(),
    }
    if incident.detail:
        values["detail"] = incident.detail
    if incident.measured is not None and incident.predicted:
        ratio = incident.measured / incident.predicted
        values["ratio"] = _number(ratio, 4) if math.isfinite(ratio) else ""
    return TransitionReport(
        part=f"{incident.rule.value} on {incident.subject}",
        opened=transition.opened,
        rule_level=incident.level,
        report=HealthReport(
            level=incident.level if transition.opened else Level.OK,
            message=message,
            values=values,
        ),
    )


def incident_state(incident: Incident) -> str:
    """``open``; ``cleared`` (the value fell back); or ``ended`` (detection ended it)."""
    if incident.end is None:
        return "open"
    return "ended" if incident.cause else "cleared"


def incident_record(incident: Incident) -> dict[str, object]:
    """An incident as plain values (s, N, 1; None where it does not apply), for files."""
    return {
        "rule": incident.rule.value,
        "level": incident.level.name,
        "subject": incident.subject,
        "start_s": incident.start,
        "end_s": incident.end,
        "state": incident_state(incident),
        "cause": incident.cause,
        "peak": incident.peak,
        "limit": incident.limit,
        "measured_force_n": incident.measured,
        "predicted_force_n": incident.predicted,
        "saturated": incident.saturated,
        "detail": incident.detail,
        "description": incident.describe(),
    }


def _tolerance_text(limits: DetectionLimits, tolerance: float, interval: float | None) -> str:
    """The relative rule's tolerance in use, and for ``auto`` whence."""
    if not isinstance(limits.prediction_tolerance, str):
        return f"{tolerance:g}"
    if interval is None:
        return f"{AUTO_TOLERANCE}: {tolerance:g} (the floor: no interval heard)"
    if interval < tolerance:
        return f"{AUTO_TOLERANCE}: {tolerance:g} (the floor, above the interval {interval:.3g})"
    return f"{AUTO_TOLERANCE}: {tolerance:.3g} (a measurement's 95 % interval)"


def overload_report(
    open_incidents: list[Incident],
    *,
    level: Level,
    incident_count: int,
    limits: DetectionLimits,
    predicted: float | None,
    measured: Mapping[str, float],
    tolerance: float,
    interval: float | None,
) -> HealthReport:
    """The overload status: ``level`` (detection's parts rolled up), every open incident in
    words, the counts, which parts are stale, the newest forces (N), each gauge's level (its
    open incidents rolled up, ``level.<gauge>``) and the force thresholds: the relative
    rule's ``tolerance`` in use, and for ``auto`` where it comes from (``interval``: the
    share of a measurement's interval heard, None: none).
    """
    stale = sorted({i.subject for i in open_incidents if i.level is Level.STALE})
    values = {
        "open_incidents": str(len(open_incidents)),
        "incidents": str(incident_count),
        "stale": ", ".join(stale) or "none",
        "predicted_force_n": "none" if predicted is None else _number(predicted),
        "absolute_limit_n": f"{limits.absolute_limit:g}",
        "prediction_tolerance": _tolerance_text(limits, tolerance, interval),
    } | {f"measured_force_n.{gauge}": _number(force) for gauge, force in measured.items()}
    for gauge in measured:
        gauge_level = rolled_up(i.level for i in open_incidents if i.subject == gauge)
        values[f"level.{gauge}"] = gauge_level.name
    return HealthReport(
        level=level,
        message="; ".join(i.describe() for i in open_incidents) or "no overload",
        values=values,
    )
