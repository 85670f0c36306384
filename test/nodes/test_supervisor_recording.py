"""The supervisor's recording beside others and under load: two conveyors' supervisors in
one directory keep apart files; what a flood makes it lose is counted and reported.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from mcap_files import counts, read_with_rosbags
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.qos import SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode

REPO = Path(__file__).parents[2]
FLOOD = 30_000


def supervisor(ros: RosHarness, namespace: str, directory: Path) -> SupervisorNode:
    return ros.add(
        SupervisorNode(
            context=ros.context,
            namespace=namespace,
            parameter_overrides=[
                Parameter("recording.directory", value=str(directory)),
                Parameter("diagnostic_period", value=0.2),
            ],
        )
    )


def test_two_conveyors_supervisors_in_one_directory_keep_apart_files(
    ros: RosHarness, tmp_path: Path
) -> None:
    nodes = {ns: supervisor(ros, ns, tmp_path) for ns in ("/a", "/b")}
    probe = ros.node("probe")
    publishers = {
        ns: probe.create_publisher(WrenchStamped, f"{ns}/belt/lateral_force", SENSOR_QOS)
        for ns in nodes
    }
    ros.spin_until(
        lambda: all(p.get_subscription_count() > 0 for p in publishers.values()),
        awaiting="both supervisors subscribed",
    )
    for k in range(50):
        for publisher in publishers.values():
            message = WrenchStamped()
            message.header.stamp = probe.get_clock().now().to_msg()
            message.header.frame_id = "gauge_0"
            message.wrench.force.x = float(k)
            publisher.publish(message)
        ros.spin_until(lambda: True, awaiting="a spin", timeout_s=1.0)
    ros.spin_until(
        lambda: all(n.recorder_status().written >= 50 for n in nodes.values()),
        awaiting="both recorded the forces",
    )
    for node in nodes.values():
        ros.executor.remove_node(node)
        node.destroy_node()
    for ns, node in nodes.items():
        (path,) = node.recorder_status().files
        assert path.name.startswith(f"pipe_conveyor_{ns[1:]}_supervisor_")
        topics = counts(read_with_rosbags([path]))
        assert all(t.startswith(f"{ns}/") or t == "/diagnostics" for t in topics), topics
        assert topics[f"{ns}/belt/lateral_force"] >= 45  # best effort, on loopback


def test_messages_a_flood_makes_it_lose_are_counted_and_reported(
    ros: RosHarness, tmp_path: Path
) -> None:
    node = supervisor(ros, "/load", tmp_path)
    statuses: list[DiagnosticStatus] = []
    ros.node("probe").create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
    )
    flood = subprocess.Popen(
        [sys.executable, str(REPO / "test" / "flood_publisher.py"), "/load", str(FLOOD)],
        env=os.environ | {"PYTHONPATH": str(REPO)},
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    topic = "/load/belt/lateral_force"
    (recording,) = [s for s in node.subscriptions if s.topic_name == topic]
    try:
        assert flood.stdin is not None
        assert flood.stdout is not None
        assert flood.stdout.readline().strip() == "matched"
        ros.spin_until(
            lambda: recording.get_publisher_count() > 0, awaiting="the flood's publisher matched"
        )
        flood.stdin.write("go\n")
        flood.stdin.flush()
        ros.spin_until(lambda: flood.poll() is not None, awaiting="the flood", timeout_s=120.0)
        published = int(flood.communicate(timeout=10)[0])
    finally:
        if flood.poll() is None:
            flood.kill()
    ros.spin_until(
        lambda: node.losses()[topic].taken + node.losses()[topic].missed >= published - 10,
        awaiting="the last markers taken",
        timeout_s=20.0,
    )
    ros.executor.remove_node(node)
    node.destroy_node()
    recorded = counts(read_with_rosbags(list(node.recorder_status().files)))[topic]
    missed = node.losses()[topic].missed
    print(f"\n  flood of {published}: recorded {recorded}, reported lost {missed}")
    assert missed > 0  # the supervisor could not keep up: that is the point of the flood
    assert abs((published - recorded) - missed) <= 0.01 * published
    warned = [s for s in statuses if s.name == "/load/supervisor: recording" and s.level == b"\x01"]
    assert warned
    assert f"on {topic} since the previous report" in warned[0].message
