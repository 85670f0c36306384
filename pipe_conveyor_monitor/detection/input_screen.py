"""What the overload detector refuses to use, and why: the inputs a wrong clock, a broken
sensor or a foreign publisher sends.

A measured force is used only if it comes from a supervised gauge, is finite, carries a
stamp (not 0) within ``stamp_tolerance`` of the supervisor's clock at arrival (either way),
and is stamped later than that gauge's previous one. A stamp back from the previous (but
within the tolerance) is held until the gauge's next ones say what it was: once
:data:`STEP_READINGS` readings in a row go on from it, the source's clock stepped back (an
NTP correction on the DAQ) and they are all used, from the new time base, the step reported
(30 ms at 100 Hz); a reading that goes on from the old base instead shows the held ones out
of order, and they are refused. A prediction, fill ratio or particle
size is used only if it is finite and not negative (a size also above 0). A message that
cannot be decoded at all is refused under its topic (:meth:`InputScreen.malformed`). Every
refusal is counted per subject and reason, with the latest detail, and never touches
detection.

Gauges: with a list, exactly those are supervised; with none, any gauge heard is (learnt),
and one silent for longer than ``forget_after`` is let go.

Pure and clock-free: times are handed in (s).
"""

from __future__ import annotations

import dataclasses
import enum
import math

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import setting
from pipe_conveyor_monitor.detection.numbers import fixed

__all__ = ["InputScreen", "Refusal", "RefusalCount", "ScreenLimits", "Screened"]

MAX_SUBJECTS = 32
"""Distinct subjects refusals are counted for, OTHER_SUBJECTS included, which takes the rest
(a publisher inventing frame ids must not grow the counts without bound)."""
OTHER_SUBJECTS = "(other frames)"
MAX_SUBJECT_LENGTH = 64
STEP_READINGS = 3
"""Readings in a row on a new, earlier time base that make a step of the source's clock
(fewer are messages out of order)."""


class Refusal(enum.Enum):
    """Why an input was not used."""

    UNKNOWN_GAUGE = "not a supervised gauge"
    NOT_FINITE = "not finite"
    NEGATIVE = "negative"
    NOT_POSITIVE = "not above 0"
    NO_STAMP = "stamped 0"
    STAMP_OFF_CLOCK = "stamp off the clock"
    STAMP_NOT_LATER = "stamp not later than the previous"
    MALFORMED = "malformed message"


@dataclasses.dataclass(frozen=True, kw_only=True)
class ScreenLimits:
    """The supervised gauges (empty: learn them), the largest distance (s) between a
    measurement's stamp and the clock, and how long (s) a learnt gauge may be silent.
    """

    gauges: tuple[str, ...] = setting(
        ("gauge_0",),
        "frame ids of the gauges supervised (empty: learn them from belt/lateral_force)",
        read_only=True,
        min_items=0,
        distinct=True,
    )
    stamp_tolerance: float = setting(
        2.0,
        "largest distance between a measurement's stamp and the clock; beyond it, refused",
        "s",
        0.001,
        1.0e9,
    )
    forget_after: float = setting(
        60.0,
        "silence after which a learnt gauge is let go (gauges empty only)",
        "s",
        1.0,
        1.0e6,
        name="forget_gauge_after",
    )


@dataclasses.dataclass
class RefusalCount:
    """How many inputs of one subject were refused for one reason; the latest, when (s) and
    in words.
    """

    count: int
    last_time: float
    detail: str


@dataclasses.dataclass(frozen=True)
class Screened:
    """What the screen lets through of one measurement: the readings to use, in order, as
    (stamp s, force N), and the step back of the gauge's clock (s) they confirm, if any.
    """

    readings: tuple[tuple[float, float], ...] = ()
    step_back: float | None = None


@dataclasses.dataclass(frozen=True)
class _Held:
    stamp: float
    force: float


