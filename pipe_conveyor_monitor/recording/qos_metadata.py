"""The ``offered_qos_profiles`` channel metadata, as rosbag2 writes it (YAML list)."""

from __future__ import annotations

import dataclasses

import yaml

from pipe_conveyor_monitor.core.units import split_stamp

__all__ = ["OfferedQos", "offered_qos_profiles"]

INFINITE = {"sec": 2147483647, "nsec": 4294967295}  # rmw's "infinite" duration


@dataclasses.dataclass(frozen=True, kw_only=True)
class OfferedQos:
    """What one publisher offers; policies by rosbag2's lower-case names, durations in ns
    (None: infinite).
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int | None = None
    lifespan_ns: int | None = None
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int | None = None


def _duration(ns: int | None) -> dict[str, int]:
    if ns is None:
        return dict(INFINITE)
    sec, nsec = split_stamp(ns)
    return {"sec": sec, "nsec": nsec}


def offered_qos_profiles(publishers: list[OfferedQos]) -> str:
    """The YAML text of the publishers' profiles."""
    return yaml.safe_dump(
        [
            {
                "history": q.history,
                "depth": q.depth,
                "reliability": q.reliability,
                "durability": q.durability,
                "deadline": _duration(q.deadline_ns),
                "lifespan": _duration(q.lifespan_ns),
                "liveliness": q.liveliness,
                "liveliness_lease_duration": _duration(q.liveliness_lease_duration_ns),
                "avoid_ros_namespace_conventions": False,
            }
            for q in publishers
        ],
        sort_keys=False,
    )
