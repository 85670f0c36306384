"""The feed a node listens to: ``feed/particle_size`` (m), ``feed/mass_flow`` (kg/s) and
``belt/speed`` (m/s), each value checked by a :class:`FeedTracker` before it is used.

The subscriptions take the serialized bytes and decode them here: rmw drops a message it
cannot deserialize without a word, and a malformed input must be counted and reported.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.node import Node
from rclpy.time import Time
from std_msgs.msg import Float64

from pipe_conveyor_monitor.core.feed import FeedQuantity
from pipe_conveyor_monitor.core.units import seconds
from pipe_conveyor_monitor.detection.feed_health import FeedTracker
from pipe_conveyor_monitor.nodes.messages import MalformedMessageError, float64_of
from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

__all__ = ["subscribe_feed"]

DROP_LOG_THROTTLE_S = 5.0


def subscribe_feed(
    node: Node,
    tracker: FeedTracker,
    *,
    on_accepted: Callable[[FeedQuantity, Time], None],
    on_dropped: Callable[[FeedQuantity], None] = lambda _: None,
) -> None:
    """Subscribe ``node`` to every :class:`FeedQuantity`. A value ``tracker`` accepts is passed
    on with its receipt time (ROS time); one it drops, and a message that is no Float64, is
    logged (at most every 5 s) and reported to ``on_dropped``.
    """

    def callback_for(feed_input: FeedQuantity) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            now = node.get_clock().now()
            try:
                value = float64_of(data)
            except MalformedMessageError as error:
                tracker.reject(f"malformed {feed_input.topic}: {error}", seconds(now.nanoseconds))
                shown = "a malformed message"
            else:
                if tracker.accept(feed_input, value, seconds(now.nanoseconds)):
                    on_accepted(feed_input, now)
                    return
                shown = repr(value)
            node.get_logger().warning(
                f"dropped {feed_input.topic} = {shown}: {tracker.last_rejection}",
                throttle_duration_sec=DROP_LOG_THROTTLE_S,
            )
            on_dropped(feed_input)

        return callback

    for feed_input in FeedQuantity:
        node.create_subscription(
            Float64, feed_input.topic, callback_for(feed_input), STREAM_QOS, raw=True
        )
