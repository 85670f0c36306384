"""The supervisor's recording beside others and under load: two conveyors' supervisors in
one directory keep apart files; what a flood makes it lose is counted and reported.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from mcap_files import counts, read_with_rosbags
from model_probe import values
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.qos import EVENT_QOS, SENSOR_QOS, STREAM_QOS
from pipe_conveyor_monitor.nodes.spinning import SpinTimeoutError
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.recording import files
from pipe_conveyor_monitor.tools.review import main as review_main

pytestmark = pytest.mark.process

REPO = Path(__file__).parents[2]
FLOOD = 30_000
MARK_ATTEMPTS = 10
WARN = DiagnosticStatus.WARN


def taken(node: SupervisorNode, topic: str) -> int:
    """How many messages of ``topic`` the supervisor has taken so far."""
    entry = node.losses().get(topic)
    return 0 if entry is None else entry.taken


def all_taken(nodes: dict[str, SupervisorNode], count: int) -> bool:
    """Every supervisor (by namespace) has taken ``count`` forces of its namespace."""
    return all(taken(n, f"{ns}/belt/lateral_force") >= count for ns, n in nodes.items())


def supervisor(
    ros: RosHarness, namespace: str, directory: Path, *more: Parameter[Any]
) -> SupervisorNode:
    return ros.add(
        SupervisorNode(
            context=ros.context,
            namespace=namespace,
            parameter_overrides=[
                Parameter("recording.directory", value=str(directory)),
                Parameter("diagnostic_period", value=0.2),
                *more,
            ],
        )
    )


def publish_force(probe: Node, publisher: Publisher[WrenchStamped], newtons: float) -> None:
    """A force of gauge_0 stamped now by ``probe``'s clock."""
    message = WrenchStamped()
    message.header.stamp = probe.get_clock().now().to_msg()
    message.header.frame_id = "gauge_0"
    message.wrench.force.x = newtons
    publisher.publish(message)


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
            publish_force(probe, publisher, float(k))
        ros.spin_until(  # one at a time: best effort on loopback loses none then
            functools.partial(all_taken, nodes, k + 1), awaiting=f"force {k} taken by both"
        )
    for node in nodes.values():
        ros.executor.remove_node(node)
        node.destroy_node()
    for ns, node in nodes.items():
        (path,) = node.recorder_status().files
        assert path.name.startswith(f"pipe_conveyor_{ns[1:]}_supervisor_")
        topics = counts(read_with_rosbags([path]))
        assert all(
            t.startswith(f"{ns}/") or t in ("/diagnostics", "/parameter_events", "/rosout")
            for t in topics
        ), topics
        assert topics[f"{ns}/belt/lateral_force"] == 50


def test_every_file_retention_deletes_is_logged_also_at_shutdown(
    ros: RosHarness, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A budget below one file (each file is split after its first chunk): the newest file
    is kept, every other file's deletion is in the node's log, the last one at shutdown.
    """
    node = supervisor(
        ros,
        "/budget",
        tmp_path,
        Parameter("recording.max_total_size", value=1000),
        Parameter("recording.split_size", value=1024),
        Parameter("recording.flush_period", value=0.05),
    )
    probe = ros.node("probe")
    publisher = probe.create_publisher(WrenchStamped, "/budget/belt/lateral_force", SENSOR_QOS)
    ros.spin_until(lambda: publisher.get_subscription_count() > 0, awaiting="a subscription")
    for k in range(4):
        publish_force(probe, publisher, float(k))
        ros.spin_until(
            functools.partial(
                lambda sent: taken(node, "/budget/belt/lateral_force") >= sent, k + 1
            ),
            awaiting=f"force {k} taken",
        )
    ros.spin_until(lambda: len(node.recorder_status().files) >= 3, awaiting="three files")
    ros.executor.remove_node(node)
    node.destroy_node()
    created = node.recorder_status().files
    assert list(tmp_path.iterdir()) == [created[-1]]
    log = capfd.readouterr().err
    for path in created[:-1]:
        assert f"deleted {path} (" in log, (path, log)


class Flood:
    """test/flood_publisher.py in a process of its own, driven a command at a time, flooding
    the force topic in the namespace of ``supervisor``.
    """

    def __init__(self, ros: RosHarness, supervisor: SupervisorNode) -> None:
        namespace = supervisor.get_namespace()
        self._ros, self._supervisor = ros, supervisor
        self._topic = f"{namespace}/belt/lateral_force"
        self.process = subprocess.Popen(
            [sys.executable, str(REPO / "test" / "flood_publisher.py"), namespace, str(FLOOD)],
            env=os.environ | {"PYTHONPATH": str(REPO)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        self._first_taken = 0

    def matched(self) -> None:
        """Return once its publisher and the supervisor's subscription matched both ways."""
        assert self._read() == "matched"
        (recording,) = [s for s in self._supervisor.subscriptions if s.topic_name == self._topic]
        self._ros.spin_until(
            lambda: recording.get_publisher_count() > 0, awaiting="the flood's publisher matched"
        )

    def command(self, line: str) -> int:
        """The count of messages published once it carried out ``line``."""
        assert self.process.stdin is not None
        self.process.stdin.write(f"{line}\n")
        self.process.stdin.flush()
        return int(self._read())

    def mark(self) -> int:
        """One message, sent again until the supervisor took one: the number taken."""
        for _ in range(MARK_ATTEMPTS):
            if (number := self._one_taken()) is not None:
                return number
        raise AssertionError(f"none of {MARK_ATTEMPTS} marks was taken")

    def close(self) -> None:
        """End the process (at the end of its input; killed if it does not end)."""
        try:
            assert self.process.stdin is not None
            self.process.stdin.close()
            self.process.wait(timeout=10)
        finally:
            if self.process.poll() is None:
                self.process.kill()
            assert self.process.stdout is not None
            self.process.stdout.close()

    def _read(self) -> str:
        assert self.process.stdout is not None
        return self.process.stdout.readline().strip()

    def _one_taken(self) -> int | None:
        """One message sent: its number once the supervisor took it, None if it was dropped."""
        number = self.command("one")
        if self._topic not in self._supervisor.losses():
            self._first_taken = number  # none taken yet: the losses count from this one
        try:
            self._ros.spin_until(lambda: self._highest_taken() >= number, awaiting="a mark taken")
        except SpinTimeoutError:
            return None  # best effort
        return number

    def _highest_taken(self) -> int:
        """The highest message number (from 1) the supervisor took of the flood's."""
        losses = self._supervisor.losses().get(self._topic)
        return 0 if losses is None else self._first_taken + losses.taken + losses.missed - 1


def test_messages_a_flood_makes_it_lose_are_counted_and_reported(
    ros: RosHarness, tmp_path: Path
) -> None:
    node = supervisor(ros, "/load", tmp_path)
    statuses: list[DiagnosticStatus] = []
    ros.node("probe").create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
    )
    topic = "/load/belt/lateral_force"
    flood = Flood(ros, node)
    try:
        flood.matched()
        flood.mark()  # the losses are counted from the first message taken ...
        flood.command("flood")
        published = flood.mark()  # ... to the last
    finally:
        flood.close()

    def warned() -> list[DiagnosticStatus]:
        return [s for s in statuses if s.name == "/load/supervisor: recording" and s.level == WARN]

    ros.spin_until(lambda: bool(warned()), awaiting="the recording's warning of the losses")
    ros.executor.remove_node(node)
    node.destroy_node()
    recorded = counts(read_with_rosbags(list(node.recorder_status().files)))[topic]
    missed = node.losses()[topic].missed
    print(f"\n  flood of {published}: recorded {recorded}, reported lost {missed}")
    assert missed > 0  # the supervisor could not keep up: that is the point of the flood
    assert abs((published - recorded) - missed) <= 0.01 * published
    assert f"on {topic} since the previous report" in warned()[0].message


