"""Where the suite's topics are in a recording: the namespace of its supervisor."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

from pipe_conveyor_monitor.core.topics import (
    BELT_SPEED,
    FILL_RATIO,
    MASS_FLOW,
    MEASURED_FORCE,
    OVERLOAD,
    PARTICLE_SIZE,
    PREDICTED_FORCE,
    PREDICTION_INTERVAL,
    STATION_PATTERN,
    STRAIN,
)
from pipe_conveyor_monitor.review.errors import ReviewError

__all__ = ["SuiteTopics"]

MARKERS = (OVERLOAD.name, MEASURED_FORCE.name, PREDICTED_FORCE.name)


@dataclasses.dataclass(frozen=True)
class SuiteTopics:
    """The suite's topics under one namespace (``""`` for the root)."""

    namespace: str

    @classmethod
    def of(cls, topics: Iterable[str]) -> SuiteTopics:
        """The namespace of the first marker topic found.

        Raises:
            ReviewError: no topic of this suite (a foreign recording).
        """
        names = sorted(topics)
        for marker in MARKERS:
            for topic in names:
                if topic.endswith("/" + marker):
                    return cls(topic[: -len(marker) - 1])
        raise ReviewError(
            "no topic of this suite in the recording (no supervisor/overload, belt/lateral_force "
            f"or model/lateral_force; it has {', '.join(names[:8]) or 'no topics'})"
        )

    def topic(self, name: str) -> str:
        """The full name of one of the suite's relative topics."""
        return f"{self.namespace}/{name}"

    @property
    def overload(self) -> str:
        return self.topic(OVERLOAD.name)

    @property
    def measured(self) -> str:
        return self.topic(MEASURED_FORCE.name)

    @property
    def strain(self) -> str:
        return self.topic(STRAIN.name)

    @property
    def predicted(self) -> str:
        return self.topic(PREDICTED_FORCE.name)

    @property
    def prediction_interval(self) -> str:
        return self.topic(PREDICTION_INTERVAL.name)

    @property
    def fill_ratio(self) -> str:
        return self.topic(FILL_RATIO.name)

    @property
    def particle_size(self) -> str:
        return self.topic(PARTICLE_SIZE.name)

    @property
    def mass_flow(self) -> str:
        return self.topic(MASS_FLOW.name)

    @property
    def belt_speed(self) -> str:
        return self.topic(BELT_SPEED.name)

    @property
    def station_pattern(self) -> str:
        return self.topic(STATION_PATTERN.name)
