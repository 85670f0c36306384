"""``--start``/``--end`` of the review tools: seconds from the start of a recording, or an
ISO 8601 time (local time when it has no zone).
"""

from __future__ import annotations

import datetime

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = ["time_argument"]


def time_argument(text: str | None, origin_ns: int) -> int | None:
    """The time (ns since the epoch) ``text`` names, None for None.

    Raises:
        ToolInputError: neither a number of seconds nor an ISO time.
    """
    if text is None:
        return None
    try:
        return origin_ns + round(float(text) * NS_PER_S)
    except ValueError:
        pass
    try:
        when = datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise ToolInputError(f"{text!r} is neither seconds nor an ISO time") from None
    if when.tzinfo is None:
        when = when.astimezone()
    return round(when.timestamp() * NS_PER_S)
