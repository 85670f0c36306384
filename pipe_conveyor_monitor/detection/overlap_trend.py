"""How fast a station's overlap is turning: the least-squares slope of its offset from its
set place over each half of the last ``window`` s (rad/s). Pure: times are handed in (s).

The offsets are unwrapped as they come (a step of more than pi is a wrap). Each half's
slope is b = sum (t - t_mean)(phi - phi_mean) / sum (t - t_mean)^2 over its readings; the
rate is the one of the two nearer 0 when they turn the same way, else 0: a belt turning
turns in both halves, where a step of the reading (a roller's force changing next to the
overlap moves its estimate at once) lies in one, and noise seldom agrees in both. It is
known once the readings span the window.
"""

from __future__ import annotations

import collections
import math

__all__ = ["OverlapContinuity", "OverlapTrend"]

TWO_PI = 2.0 * math.pi
MIN_READINGS = 10


class OverlapTrend:
    """The overlap's recent offsets (rad) and their slope."""

    def __init__(self, window: float) -> None:
        self.window = window
        self._readings: collections.deque[tuple[float, float]] = collections.deque()

    def take(self, offset: float, now: float) -> None:
        """The overlap's offset (rad) read at ``now`` (s)."""
        readings = self._readings
        if readings and now < readings[-1][0]:
            readings.clear()
        if readings:
            last = readings[-1][1]
            offset = last + math.remainder(offset - last, TWO_PI)
        readings.append((now, offset))
        while readings[0][0] < now - self.window:
            readings.popleft()

    def forget(self) -> None:
        """The overlap not seen, or not to be trusted: start again."""
        self._readings.clear()

    def rate(self) -> float | None:
        """The rate both halves agree on (rad/s; None until the readings span the window,
        less a reading's spacing).
        """
        readings = list(self._readings)
        if len(readings) < 2 * MIN_READINGS:
            return None
        spacing = (readings[-1][0] - readings[0][0]) / (len(readings) - 1)
        if readings[-1][0] - readings[0][0] < self.window - 1.5 * spacing:
            return None
        middle = (readings[0][0] + readings[-1][0]) / 2.0
        first = _slope([r for r in readings if r[0] <= middle])
        second = _slope([r for r in readings if r[0] > middle])
        if first * second <= 0.0:
            return 0.0
        return min(first, second, key=abs)


def _slope(readings: list[tuple[float, float]]) -> float:
    t_mean = sum(t for t, _ in readings) / len(readings)
    phi_mean = sum(phi for _, phi in readings) / len(readings)
    spread = sum((t - t_mean) ** 2 for t, _ in readings)
    return sum((t - t_mean) * (phi - phi_mean) for t, phi in readings) / spread


MAX_STEP = math.pi / 6.0
"""rad between two readings of the pattern beyond which the overlap's reading jumped."""
MAX_GAP_S = 5.0
"""s between two readings beyond which the second is no step from the first: the belt may
have turned meanwhile, and a jump across a gap is followed."""


class OverlapContinuity:
    """Whether the overlap's reading got where it is by turning. A belt turns by degrees a
    minute; the reading jumping by more than ``MAX_STEP`` between two patterns is a roller
    elsewhere on the ring standing out more than the overlap (a misset roller opposite it
    reads as the overlap half a turn away), not the belt. The reading is taken for the
    overlap's again once it is back within ``limit`` (rad) of its set place, or after it was
    not seen (no roller standing out, no pattern for ``MAX_GAP_S``): nothing then says how
    it got there, and a silenced warning is worse than a wrong one.
    """

    def __init__(self) -> None:
        self._last: tuple[float, float] | None = None
        self.jumped = False

    def follow(self, offset: float | None, limit: float, now: float) -> bool:
        """Whether ``offset`` (rad; None: not seen) read at ``now`` (s) is the overlap's,
        reached by turning.
        """
        if offset is None:
            self._last, self.jumped = None, False
            return False
        last = self._last
        if last is None or not 0.0 <= now - last[0] <= MAX_GAP_S:
            self.jumped = False
        elif abs(math.remainder(offset - last[1], TWO_PI)) > MAX_STEP:
            self.jumped = True
        elif self.jumped and abs(offset) <= limit:
            self.jumped = False
        self._last = (now, offset)
        return not self.jumped
