"""Log times that follow the order messages were delivered in (no ROS in here).

DDS stamps each sample when it reaches the reader, but a reliable reader delivers a topic's
samples in sequence order: a sample re-sent to fill a gap (the first of a latched history is
often one) is stamped after the samples it is then delivered before. Readers sort a
recording by log time, so that stamp would replay the topic out of order. The recorder was
handed each message no earlier than the one delivered before it on the same topic; that
bound is its log time. A stamp far behind the previous one is not a held-back sample but a
clock set back (by hand, or by a time service at boot): the stamp stands, or every log time
would stay pinned until the clock caught up.
"""

from __future__ import annotations

__all__ = ["CLOCK_SET_BACK_NS", "LogTimes"]

CLOCK_SET_BACK_NS = 10_000_000_000
"""A stamp this much (ns) before the previous one is a clock set back: a reliable reader
holds a sample back for a repair, about one heartbeat (Fast DDS: 3 s), not this long."""


class LogTimes:
    """Per topic, the log time (ns) of each delivered message: max(received, previous),
    unless the clock was set back.
    """

    def __init__(self) -> None:
        self._last: dict[str, int] = {}

    def stamp(self, topic: str, received_ns: int) -> int:
        """The log time of a message of ``topic`` received (by DDS's stamp) at ``received_ns``
        and delivered after every message stamped so far on that topic.
        """
        previous = self._last.get(topic, received_ns)
        held_back = previous - CLOCK_SET_BACK_NS < received_ns < previous
        log_time = previous if held_back else received_ns
        self._last[topic] = log_time
        return log_time
