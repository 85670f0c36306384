"""Bytes that are no message of their type, for every topic the suite decodes: what a
broken or hostile publisher can put on the wire.
"""

from __future__ import annotations

import functools
import struct
import time
from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.serialization import serialize_message
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.nodes.qos import STREAM_QOS


def malformed_cases(kind: type[Any]) -> dict[str, bytes]:
    """Bytes that are no message of ``kind``: empty, the encapsulation alone, cut short, an
    unknown encapsulation; for types with a string (DDS sends no more than a fixed-size
    type's size) 40 bytes and a string length past the end.
    """
    sample = kind()
    if hasattr(sample, "header"):
        sample.header.frame_id = "gauge_0"
    elif hasattr(sample, "status"):
        sample.status = [DiagnosticStatus(name="/strain_sensor: gauge gauge_0", message="x")]
    good = serialize_message(sample)
    cases = {
        "0 bytes": b"",
        "4 bytes": good[:4],
        "8 bytes": good[:8],
        "an unknown encapsulation": b"\xff\xff\x00\x00" + good[4:],
        "a valid header with the body cut": good[: max(8, len(good) - 6)],
    }
    if kind is not Float64:
        cases["40 bytes"] = good[:4] + b"\xff" * 36
        cases["a string length past the end"] = good[:12] + struct.pack("<I", 10**6) + good[16:]
    return cases


MALFORMED_TOPICS: dict[str, type[Any]] = {
    "belt/lateral_force": WrenchStamped,
    "model/lateral_force": WrenchStamped,
    "model/lateral_force_interval": WrenchStamped,
    "model/fill_ratio": Float64,
    "feed/particle_size": Float64,
    "feed/mass_flow": Float64,
    "belt/strain": Vector3Stamped,
    "/diagnostics": DiagnosticArray,
}


def send_malformed(
    ros: RosHarness,
    topics: Mapping[str, type[Any]],
    *,
    timeout_s: float = 10.0,
    rounds: int = 1,
    period_s: float = 0.2,
) -> int:
    """From a node of its own, once something subscribes to each topic, every malformed
    case of its type on it, ``rounds`` times ``period_s`` apart; how many were sent.

    The publisher sees a subscriber before that subscriber has matched the publisher, and
    a best-effort subscriber drops what comes in between: another process's subscriber
    (one this test cannot ask) is sure to get some only over several rounds.
    """
    node = ros.node("attacker")
    publishers = [(node.create_publisher(k, t, STREAM_QOS), k) for t, k in topics.items()]
    ros.spin_until(
        lambda: all(p.get_subscription_count() > 0 for p, _ in publishers),
        awaiting="subscribers to the attacked topics",
        timeout_s=timeout_s,
    )
    sent = 0
    for round_number in range(rounds):
        if round_number:
            ros.spin_until(
                functools.partial(_passed, time.monotonic() + period_s), awaiting="the next round"
            )
        for publisher, kind in publishers:
            for data in malformed_cases(kind).values():
                publisher.publish(data)
                sent += 1
    return sent


def _passed(deadline: float) -> bool:
    return time.monotonic() >= deadline
