"""Messages lost before the recorder took them, counted from the publishers' own sequence
numbers (no ROS in here).

Every DDS publisher numbers its messages 1, 2, 3, ...; a subscriber that took numbers
l..h of one publisher and r messages of it missed (h - l + 1) - r of them: those DDS dropped
(best effort) and those its history overwrote while the subscriber fell behind. Late ones
(re-sent by a reliable writer) fill the gap they left. Messages before the first taken and
after the last are not counted (the subscriber was not there yet, or the run ended).
"""

from __future__ import annotations

import dataclasses

__all__ = ["LossCounter", "TopicLosses"]

MAX_PUBLISHERS_PER_TOPIC = 64


@dataclasses.dataclass
class _Publisher:
    lowest: int
    highest: int
    taken: int = 1

    @property
    def missed(self) -> int:
        return max(0, self.highest - self.lowest + 1 - self.taken)


@dataclasses.dataclass(frozen=True)
class TopicLosses:
    """Of one topic so far: messages taken, missed (by sequence numbers), and lost as DDS
    reported it (message_lost events).
    """

    taken: int
    missed: int
    reported_lost: int


class LossCounter:
    """Per topic and publisher, what was taken and what was missed."""

    def __init__(self) -> None:
        self._publishers: dict[str, dict[bytes, _Publisher]] = {}
        self._taken: dict[str, int] = {}
        self._reported: dict[str, int] = {}

    def taken(self, topic: str, publisher: bytes, sequence: int | None) -> None:
        """A message of ``topic`` from ``publisher`` (its gid) numbered ``sequence`` (None:
        the middleware gives no numbers).
        """
        self._taken[topic] = self._taken.get(topic, 0) + 1
        if sequence is None or sequence <= 0:
            return
        publishers = self._publishers.setdefault(topic, {})
        known = publishers.get(publisher)
        if known is None:
            if len(publishers) < MAX_PUBLISHERS_PER_TOPIC:
                publishers[publisher] = _Publisher(sequence, sequence)
            return
        known.lowest = min(known.lowest, sequence)
        known.highest = max(known.highest, sequence)
        known.taken += 1

    def reported_lost(self, topic: str, count: int) -> None:
        """The middleware reported ``count`` more messages of ``topic`` lost."""
        self._reported[topic] = self._reported.get(topic, 0) + count

    def totals(self) -> dict[str, TopicLosses]:
        """Every topic taken from, by name."""
        return {
            topic: TopicLosses(
                taken=taken,
                missed=sum(p.missed for p in self._publishers.get(topic, {}).values()),
                reported_lost=self._reported.get(topic, 0),
            )
            for topic, taken in self._taken.items()
        }
