"""The QoS profiles of the topic contract (msg_schemas/topics.yaml ``qos_profiles``)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["CONTRACT_QOS", "EVENT_QOS", "SENSOR_QOS", "STREAM_QOS"]

STREAM_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""Reliable, volatile, depth 10: feed, predictions, diagnostics."""

SENSOR_QOS = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST
)
"""Sensor data (best effort, volatile), deep enough for one read's burst: up to 50 rows per
gauge in a fast TDMS replay, for up to 20 gauges."""

EVENT_QOS = QoSProfile(
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Reliable, transient local, depth 10: a late subscriber still gets the last events."""

CONTRACT_QOS = {"stream": STREAM_QOS, "sensor": SENSOR_QOS, "events": EVENT_QOS}