def test_a_hung_disk_never_stops_detection_and_loses_nothing_once_it_answers(
    ros: RosHarness, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every write to the recording blocks (an NFS server gone, a dying disk): the overload
    is still an ERROR on time, the statuses keep coming; once the disk answers, every
    message is in the file.
    """
    answering = threading.Event()
    real_write = files.write_to_fd

    def hung_write(fd: int, data: memoryview) -> int:
        answering.wait()
        return real_write(fd, data)

    monkeypatch.setattr(files, "write_to_fd", hung_write)
    statuses: list[DiagnosticStatus] = []
    events: list[DiagnosticStatus] = []
    probe = ros.node("probe")
    probe.create_subscription(
        DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), STREAM_QOS
    )
    probe.create_subscription(DiagnosticStatus, "supervisor/overload", events.append, EVENT_QOS)
    forces = probe.create_publisher(WrenchStamped, "belt/lateral_force", SENSOR_QOS)
    node = supervisor(ros, "/", tmp_path)
    ros.spin_until(lambda: forces.get_subscription_count() > 0, awaiting="the supervisor")
    for k in range(200):
        publish_force(probe, forces, 20.0 if k < 100 else 300.0)
        ros.executor.spin_once(timeout_sec=0.0)
    ros.spin_until(
        lambda: any(values(e)["rule"] == "absolute_limit" for e in events),
        awaiting="the ERROR while the disk hangs",
    )
    reported = len(statuses)
    ros.spin_until(lambda: len(statuses) > reported + 8, awaiting="statuses while it hangs")
    answering.set()
    ros.executor.remove_node(node)
    node.destroy_node()  # finishes the file, now that the disk answers
    recorded = counts(read_with_rosbags(sorted(tmp_path.glob("*.mcap"))))
    assert recorded["/belt/lateral_force"] == 200


def test_another_supervisors_latched_events_are_recorded_with_their_origin_not_as_incidents(
    ros: RosHarness, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A supervisor in the same domain and namespace has raised an overload; a second one
    starting later receives it (transient local) and records it: its review lists it apart,
    with the other's run, and counts no incident of its own.
    """
    first = supervisor(ros, "/", tmp_path / "first")
    probe = ros.node("probe")
    events: list[DiagnosticStatus] = []
    probe.create_subscription(DiagnosticStatus, "/supervisor/overload", events.append, EVENT_QOS)
    measured = probe.create_publisher(WrenchStamped, "/belt/lateral_force", SENSOR_QOS)
    ros.spin_until(lambda: measured.get_subscription_count() > 0, awaiting="the subscription")
    publish_force(probe, measured, 400.0)
    ros.spin_until(lambda: bool(events), awaiting="the first supervisor's overload")
    second = supervisor(ros, "/", tmp_path / "second")
    ros.spin_until(
        lambda: "/supervisor/overload" in second.losses(),
        awaiting="the second supervisor taking the first one's event",
    )
    for node in (first, second):
        ros.executor.remove_node(node)
        node.destroy_node()
    report_path = tmp_path / "r.json"
    assert review_main([*map(str, second.recorder_status().files), "--json", str(report_path)]) == 0
    text = capsys.readouterr().out
    assert "incidents (0):" in text
    assert "events of another supervisor (1), not this conveyor's incidents:" in text
    report = json.loads(report_path.read_text(encoding="utf-8"))
    (foreign,) = report["foreign_events"]
    assert foreign["run"] == values(events[0])["run"]
    assert foreign["message"].startswith("opened: absolute_limit on gauge_0")
    assert review_main(list(map(str, first.recorder_status().files))) == 0
    assert "incidents (1):" in capsys.readouterr().out
