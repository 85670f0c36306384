"""The recorder's failure state: why writing fails, since when, and when to try again,
backing off from ``retry_period_s`` doubling to ``max_retry_period_s``.
"""

from __future__ import annotations

import datetime

from pipe_conveyor_monitor.core.units import NS_PER_S, seconds

__all__ = ["WriteFailures"]


class WriteFailures:
    """Failures of writing, one after another until a write works again (times in ns)."""

    def __init__(self, retry_period_s: float, max_retry_period_s: float) -> None:
        self._retry_period_s = retry_period_s
        self._max_retry_period_s = max_retry_period_s
        self._backoff_s = retry_period_s
        self._since = ""
        self.message: str | None = None
        """The failure as the status says it (None: no failure)."""
        self.retry_at_ns: int | None = None

    @property
    def failing(self) -> bool:
        return self.message is not None

    def may_try(self, now_ns: int) -> bool:
        """Whether an attempt is due (always, but while backing off)."""
        return self.retry_at_ns is None or now_ns >= self.retry_at_ns

    def fail(self, reason: str, now_ns: int) -> None:
        """A write failed for ``reason``: the next attempt waits the backoff, doubled after
        each failure in a row.
        """
        if self.message is None:
            since = datetime.datetime.fromtimestamp(seconds(now_ns), tz=datetime.UTC)
            self._since = f"{since:%Y-%m-%d %H:%M:%S}Z"
        else:
            self._backoff_s = min(2.0 * self._backoff_s, self._max_retry_period_s)
        self.retry_at_ns = now_ns + round(self._backoff_s * NS_PER_S)
        self.message = (
            f"{reason} (failing since {self._since}; next attempt in {self._backoff_s:g} s)"
        )

    def recovered(self) -> None:
        """A write worked: no failure, the backoff from the start again."""
        self.message = None
        self.retry_at_ns = None
        self._backoff_s = self._retry_period_s
