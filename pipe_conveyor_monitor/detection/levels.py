"""Health levels, numbered as diagnostic_msgs/DiagnosticStatus numbers them."""

from __future__ import annotations

import enum

__all__ = ["Level"]


class Level(enum.IntEnum):
    """OK < WARN < ERROR < STALE, with DiagnosticStatus's byte values."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3
