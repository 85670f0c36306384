"""Health levels, numbered as diagnostic_msgs/DiagnosticStatus numbers them, and a report."""

from __future__ import annotations

import dataclasses
import enum

__all__ = ["HealthReport", "Level"]


class Level(enum.IntEnum):
    """OK < WARN < ERROR < STALE, with DiagnosticStatus's byte values."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclasses.dataclass(frozen=True, kw_only=True)
class HealthReport:
    """Level, one-line message and key/value details for a DiagnosticStatus."""

    level: Level
    message: str
    values: dict[str, str]
