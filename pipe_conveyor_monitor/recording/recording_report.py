"""The recording status of ``/diagnostics``: the recorder's state and the messages lost
before it took them (no ROS in here).

ERROR while the recorder fails; WARN when, since the previous report, more than
``max_lost_fraction`` of a topic's messages were lost before the supervisor took them (0:
any); OK otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.recording.loss_counter import TopicLosses
from pipe_conveyor_monitor.recording.mcap_recorder import RecorderStatus

__all__ = ["recording_report"]


def recording_report(
    status: RecorderStatus,
    losses: Mapping[str, TopicLosses],
    previous: Mapping[str, TopicLosses],
    *,
    max_lost_fraction: float,
) -> HealthReport:
    """The report now; ``previous``: the losses at the previous report."""
    values = {
        "file": "" if status.path is None else str(status.path),
        "files": str(len(status.files)),
        "written": str(status.written),
        "not_written": str(status.not_written),
    }
    worst: tuple[float, str] | None = None
    for topic, now in losses.items():
        if now.missed:
            values[f"lost.{topic}"] = str(now.missed)
        if now.reported_lost:
            values[f"reported_lost.{topic}"] = str(now.reported_lost)
        before = previous.get(topic, TopicLosses(0, 0, 0))
        missed = now.missed - before.missed
        arrived = missed + now.taken - before.taken
        if (
            missed > 0
            and missed > max_lost_fraction * arrived
            and (worst is None or missed / arrived > worst[0])
        ):
            worst = (missed / arrived, f"lost {missed} of {arrived} messages on {topic}")
    if not status.ok:
        return HealthReport(level=Level.ERROR, message=status.message, values=values)
    if worst is not None:
        return HealthReport(
            level=Level.WARN,
            message=f"{status.message}; {worst[1]} since the previous report, before the "
            "supervisor took them",
            values=values,
        )
    return HealthReport(level=Level.OK, message=status.message, values=values)
