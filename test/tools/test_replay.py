"""replay into a fresh supervisor on simulated time: the recording of a monitor run played
back (twice as fast, without the recorded verdicts) raises the same incidents, and the new
recording is stamped with the replayed time, not the wall clock.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

import pytest
from mcap_files import read_with_rosbags
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from rosgraph_msgs.msg import Clock

from pipe_conveyor_monitor.core.units import stamp_ns
from pipe_conveyor_monitor.nodes.supervisor import SupervisorNode
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.report import review

pytestmark = pytest.mark.process

REPLAY = Path(sys.prefix) / "bin" / "replay"  # the command the set-up installs
ONE_SAMPLE_S = 0.01  # forces are published at 100 Hz
NOT_REPLAYED = ("/supervisor/overload", "/rosout", "/parameter_events")
LAST_SECOND_NS = 500_000_000
"""The end of the recording the replay's last incident is clear of (it ends 0.95 s before)."""


def test_a_replayed_recording_raises_the_same_incidents_at_the_recorded_times(
    ros: RosHarness, feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    supervisor = ros.add(
        SupervisorNode(
            context=ros.context,
            parameter_overrides=[
                Parameter("use_sim_time", value=True),
                Parameter("recording.directory", value=str(tmp_path)),
            ],
        )
    )
    player = subprocess.Popen(
        [
            str(REPLAY),
            *map(str, feed_steps_recording),
            "--rate",
            "4",
            "--exclude",
            "/supervisor/overload",
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        ros.spin_until(lambda: player.poll() is not None, awaiting="the replay", timeout_s=90.0)
    finally:
        player.kill()
    out, err = player.communicate()
    assert player.returncode == 0, err
    last_force_ns = max(
        stamp_ns(r.message.header.stamp.sec, r.message.header.stamp.nanosec)
        for r in read_with_rosbags(feed_steps_recording)
        if r.topic == "/belt/lateral_force"
    )
    ros.spin_until(  # the last messages on their way; forces are best effort: the very last
        # may be lost on a loaded machine, and the last incident ends a second before them
        lambda: (supervisor.judged_until_ns or 0) >= last_force_ns - LAST_SECOND_NS,
        awaiting="the recording's last forces judged",
    )
    ros.executor.remove_node(supervisor)
    supervisor.destroy_node()

    original = review(Recordings(feed_steps_recording))
    (replayed_file,) = sorted(tmp_path.glob("*.mcap"))
    replayed = review(Recordings([replayed_file]))
    played = sum(t.count for t in original.topics if t.name not in NOT_REPLAYED)
    assert f"replay: {played} messages;" in out

    assert [(i.rule, i.subject) for i in replayed.incidents] == [
        (i.rule, i.subject) for i in original.incidents
    ]
    for again, raised in zip(replayed.incidents, original.incidents, strict=True):
        assert abs(again.start_s - raised.start_s) <= ONE_SAMPLE_S
        assert again.end_s is not None
        assert raised.end_s is not None
        assert abs(again.end_s - raised.end_s) <= ONE_SAMPLE_S
        assert again.peak == raised.peak

    # stamped with the recording's time: its name (when its first message came, to the
    # second; how far into the recording that is depends on how soon discovery matched)
    # and its log times
    (stamp,) = re.findall(r"_(\d{8}T\d{6}Z)_", replayed_file.name)
    named = datetime.strptime(stamp, "%Y%m%dT%H%M%SZ").replace(tzinfo=UTC).timestamp()
    assert 0.0 <= replayed.first_ns / 1e9 - named < 1.0
    assert original.first_ns - 1e9 <= replayed.first_ns <= replayed.last_ns
    assert replayed.last_ns <= original.last_ns + 1e9


def test_sigint_stops_a_replay_cleanly_with_its_timing_line(
    ros: RosHarness, feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    ticks: list[Clock] = []
    ros.node("listener").create_subscription(Clock, "/clock", ticks.append, 10)
    player = subprocess.Popen(
        [
            str(REPLAY),
            *map(str, feed_steps_recording),
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        ros.spin_until(lambda: len(ticks) > 10, awaiting="the replay playing", timeout_s=30.0)
        player.send_signal(signal.SIGINT)
        out, err = player.communicate(timeout=20)
    finally:
        player.kill()
    assert player.returncode == 0, err
    assert "Traceback" not in err
    (line,) = out.splitlines()
    found = re.match(r"replay: (\d+) messages; late", line)
    assert found is not None, line
    assert 10 < int(found.group(1)) < sum(1 for _ in Recordings(feed_steps_recording).messages())
