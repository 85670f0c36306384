"""Numbers in logs and diagnostics, in a bounded width whatever the value."""

from __future__ import annotations

import math

__all__ = ["LARGE", "fixed"]

LARGE = 1.0e6
"""From this magnitude on, values are shown in scientific notation."""


def fixed(value: float, decimals: int = 1) -> str:
    """``value`` with ``decimals`` decimals (e.g. "94.0"), or "1.000e+308" style from
    |value| >= 1e6 on, so that no value prints wider than about 12 characters.
    """
    if not math.isfinite(value):
        return str(value)
    if abs(value) >= LARGE:
        return f"{value:.3e}"
    return f"{value:.{decimals}f}"
