"""Health of the lateral-force model's inputs: is the feed complete, fresh and physical?

Each input must be plausible (:class:`FeedBounds`): a particle smaller than the tube, a belt
speed in the range the suite takes (BELT_SPEED_RANGE), a mass flow the tube could carry at ten
times a full tube at the fastest speed. Anything else is dropped and counted.

Pure and clock-free: every method takes the current time ``now`` in seconds (ROS time in
the node, so ``use_sim_time`` and playback work). The status fails closed: ERROR "no feed
yet" until every required input has arrived. Whether the feed itself overloads the belt
(fill ratio, lump size) is the supervisor's judgement (:mod:`overload`), not the model's.
"""

from __future__ import annotations

import dataclasses

from pipe_conveyor_monitor.core.feed import BELT_SPEED_RANGE, FeedQuantity
from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.physics.errors import ModelDomainError
from pipe_conveyor_monitor.physics.fill import tube_cross_section
from pipe_conveyor_monitor.physics.validation import require_in_range

__all__ = ["PLAUSIBLE_FILL_RATIO", "FeedBounds", "FeedHealth", "FeedTracker"]

PLAUSIBLE_FILL_RATIO = 10.0
"""Fill ratio of the largest plausible mass flow: far above any overfeed limit (at most 5)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class FeedBounds:
    """The plausible feed: particle size in (0, ``max_particle_size``) m, belt speed in
    [``min_belt_speed``, ``max_belt_speed``] m/s, mass flow in [0, ``max_mass_flow``] kg/s.
    """

    max_particle_size: float
    min_belt_speed: float
    max_belt_speed: float
    max_mass_flow: float

    @classmethod
    def of_tube(
        cls,
        *,
        inner_diameter: float,
        bulk_density: float,
    ) -> FeedBounds:
        """Bounds of a tube D1 (m) carrying material of ``bulk_density`` (kg/m^3): sizes
        below D1, belt speeds in BELT_SPEED_RANGE, mass flow up to PLAUSIBLE_FILL_RATIO x
        rho v_max pi D1^2 / 4.
        """
        area = float(tube_cross_section(inner_diameter))
        min_belt_speed, max_belt_speed = BELT_SPEED_RANGE
        return cls(
            max_particle_size=inner_diameter,
            min_belt_speed=min_belt_speed,
            max_belt_speed=max_belt_speed,
            max_mass_flow=PLAUSIBLE_FILL_RATIO * bulk_density * max_belt_speed * area,
        )

    def check(self, source: FeedQuantity, value: float) -> None:
        """Raise the NonPhysicalInputError (NonFiniteInputError) of an implausible value."""
        if source is FeedQuantity.PARTICLE_SIZE:
            require_in_range(
                source.topic,
                value,
                0.0,
                self.max_particle_size,
                low_inclusive=False,
                high_inclusive=False,
                unit="m (below the tube's inner diameter)",
            )
        elif source is FeedQuantity.BELT_SPEED:
            require_in_range(
                source.topic,
                value,
                self.min_belt_speed,
                self.max_belt_speed,
                low_inclusive=True,
                high_inclusive=True,
                unit="m/s",
            )
        else:
            require_in_range(
                source.topic,
                value,
                0.0,
                self.max_mass_flow,
                low_inclusive=True,
                high_inclusive=True,
                unit=f"kg/s ({PLAUSIBLE_FILL_RATIO:g} x a full tube at the fastest belt)",
            )


@dataclasses.dataclass
class _Reading:
    value: float
    time: float


class FeedTracker:
    """Newest accepted value and receipt time (s) of each input; rejects and counts the rest.

    Belt speed is optional: until a measurement arrives, ``default_belt_speed`` (m/s) is used
    and the speed is not required to stay fresh.
    """

    def __init__(self, default_belt_speed: float, bounds: FeedBounds) -> None:
        self.default_belt_speed = default_belt_speed
        self.bounds = bounds
        self._readings: dict[FeedQuantity, _Reading] = {}
        self.dropped_count = 0
        self.last_rejection: str | None = None
        self.last_rejection_time: float | None = None

    def accept(self, source: FeedQuantity, value: float, now: float) -> bool:
        """Store ``value`` if it is plausible; otherwise count it and return False."""
        try:
            self.bounds.check(source, value)
        except ModelDomainError as error:
            self.reject(f"{type(error).__name__}: {error}", now)
            return False
        self._readings[source] = _Reading(value=float(value), time=now)
        return True

    def reject(self, reason: str, now: float) -> None:
        """Count an input that is not used (implausible, or a message that is no value)."""
        self.dropped_count += 1
        self.last_rejection = reason
        self.last_rejection_time = now

    def value(self, source: FeedQuantity) -> float | None:
        """The newest accepted value of ``source`` (None before the first)."""
        reading = self._readings.get(source)
        return None if reading is None else reading.value

    @property
    def belt_speed(self) -> float:
        """Measured belt speed if one arrived, else the default, m/s."""
        measured = self.value(FeedQuantity.BELT_SPEED)
        return self.default_belt_speed if measured is None else measured

    def missing(self) -> list[FeedQuantity]:
        """Required inputs that have not arrived yet."""
        return [
            s
            for s in (FeedQuantity.PARTICLE_SIZE, FeedQuantity.MASS_FLOW)
            if s not in self._readings
        ]

    def oldest_time(self) -> float | None:
        """Receipt time of the least recently refreshed input, s."""
        return min((r.time for r in self._readings.values()), default=None)

    def stale(self, now: float, timeout: float) -> list[FeedQuantity]:
        """The inputs in use (the belt speed once measured) not refreshed for longer than
        ``timeout`` (s) at ``now``: nothing may be predicted from them. In the order the
        quantities are declared, whatever order they first arrived in.
        """
        readings = self._readings
        return [s for s in FeedQuantity if s in readings and now - readings[s].time > timeout]


class FeedHealth:
    """Classifies the model's state into a :class:`HealthReport`.

    ERROR: the model cannot predict (its ModelDomainError by name) or no feed yet.
    STALE: an input in use has not been refreshed for longer than ``feed_timeout`` (s);
    nothing is predicted from it then.
    WARN: an input was dropped within the last ``feed_timeout``. OK otherwise.
    """

    def __init__(self, feed_timeout: float) -> None:
        self.feed_timeout = feed_timeout

    def assess(
        self,
        feed: FeedTracker,
        now: float,
        *,
        fill_ratio: float | None,
        defect: ModelDomainError | None,
    ) -> HealthReport:
        values = self._values(feed, fill_ratio)
        if defect is not None:
            return HealthReport(
                level=Level.ERROR, message=f"{type(defect).__name__}: {defect}", values=values
            )
        missing = feed.missing()
        if missing:
            names = ", ".join(s.topic for s in missing)
            return HealthReport(level=Level.ERROR, message=f"no feed yet ({names})", values=values)
        stale = feed.stale(now, self.feed_timeout)
        if stale:
            oldest = feed.oldest_time()
            assert oldest is not None
            names = ", ".join(s.topic for s in stale)
            return HealthReport(
                level=Level.STALE,
                message=f"no prediction: {names} stopped; the oldest {now - oldest:.1f} s ago "
                f"(timeout {self.feed_timeout:g} s)",
                values=values,
            )
        if (
            feed.last_rejection_time is not None
            and now - feed.last_rejection_time <= self.feed_timeout
        ):
            return HealthReport(
                level=Level.WARN, message=f"dropped input ({feed.last_rejection})", values=values
            )
        return HealthReport(level=Level.OK, message="predicting", values=values)

    @staticmethod
    def _values(feed: FeedTracker, fill_ratio: float | None) -> dict[str, str]:
        def show(value: float | None) -> str:
            return "none" if value is None else f"{value:.6g}"

        return {
            "particle_size_m": show(feed.value(FeedQuantity.PARTICLE_SIZE)),
            "mass_flow_kg_s": show(feed.value(FeedQuantity.MASS_FLOW)),
            "belt_speed_m_s": show(feed.belt_speed),
            "belt_speed_measured": str(feed.value(FeedQuantity.BELT_SPEED) is not None).lower(),
            "fill_ratio": show(fill_ratio),
            "dropped_inputs": str(feed.dropped_count),
            "last_rejected_input": feed.last_rejection or "none",
        }
