"""The supervisor as its own process, recording a steady stream. It writes the file out while
it runs, so SIGKILL leaves an unfinished file that still holds an unbroken run of messages;
SIGTERM finishes the file with every message it had written.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_files import read_linearly, read_with_rosbags
from rclpy.serialization import deserialize_message
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

pytestmark = pytest.mark.process

RATE_HZ = 200.0
TOPIC = "/crash/feed/mass_flow"  # a contract topic in the supervisor's namespace
FLUSH_PERIOD_S = 0.5
MAX_LOST_AT_SIGKILL = round(2 * FLUSH_PERIOD_S * RATE_HZ)
"""What SIGKILL may cost: the flush period not yet written out, and as much again still on
its way into a busy recorder; a recorder that wrote only at the end would lose it all."""


@pytest.fixture
def supervisor(tmp_path: Path) -> Iterator[subprocess.Popen[bytes]]:
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipe_conveyor_monitor.nodes.supervisor",
            "--ros-args",
            "-r",
            "__ns:=/crash",
            "-p",
            f"recording.directory:={tmp_path / 'recordings'}",
            "-p",
            f"recording.flush_period:={FLUSH_PERIOD_S}",
        ],
        env=os.environ | {"PYTHONPATH": str(Path(__file__).parents[2])},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    yield process
    if process.poll() is None:
        process.kill()
    process.communicate(timeout=10)  # reaps it and closes its output pipe


class SteadyPublisher:
    """Publishes 0, 1, 2, ... on TOPIC at RATE_HZ, up to ``limit`` messages if one is set."""

    def __init__(self, ros: RosHarness, limit: int | None = None) -> None:
        self.ros = ros
        self.limit = limit
        node = ros.node("steady")
        self.publisher = node.create_publisher(Float64, TOPIC, STREAM_QOS)
        self.sent = 0
        self.timer = node.create_timer(1.0 / RATE_HZ, self._publish)
        self.timer.cancel()

    def _publish(self) -> None:
        if self.limit is not None and self.sent >= self.limit:
            self.timer.cancel()
            return
        self.publisher.publish(Float64(data=float(self.sent)))
        self.sent += 1

    def start(self) -> None:
        self.ros.spin_until(
            lambda: self.publisher.get_subscription_count() > 0,
            awaiting="the supervisor subscribed",
            timeout_s=30.0,
        )
        self.timer.reset()


def recording(tmp_path: Path) -> Path:
    (path,) = sorted((tmp_path / "recordings").glob("*.mcap"))
    return path


def recorded_so_far(tmp_path: Path) -> list[int]:
    """The stream's values in the file as it is now on disk (a linear read, as after a crash)."""
    paths = sorted((tmp_path / "recordings").glob("*.mcap"))
    if not paths:
        return []
    return [
        int(deserialize_message(m.data, Float64).data)
        for topic, m in read_linearly(paths[0]).messages
        if topic == TOPIC
    ]


def unbroken(values: list[int]) -> bool:
    """Sorted, the values are consecutive from the smallest: none missing, none doubled.

    Sorted, because samples sent while DDS discovery was still matching publisher and
    recorder arrive late, re-sent by the reliable writer (the oldest may be gone for good).
    """
    ordered = sorted(values)
    return bool(ordered) and ordered == list(range(ordered[0], ordered[0] + len(ordered)))


def test_sigkill_leaves_an_unfinished_file_with_what_was_written_out_unbroken(
    ros: RosHarness, supervisor: subprocess.Popen[bytes], tmp_path: Path
) -> None:
    stream = SteadyPublisher(ros)
    stream.start()
    # the recorder writes the file out on its own, long before any shutdown
    ros.spin_until(
        lambda: len(recorded_so_far(tmp_path)) >= RATE_HZ,
        awaiting="a second of stream written out",
        timeout_s=30.0,
    )
    on_disk = len(recorded_so_far(tmp_path))
    supervisor.send_signal(signal.SIGKILL)
    supervisor.wait(timeout=10)
    found = read_linearly(recording(tmp_path))
    assert found.error is not None  # no summary, no footer: the file was never finished
    values = [
        int(deserialize_message(m.data, Float64).data)
        for topic, m in found.messages
        if topic == TOPIC
    ]
    assert len(values) >= on_disk
    assert unbroken(values)
    # DDS discovery decides when the first message arrives: count from the first recorded
    lost = stream.sent - min(values) - len(values)
    print(f"SIGKILL after {stream.sent} messages at {RATE_HZ:g} Hz: {lost} lost")
    assert lost <= MAX_LOST_AT_SIGKILL, f"{lost} of {stream.sent} lost"


def test_sigterm_finishes_the_file_with_every_message_it_wrote(
    ros: RosHarness, supervisor: subprocess.Popen[bytes], tmp_path: Path
) -> None:
    count = int(RATE_HZ)
    stream = SteadyPublisher(ros, limit=count)
    stream.start()
    ros.spin_until(
        lambda: count - 1 in recorded_so_far(tmp_path),
        awaiting="the last message written out",
        timeout_s=30.0,
    )
    written_out = set(recorded_so_far(tmp_path))
    supervisor.send_signal(signal.SIGTERM)
    output, _ = supervisor.communicate(timeout=15)
    assert supervisor.returncode == 0, output.decode()
    recorded = read_with_rosbags([recording(tmp_path)])  # through the summary
    values = [int(r.message.data) for r in recorded if r.topic == TOPIC]
    assert unbroken(values)
    assert max(values) == count - 1
    assert written_out <= set(values)  # nothing written out before the stop is lost at it
    with recording(tmp_path).open("rb") as file:  # the finished file's own count agrees
        summary = make_reader(file).get_summary()
    assert summary is not None
    assert summary.statistics is not None
    (channel,) = [c.id for c in summary.channels.values() if c.topic == TOPIC]
    assert summary.statistics.channel_message_counts[channel] == len(values)