class InputScreen:
    """Checks inputs before detection uses them; keeps the per-gauge stamps it needs."""

    def __init__(self, limits: ScreenLimits) -> None:
        self.limits = limits
        self.refusals: dict[tuple[str, Refusal], RefusalCount] = {}
        """Every refusal so far by (subject, reason), in the order first seen."""
        self._notices: list[str] = []
        self.clock_steps: dict[str, RefusalCount] = {}
        """Per gauge, the steps back of its clock taken as a new time base."""
        self._last_stamp: dict[str, float] = {}
        self._held: dict[str, list[_Held]] = {}  # stamps back, until the next say what they are
        self._learnt: dict[str, float] = {}  # learnt gauge: last arrival (s)

    def take_notices(self) -> list[str]:
        """One line per first refusal of a kind since the last call, for the log."""
        notices, self._notices = self._notices, []
        return notices

    @property
    def learning(self) -> bool:
        """No gauge list: gauges are learnt from traffic."""
        return not self.limits.gauges

    def supervised(self) -> tuple[str, ...]:
        """The gauges supervised now: the list, or those learnt."""
        return self.limits.gauges if not self.learning else tuple(self._learnt)

    def measurement(self, gauge: str, force: float, stamp: float, arrival: float) -> Screened:
        """What of a measured force (N) of ``gauge`` stamped ``stamp`` (s) and received at
        ``arrival`` (s) may be used; a refusal is recorded.
        """
        refusal, detail = self._measurement_refusal(gauge, force, stamp, arrival)
        if refusal is not None:
            self._refuse(gauge, refusal, arrival, detail)
            return Screened()
        if self.learning:
            self._learnt[gauge] = arrival
        previous = self._last_stamp.get(gauge)
        held = self._held.pop(gauge, [])
        if previous is not None and stamp < previous:
            if held and held[-1].stamp < stamp:  # on from the held ones: the new base
                held.append(_Held(stamp, force))
                if len(held) < STEP_READINGS:
                    self._held[gauge] = held
                    return Screened()
                self._last_stamp[gauge] = stamp
                step = previous - held[0].stamp
                self._count_step(gauge, step, arrival)
                return Screened(tuple((h.stamp, h.force) for h in held), step_back=step)
            for stray in held:
                self._refuse_out_of_order(gauge, previous, stray.stamp, arrival)
            self._held[gauge] = [_Held(stamp, force)]
            return Screened()
        for stray in held:  # the stamps went on from the old base
            self._refuse_out_of_order(gauge, stamp, stray.stamp, arrival)
        self._last_stamp[gauge] = stamp
        return Screened(((stamp, force),))

    @property
    def pending(self) -> int:
        """Readings held back, awaiting their gauge's next ones (neither used nor refused)."""
        return sum(len(held) for held in self._held.values())

    def _refuse_out_of_order(self, gauge: str, later: float, stamp: float, arrival: float) -> None:
        self._refuse(
            gauge,
            Refusal.STAMP_NOT_LATER,
            arrival,
            f"stamp {fixed(later - stamp, 6)} s before the previous one, out of order",
        )

    def _count_step(self, gauge: str, step: float, arrival: float) -> None:
        detail = f"its clock stepped back {fixed(step, 3)} s: stamps taken from the new base"
        entry = self.clock_steps.get(gauge)
        if entry is None:
            self.clock_steps[gauge] = RefusalCount(1, arrival, detail)
        else:
            entry.count, entry.last_time, entry.detail = entry.count + 1, arrival, detail
        self._notices.append(f"{gauge}: {detail}")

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

    def malformed(self, topic: str, arrival: float, detail: str) -> None:
        """A message on ``topic`` received at ``arrival`` (s) that is no message of its type:
        refused, counted under the topic.
        """
        self._refuse(topic, Refusal.MALFORMED, arrival, detail)

    def forget_silent(self, now: float) -> list[str]:
        """Learnt gauges silent for longer than ``forget_after`` at ``now``: let go."""
        gone = [g for g, t in self._learnt.items() if now - t > self.limits.forget_after]
        for gauge in gone:
            del self._learnt[gauge]
            self._last_stamp.pop(gauge, None)
            self._held.pop(gauge, None)
        return gone

    def restart(self, now: float) -> None:
        """The clock went back to ``now``: forget the stamps seen (refusal counts stay)."""
        self._last_stamp.clear()
        self._held.clear()
        self._learnt = dict.fromkeys(self._learnt, now)

    def report(self, now: float, hold: float) -> HealthReport:
        """WARN while any refusal or clock step is younger than ``hold`` (s), naming each; OK
        otherwise. Values: the count of each (subject, reason) and each gauge's steps so far.
        """
        values = {
            f"refused.{subject}.{refusal.name.lower()}": str(entry.count)
            for (subject, refusal), entry in self.refusals.items()
        } | {f"clock_steps.{gauge}": str(entry.count) for gauge, entry in self.clock_steps.items()}
        refused = [
            f"{subject}: {entry.detail} ({entry.count} so far)"
            for (subject, _), entry in self.refusals.items()
            if now - entry.last_time <= hold
        ]
        stepped = [
            f"{gauge}: {entry.detail} ({entry.count} so far)"
            for gauge, entry in self.clock_steps.items()
            if now - entry.last_time <= hold
        ]
        said = [
            f"{heading}: " + "; ".join(lines)
            for heading, lines in (("refused inputs", refused), ("clock steps", stepped))
            if lines
        ]
        if said:
            return HealthReport(level=Level.WARN, message="; ".join(said), values=values)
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
        if stamp == self._last_stamp.get(gauge):
            return Refusal.STAMP_NOT_LATER, "stamp equal to the previous one"
        return None, ""

    def _refuse(self, subject: str, refusal: Refusal, arrival: float, detail: str) -> None:
        subject = subject[:MAX_SUBJECT_LENGTH]
        subjects = {s for s, _ in self.refusals}
        if subject not in subjects and len(subjects | {OTHER_SUBJECTS}) >= MAX_SUBJECTS:
            subject = OTHER_SUBJECTS
        entry = self.refusals.get((subject, refusal))
        if entry is None:
            self.refusals[(subject, refusal)] = RefusalCount(1, arrival, detail)
            self._notices.append(f"refused {subject}: {detail} (further ones are counted)")
        else:
            entry.count += 1
            entry.last_time = arrival
            entry.detail = detail
