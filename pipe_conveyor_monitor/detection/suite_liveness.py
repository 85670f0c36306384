"""Which nodes of the suite are alive: each reports on ``/diagnostics`` every diagnostic
period, so one that falls silent has stopped (crashed, hung, or cut off), even if the
topics it feeds look merely quiet.

A node is watched once it has been heard, or from the start if it is expected (a
strain_sensor and a lateral_force_model belong to every suite); it is missing while it has
been silent for longer than ``timeout`` (an expected node never heard: ``timeout`` after
the start). At most :data:`MAX_WATCHED` nodes are watched, so a publisher inventing names
cannot grow the table. Pure and clock-free: times are handed in (s).
"""

from __future__ import annotations

from collections.abc import Sequence

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.detection.numbers import fixed

__all__ = ["MAX_WATCHED", "SuiteLiveness"]

MAX_WATCHED = 16


class SuiteLiveness:
    """The last time (s) each watched node was heard."""

    def __init__(self, expected: Sequence[str], timeout: float, start: float) -> None:
        self.timeout = timeout
        self._expected = frozenset(expected)
        self._start = start
        self._heard: dict[str, float | None] = dict.fromkeys(expected)

    def heard(self, node: str, now: float) -> None:
        """``node`` reported at ``now``."""
        if node in self._heard or len(self._heard) < MAX_WATCHED:
            self._heard[node] = now

    def restart(self, now: float) -> None:
        """The clock jumped to ``now``: every node counts as heard then."""
        self._start = now
        self._heard = {
            node: (now if last is not None else None) for node, last in self._heard.items()
        }

    def missing(self, now: float) -> list[str]:
        """The watched nodes silent for longer than ``timeout`` at ``now``."""
        return [node for node in self._heard if self._silence(node, now) > self.timeout]

    def reports(self, now: float) -> dict[str, HealthReport]:
        """Per watched node: OK while it reports; STALE once it is missing."""
        reports = {}
        for node, last in self._heard.items():
            silence = self._silence(node, now)
            values = {
                "last_heard_s_ago": "never" if last is None else fixed(silence, 1),
                "timeout_s": f"{self.timeout:g}",
                "expected": str(node in self._expected).lower(),
            }
            if silence <= self.timeout:
                level = Level.OK
                message = "not heard yet" if last is None else "reporting"
            elif last is None:
                level = Level.STALE
                message = f"never heard on /diagnostics in {fixed(silence, 1)} s: not running?"
            else:
                level = Level.STALE
                message = f"silent on /diagnostics for {fixed(silence, 1)} s: stopped or hung"
            reports[node] = HealthReport(level=level, message=message, values=values)
        return reports

    def _silence(self, node: str, now: float) -> float:
        last = self._heard[node]
        return max(0.0, now - (self._start if last is None else last))
