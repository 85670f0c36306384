"""Bare rclpy processes the benchmarks drive the suite with or compare it against.

    python bench/bare.py publish TOPIC RATE SECONDS   # paced publisher; prints the count sent
    python bench/bare.py count TOPIC                  # raw subscriber on EventsExecutor;
                                                      # prints the count at SIGINT
    python bench/bare.py tick RATE MESSAGES           # a timer at RATE Hz publishing MESSAGES
                                                      # stamped messages a tick, until SIGINT
    python bench/bare.py clock SPEED                  # /clock, SPEED x the wall clock, from now

The publisher waits for a subscriber, then publishes geometry_msgs/WrenchStamped (frame
gauge_0, stamped now, force 30 N) best effort at RATE per second for SECONDS, paced by the
clock in steps of 1 ms; the message is serialized once and only its stamp rewritten, so the
publisher itself costs little.
"""

# ruff: noqa: E402 (the SIGINT handler goes in before the imports: rclpy takes a while)
from __future__ import annotations

import signal
import struct
import sys
import threading
import time

stop = threading.Event()  # SIGINT, from the first line on: one may come while rclpy loads
signal.signal(signal.SIGINT, lambda *_: stop.set())

import common  # noqa: F401 (the environment, before rclpy starts)
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from pipe_conveyor_monitor.core.units import nanoseconds, split_stamp
from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS

STAMP_OFFSET = 4  # after the CDR encapsulation header: header.stamp.sec, .nanosec
PACING_STEP_S = 0.001


def publish(topic: str, rate: float, seconds: float) -> None:
    rclpy.init()
    node = rclpy.create_node("flood_publisher")
    publisher = node.create_publisher(WrenchStamped, topic, SENSOR_QOS)
    while publisher.get_subscription_count() == 0:
        time.sleep(0.05)
    time.sleep(1.0)  # discovery settles both ways
    template = WrenchStamped()
    template.header.frame_id = "gauge_0"
    template.wrench.force.x = 30.0
    data = bytearray(serialize_message(template))
    total = round(rate * seconds)
    sent = 0
    start = time.monotonic()
    while sent < total:
        due = min(total, int(rate * (time.monotonic() - start)) + 1)
        while sent < due:
            now = time.time_ns()
            struct.pack_into("<iI", data, STAMP_OFFSET, *split_stamp(now))
            publisher.publish(bytes(data))
            sent += 1
        time.sleep(PACING_STEP_S)
    print(sent, flush=True)
    time.sleep(1.0)  # what is in flight arrives before this process goes
    node.destroy_node()
    rclpy.shutdown()


def spin_until_sigint(node: Node) -> None:
    executor = EventsExecutor()
    executor.add_node(node)
    print("ready", flush=True)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()


def count(topic: str) -> None:
    received = [0]
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("flood_counter")

    def counted(_: bytes) -> None:
        received[0] += 1

    node.create_subscription(WrenchStamped, topic, counted, SENSOR_QOS, raw=True)
    spin_until_sigint(node)
    print(received[0], flush=True)
    node.destroy_node()
    rclpy.shutdown()


def tick(rate: float, messages: int) -> None:
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("ticker")
    kinds = [WrenchStamped, Vector3Stamped]
    publishers = [
        node.create_publisher(kinds[k % 2], f"bare/topic_{k}", SENSOR_QOS) for k in range(messages)
    ]

    def publish() -> None:
        stamp = node.get_clock().now().to_msg()
        for publisher in publishers:
            message = publisher.msg_type()
            message.header.stamp = stamp
            publisher.publish(message)

    node.create_timer(1.0 / rate, publish)
    spin_until_sigint(node)
    node.destroy_node()
    rclpy.shutdown()


def clock(speed: float) -> None:
    """/clock from now on, ``speed`` times faster than the wall clock, every 10 ms."""
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("sim_clock")
    publisher = node.create_publisher(Clock, "/clock", 10)
    start_wall = time.monotonic()
    start_ns = time.time_ns()

    def tick() -> None:
        now = start_ns + nanoseconds(speed * (time.monotonic() - start_wall))
        sec, nanosec = split_stamp(now)
        publisher.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))

    node.create_timer(0.01, tick)
    spin_until_sigint(node)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    if sys.argv[1] == "clock":
        clock(float(sys.argv[2]))
    elif sys.argv[1] == "publish":
        publish(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]))
    elif sys.argv[1] == "tick":
        tick(float(sys.argv[2]), int(sys.argv[3]))
    else:
        count(sys.argv[2])
