"""Health levels, numbered as diagnostic_msgs/DiagnosticStatus numbers them, a report, and
the one rule by which several parts' levels make one.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Iterable

__all__ = ["HealthReport", "Level", "held_worst", "rolled_up"]


class Level(enum.IntEnum):
    """DiagnosticStatus's byte values. The numbers are not an order of severity: STALE (3)
    says nothing is known, which is no worse than an ERROR (2); combine levels with
    :func:`rolled_up` or :func:`held_worst`, never with ``max``.
    """

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


def rolled_up(levels: Iterable[Level]) -> Level:
    """The level of a group of parts, as ros/diagnostics' aggregator rolls it up: the worst
    of OK < WARN < ERROR over the live parts; STALE only when every part is stale; a stale
    part among live ones makes the group at least WARN. A group of no parts is OK.
    """
    parts = list(levels)
    live = [level for level in parts if level is not Level.STALE]
    if not parts:
        return Level.OK
    if not live:
        return Level.STALE
    worst = max(live)
    return max(worst, Level.WARN) if len(live) < len(parts) else worst


HOLD_SEVERITY = {Level.OK: 0, Level.WARN: 1, Level.STALE: 2, Level.ERROR: 3}
"""Severity of a level seen at some time in a hold window: an ERROR outranks everything, a
stale value outranks a warning (nothing is watched), OK nothing."""


def held_worst(levels: Iterable[Level]) -> Level:
    """The most severe of levels seen over a time (:data:`HOLD_SEVERITY`); OK for none."""
    return max(levels, key=HOLD_SEVERITY.__getitem__, default=Level.OK)


@dataclasses.dataclass(frozen=True, kw_only=True)
class HealthReport:
    """Level, one-line message and key/value details for a DiagnosticStatus."""

    level: Level
    message: str
    values: dict[str, str]
