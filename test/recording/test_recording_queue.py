"""The recorder's queue: the message path hands over and goes on; what it handed over is
written in order; what does not fit while the disk hangs is counted as not written, never
silently gone.
"""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from mcap_files import read_with_rosbags
from recorder_inputs import SPEC, TOPIC, FakeWallClock, force
from waiting import wait_until

from pipe_conveyor_monitor.recording import files
from pipe_conveyor_monitor.recording.mcap_recorder import McapRecorder, RecordingSettings
from pipe_conveyor_monitor.recording.recording_queue import RecordingQueue

pytestmark = pytest.mark.unit


def queue_in(directory: Path, capacity: int) -> RecordingQueue:
    recording = RecordingQueue(
        McapRecorder(RecordingSettings(directory=directory), FakeWallClock()), capacity=capacity
    )
    recording.add_channel(SPEC)
    return recording


def test_what_is_handed_over_is_written_in_order(tmp_path: Path) -> None:
    recording = queue_in(tmp_path, capacity=1000)
    for k in range(500):
        recording.write(TOPIC, force(float(k)), log_time_ns=k, publish_time_ns=k)
    recording.close()
    recorded = read_with_rosbags(list(recording.status.files))
    assert [r.message.wrench.force.x for r in recorded] == [float(k) for k in range(500)]
    assert (recording.status.written, recording.status.not_written) == (500, 0)


def test_a_hung_disk_never_blocks_the_hand_over_and_the_overflow_is_counted(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    answering = threading.Event()
    real_write = files.write_to_fd
    monkeypatch.setattr(
        files, "write_to_fd", lambda fd, data: answering.wait() and real_write(fd, data)
    )
    recording = queue_in(tmp_path, capacity=100)
    for k in range(1000):  # returns at once each time, though nothing reaches the disk
        recording.write(TOPIC, force(float(k)), log_time_ns=k, publish_time_ns=k)
    status = recording.status  # asking never waits either
    assert status.written == 0
    assert status.not_written >= 1000 - 100 - 1  # the queue held 100, the thread one more
    answering.set()
    recording.close()
    written = len(read_with_rosbags(list(recording.status.files)))
    assert written == recording.status.written
    assert recording.status.written + recording.status.not_written == 1000


def test_the_chunk_is_written_out_every_flush_period_without_new_messages(
    tmp_path: Path,
) -> None:
    recording = queue_in(tmp_path, capacity=10)
    recording.write(TOPIC, force(1.0), log_time_ns=1, publish_time_ns=1)
    wait_until(lambda: recording.status.written == 1, awaiting="the flush of its own")
    recording.close()
