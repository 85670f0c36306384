"""What the overload detector refuses to use, and why: the inputs a wrong clock, a broken
sensor or a foreign publisher sends.

A measured force is used only if it comes from a supervised gauge, is finite, carries a
stamp (not 0) within ``stamp_tolerance`` of the supervisor's clock at arrival (either way),
and is stamped later than that gauge's previous one. A prediction, fill ratio or particle
size is used only if it is finite and not negative (a size also above 0). Every refusal is
counted per subject and reason, with the latest detail, and never touches detection.

Gauges: with a list, exactly those are supervised; with none, any gauge heard is (learnt),
and one silent for longer than ``forget_after`` is let go.

Pure and clock-free: times are handed in (s).
"""

from __future__ import annotations

import dataclasses
import enum
import math

from pipe_conveyor_monitor.detection.levels import HealthReport, Level
from pipe_conveyor_monitor.detection.numbers import fixed

__all__ = ["InputScreen", "Refusal", "RefusalCount", "ScreenLimits"]

MAX_SUBJECTS = 32
"""Distinct subjects refusals are counted for, OTHER_SUBJECTS included, which takes the rest
(a publisher inventing frame ids must not grow the counts without bound)."""
OTHER_SUBJECTS = "(other frames)"
MAX_SUBJECT_LENGTH = 64


class Refusal(enum.Enum):
    """Why an input was not used."""

    UNKNOWN_GAUGE = "not a supervised gauge"
    NOT_FINITE = "not finite"
    NEGATIVE = "negative"
    NOT_POSITIVE = "not above 0"
    NO_STAMP = "stamped 0"
    STAMP_OFF_CLOCK = "stamp off the clock"
    STAMP_NOT_LATER = "stamp not later than the previous"


@dataclasses.dataclass(frozen=True, kw_only=True)
class ScreenLimits:
    """The supervised gauges (empty: learn them), the largest distance (s) between a
    measurement's stamp and the clock, and how long (s) a learnt gauge may be silent.
    """

    gauges: tuple[str, ...] = ("gauge_0",)
    stamp_tolerance: float = 2.0
    forget_after: float = 60.0


@dataclasses.dataclass
class RefusalCount:
    """How many inputs of one subject were refused for one reason; the latest, when (s) and
    in words.
    """

    count: int
    last_time: float
    detail: str


class InputScreen:
    """Checks inputs before detection uses them; keeps the per-gauge stamps it needs."""

    def __init__(self, limits: ScreenLimits) -> None:
        self.limits = limits
        self.refusals: dict[tuple[str, Refusal], RefusalCount] = {}
        """Every refusal so far by (subject, reason), in the order first seen."""
        self.notices: list[str] = []
        """One line per first refusal of a kind, for the log; the caller empties it."""
        self._last_stamp: dict[str, float] = {}
        self._learnt: dict[str, float] = {}  # learnt gauge: last arrival (s)

    @property
    def learning(self) -> bool:
        """No gauge list: gauges are learnt from traffic."""
        return not self.limits.gauges

    def supervised(self) -> tuple[str, ...]:
        """The gauges supervised now: the list, or those learnt."""
        return self.limits.gauges if not self.learning else tuple(self._learnt)

    def measurement(self, gauge: str, force: float, stamp: float, arrival: float) -> bool:
        """Whether a measured force (N) of ``gauge`` stamped ``stamp`` (s) and received at
        ``arrival`` (s) may be used; a refusal is recorded.
        """
        refusal, detail = self._measurement_refusal(gauge, force, stamp, arrival)
        if refusal is not None:
            self._refuse(gauge, refusal, arrival, detail)
            return False
        self._last_stamp[gauge] = stamp
        if self.learning:
            self._learnt[gauge] = arrival
        return True

    def value(self, subject: str, value: float, arrival: float, *, positive: bool) -> bool:
        """Whether a prediction, fill ratio or particle size may be used (finite, not
        negative, above 0 if ``positive``); a refusal is recorded.
        """
        if not math.isfinite(value):
            refusal = Refusal.NOT_FINITE
        elif value < 0.0:
            refusal = Refusal.NEGATIVE
        elif positive and value == 0.0:
            refusal = Refusal.NOT_POSITIVE
        else:
            return True
        self._refuse(subject, refusal, arrival, f"{subject} {fixed(value, 6)}")
        return False

    def forget_silent(self, now: float) -> list[str]:
        """Learnt gauges silent for longer than ``forget_after`` at ``now``: let go."""
        gone = [g for g, t in self._learnt.items() if now - t > self.limits.forget_after]
        for gauge in gone:
            del self._learnt[gauge]
            self._last_stamp.pop(gauge, None)
        return gone

    def restart(self, now: float) -> None:
        """The clock went back to ``now``: forget the stamps seen (refusal counts stay)."""
        self._last_stamp.clear()
        self._learnt = dict.fromkeys(self._learnt, now)

    def report(self, now: float, hold: float) -> HealthReport:
        """WARN while any refusal is younger than ``hold`` (s), naming each; OK otherwise.
        Values: the count of each (subject, reason) so far.
        """
        values = {
            f"refused.{subject}.{refusal.name.lower()}": str(entry.count)
            for (subject, refusal), entry in self.refusals.items()
        }
        recent = [
            f"{subject}: {entry.detail} ({entry.count} so far)"
            for (subject, _), entry in self.refusals.items()
            if now - entry.last_time <= hold
        ]
        if recent:
            return HealthReport(
                level=Level.WARN, message="refused inputs: " + "; ".join(recent), values=values
            )
        return HealthReport(level=Level.OK, message="inputs usable", values=values)

    def _measurement_refusal(
        self, gauge: str, force: float, stamp: float, arrival: float
    ) -> tuple[Refusal | None, str]:
        if not gauge or (not self.learning and gauge not in self.limits.gauges):
            shown = repr(gauge[:MAX_SUBJECT_LENGTH]) if gauge else "an empty frame_id"
            return Refusal.UNKNOWN_GAUGE, f"{shown} is not one of {list(self.limits.gauges)}"
        if not math.isfinite(force):
            return Refusal.NOT_FINITE, f"force {force} N"
        if stamp == 0.0:
            return Refusal.NO_STAMP, "a measurement stamped 0"
        offset = stamp - arrival
        if not abs(offset) <= self.limits.stamp_tolerance:
            side = "ahead of" if offset > 0 else "behind"
            return Refusal.STAMP_OFF_CLOCK, (
                f"stamp {fixed(abs(offset), 3)} s {side} the clock "
                f"(tolerance {self.limits.stamp_tolerance:g} s)"
            )
        previous = self._last_stamp.get(gauge)
        if previous is not None and stamp <= previous:
            return Refusal.STAMP_NOT_LATER, (
                f"stamp {fixed(previous - stamp, 6)} s before or at the previous one"
            )
        return None, ""

    def _refuse(self, subject: str, refusal: Refusal, arrival: float, detail: str) -> None:
        subject = subject[:MAX_SUBJECT_LENGTH]
        subjects = {s for s, _ in self.refusals}
        if subject not in subjects and len(subjects | {OTHER_SUBJECTS}) >= MAX_SUBJECTS:
            subject = OTHER_SUBJECTS
        entry = self.refusals.get((subject, refusal))
        if entry is None:
            self.refusals[(subject, refusal)] = RefusalCount(1, arrival, detail)
            self.notices.append(f"refused {subject}: {detail} (further ones are counted)")
        else:
            entry.count += 1
            entry.last_time = arrival
            entry.detail = detail
