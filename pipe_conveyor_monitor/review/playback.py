"""What a replay plays and when (no ROS in here): the topics chosen, renamed, with the QoS
their publishers offered when they were recorded, and each message's due time.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import yaml

from pipe_conveyor_monitor.review.errors import ReviewError

__all__ = ["Pace", "RecordedQos", "TopicChoice", "recorded_qos"]

NOT_REPLAYED = ("/rosout", "/parameter_events", "/clock")
"""Left out unless asked for by name: logs and the graph's own traffic are not data."""


@dataclasses.dataclass(frozen=True)
class RecordedQos:
    """Reliability and durability (rosbag2's names) and a depth for a replay publisher."""

    reliability: str = "reliable"
    durability: str = "volatile"
    depth: int = 10


def recorded_qos(offered_qos_profiles: str) -> RecordedQos:
    """What a replay publisher offers to be heard as the recorded publishers were: reliable
    and transient local only if every one of them was; the deepest history.
    """
    try:
        profiles = yaml.safe_load(offered_qos_profiles) or []
    except yaml.YAMLError:
        return RecordedQos()
    entries = [p for p in profiles if isinstance(p, dict)] if isinstance(profiles, list) else []
    if not entries:
        return RecordedQos()
    reliable = all(p.get("reliability") == "reliable" for p in entries)
    latched = all(p.get("durability") == "transient_local" for p in entries)
    depths = [p.get("depth") for p in entries]
    depth = max((d for d in depths if isinstance(d, int) and not isinstance(d, bool)), default=10)
    return RecordedQos(
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
        depth=max(1, min(depth, 10_000)),
    )


@dataclasses.dataclass(frozen=True)
class TopicChoice:
    """Which recorded topics play, and under which names."""

    only: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    remap: tuple[tuple[str, str], ...] = ()

    @classmethod
    def of(cls, only: Sequence[str], exclude: Sequence[str], remap: Sequence[str]) -> TopicChoice:
        """From the command line; ``remap`` entries are ``OLD:=NEW``.

        Raises:
            ReviewError: a remap without ``:=``.
        """
        pairs = []
        for entry in remap:
            old, sep, new = entry.partition(":=")
            if not sep or not old or not new:
                raise ReviewError(f"--remap {entry!r}: expected OLD:=NEW")
            pairs.append((old, new))
        return cls(tuple(only), tuple(exclude), tuple(pairs))

    def plays(self, topic: str) -> bool:
        if self.only:
            return topic in self.only
        return topic not in self.exclude and topic not in NOT_REPLAYED

    def name(self, topic: str) -> str:
        return dict(self.remap).get(topic, topic)


@dataclasses.dataclass
class Pace:
    """Due times: the recording's time from ``origin_ns`` on, ``rate`` times as fast, from
    the wall time ``started_ns`` on.
    """

    origin_ns: int
    started_ns: int
    rate: float = 1.0

    def due_ns(self, log_time_ns: int) -> int:
        """The wall time (ns) at which a message recorded at ``log_time_ns`` is due."""
        return self.started_ns + round((log_time_ns - self.origin_ns) / self.rate)
