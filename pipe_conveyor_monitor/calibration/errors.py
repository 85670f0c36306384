"""The calibration inputs' error."""

from __future__ import annotations

__all__ = ["CalibrationInputError"]


class CalibrationInputError(Exception):
    """Measured points cannot be used; the message names the file (and line) and why."""
