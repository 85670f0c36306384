"""The supervisor as its own process, recording a steady stream: killed with SIGKILL, the
unfinished file still holds every message older than about a second; SIGTERM finishes it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from mcap_files import counts, read_linearly, read_with_rosbags
from rclpy.serialization import deserialize_message
from ros_harness import RosHarness
from std_msgs.msg import Float64

from pipe_conveyor_monitor.nodes.qos import STREAM_QOS

RATE_HZ = 200.0
TOPIC = "/crash/feed/mass_flow"  # a contract topic in the supervisor's namespace
FLUSH_PERIOD_S = 0.5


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
    """Publishes 0, 1, 2, ... on TOPIC at RATE_HZ, remembering when each went out."""

    def __init__(self, ros: RosHarness) -> None:
        self.ros = ros
        node = ros.node("steady")
        self.publisher = node.create_publisher(Float64, TOPIC, STREAM_QOS)
        self.sent_at: list[float] = []
        self.timer = node.create_timer(1.0 / RATE_HZ, self._publish)
        self.timer.cancel()

    def _publish(self) -> None:
        self.publisher.publish(Float64(data=float(len(self.sent_at))))
        self.sent_at.append(time.monotonic())

    def run(self, seconds: float) -> None:
        self.ros.spin_until(
            lambda: self.publisher.get_subscription_count() > 0,
            awaiting="the supervisor subscribed",
            timeout_s=30.0,
        )
        self.timer.reset()
        until = time.monotonic() + seconds
        self.ros.spin_until(lambda: time.monotonic() >= until, awaiting=f"{seconds} s of stream")
        self.timer.cancel()


def recording(tmp_path: Path) -> Path:
    (path,) = sorted((tmp_path / "recordings").glob("*.mcap"))
    return path


def test_sigkill_loses_at_most_the_last_second(
    ros: RosHarness, supervisor: subprocess.Popen[bytes], tmp_path: Path
) -> None:
    stream = SteadyPublisher(ros)
    stream.run(3.0)
    killed_at = time.monotonic()
    supervisor.send_signal(signal.SIGKILL)
    supervisor.wait(timeout=10)
    found = read_linearly(recording(tmp_path))
    assert found.error is not None  # no summary, no footer: the file was never finished
    recorded = {
        int(deserialize_message(m.data, Float64).data)
        for topic, m in found.messages
        if topic == TOPIC
    }
    # DDS discovery: until the supervisor's reader has matched the publisher (a few ms after
    # the publisher saw it), messages go nowhere; count from the first one recorded
    first = min(recorded)
    assert first < RATE_HZ * 0.5
    old_enough = [
        k for k, t in enumerate(stream.sent_at) if k >= first and killed_at - t > 2 * FLUSH_PERIOD_S
    ]
    assert len(old_enough) > RATE_HZ
    assert set(old_enough) <= recorded
    lost = len(stream.sent_at) - first - len(recorded)
    print(f"SIGKILL after {len(stream.sent_at)} messages at {RATE_HZ:g} Hz: {lost} lost")
    assert lost <= 2 * FLUSH_PERIOD_S * RATE_HZ + 10


def test_sigterm_finishes_the_file_with_every_message(
    ros: RosHarness, supervisor: subprocess.Popen[bytes], tmp_path: Path
) -> None:
    stream = SteadyPublisher(ros)
    stream.run(1.0)
    path_ready = tmp_path / "recordings"
    ros.spin_until(lambda: any(path_ready.glob("*.mcap")), awaiting="the recording file")
    ros.spin_until(lambda: time.monotonic() - stream.sent_at[-1] > 0.5, awaiting="delivery")
    supervisor.send_signal(signal.SIGTERM)
    output, _ = supervisor.communicate(timeout=15)
    assert supervisor.returncode == 0, output.decode()
    recorded = read_with_rosbags([recording(tmp_path)])  # through the summary
    # samples sent while DDS discovery was still matching the two arrive a little later,
    # re-sent by the reliable writer (or, rarely, the very first is gone); from the first
    # recorded on, none is missing and none is doubled
    values = sorted(int(r.message.data) for r in recorded if r.topic == TOPIC)
    assert values[0] < RATE_HZ * 0.5
    assert values == list(range(values[0], len(stream.sent_at)))
    assert counts(recorded)[TOPIC] == len(values)
