"""MCAP files as rosbag2 writes them, read back by rosbags and by mcap's stream reader."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_files import counts, read_linearly, read_with_rosbags
from recorder_inputs import SECOND, SPEC, TOPIC, FakeWallClock, force

from pipe_conveyor_monitor.recording.mcap_recorder import (
    McapRecorder,
    RecordingSettings,
)
from pipe_conveyor_monitor.recording.message_definitions import ros2msg_definition

pytestmark = pytest.mark.unit


def recorder(directory: Path, clock: FakeWallClock, **settings: float) -> McapRecorder:
    recording = McapRecorder(RecordingSettings(directory=directory, **settings), clock)  # type: ignore[arg-type]
    recording.add_channel(SPEC)
    return recording


def test_a_file_is_what_rosbag2_writes_and_decodes_with_its_own_definitions(
    tmp_path: Path,
) -> None:
    clock = FakeWallClock()
    recording = recorder(tmp_path, clock)
    for k in range(50):
        assert recording.write(TOPIC, force(float(k)), log_time_ns=clock.now + k, publish_time_ns=k)
    recording.close()
    (path,) = recording.status.files
    assert path.name == "pipe_conveyor_20251206T054640Z_000.mcap"
    with path.open("rb") as stream:
        reader = make_reader(stream)
        header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == "ros2"
    assert summary is not None
    (schema,) = summary.schemas.values()
    (channel,) = summary.channels.values()
    assert (schema.name, schema.encoding) == ("geometry_msgs/msg/WrenchStamped", "ros2msg")
    assert "MSG: geometry_msgs/Wrench\n" in schema.data.decode()  # as the field names it
    assert (channel.topic, channel.message_encoding) == (TOPIC, "cdr")
    qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
    assert (qos[0]["reliability"], qos[0]["depth"]) == ("best_effort", 1000)
    assert summary.statistics is not None
    assert summary.statistics.message_count == 50
    recorded = read_with_rosbags([path])
    assert [r.message.wrench.force.x for r in recorded] == [float(k) for k in range(50)]
    assert recorded[3].log_time_ns == clock.now + 3
    assert recording.status.written == 50


def test_files_split_by_duration_and_by_size_and_lose_nothing(tmp_path: Path) -> None:
    clock = FakeWallClock()
    recording = recorder(tmp_path / "by_time", clock, split_seconds=10.0)
    for k in range(30):
        recording.write(TOPIC, force(float(k)), log_time_ns=clock.now, publish_time_ns=clock.now)
        clock.now += SECOND
    recording.close()
    assert [p.name[-8:] for p in recording.status.files] == ["000.mcap", "001.mcap", "002.mcap"]
    assert counts(read_with_rosbags(list(recording.status.files))) == {TOPIC: 30}

    by_size = recorder(tmp_path / "by_size", clock, split_bytes=20_000, chunk_bytes=4_000)
    for k in range(2000):
        by_size.write(TOPIC, force(float(k)), log_time_ns=clock.now + k, publish_time_ns=k)
    by_size.close()
    assert len(by_size.status.files) > 2
    assert all(p.stat().st_size < 40_000 for p in by_size.status.files)
    assert counts(read_with_rosbags(list(by_size.status.files))) == {TOPIC: 2000}


def test_what_was_flushed_survives_a_file_that_was_never_finished(tmp_path: Path) -> None:
    clock = FakeWallClock()
    recording = recorder(tmp_path, clock, flush_period_s=0.5)
    for k in range(100):  # 10 ms apart: flushed every 0.5 s
        recording.write(TOPIC, force(float(k)), log_time_ns=clock.now, publish_time_ns=clock.now)
        clock.now += SECOND // 100
    start = clock.now - SECOND
    # read before close(), as if the process had been killed
    found = read_linearly(recording.status.files[0])
    assert found.error is not None  # no footer: the read ran off the end
    log_times = [m.log_time for _, m in found.messages]
    assert log_times == sorted(log_times)
    assert log_times[-1] >= start + SECOND // 2  # everything up to the last flush at 0.5 s
    assert len(log_times) >= 51
    recording.close()


def test_a_removed_directory_is_reported_counted_and_recording_resumes(tmp_path: Path) -> None:
    clock = FakeWallClock()
    directory = tmp_path / "recordings"
    recording = recorder(directory, clock, flush_period_s=0.5, retry_period_s=1.0)
    for _ in range(10):
        recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=clock.now)
    shutil.rmtree(directory)
    clock.now += SECOND
    recording.write(TOPIC, force(2.0), log_time_ns=clock.now, publish_time_ns=clock.now)
    status = recording.status
    assert not status.ok
    assert "was removed while recording" in status.message
    assert not recording.write(TOPIC, force(3.0), log_time_ns=clock.now, publish_time_ns=0)
    assert recording.status.not_written >= 1
    clock.now += 2 * SECOND  # after the retry period: a new file in a re-created directory
    assert recording.write(TOPIC, force(4.0), log_time_ns=clock.now, publish_time_ns=0)
    assert recording.status.ok
    recording.close()
    resumed = recording.status.files[-1]
    assert resumed.parent == directory
    assert [r.message.wrench.force.x for r in read_with_rosbags([resumed])] == [4.0]


def test_a_directory_that_cannot_be_created_is_an_error_not_an_exception(tmp_path: Path) -> None:
    blocker = tmp_path / "occupied"
    blocker.write_text("a file where the directory should be", encoding="utf-8")
    recording = recorder(blocker / "recordings", FakeWallClock())
    assert not recording.write(TOPIC, force(1.0), log_time_ns=0, publish_time_ns=0)
    assert recording.status.not_written == 1
    assert recording.status.message.startswith("cannot open")


@pytest.mark.parametrize(
    ("type_name", "dependencies"),
    [
        ("std_msgs/msg/Float64", []),
        (
            "geometry_msgs/msg/WrenchStamped",
            # depth first, each type's dependencies sorted, named as the fields name them
            [
                "geometry_msgs/Wrench",
                "geometry_msgs/Vector3",
                "std_msgs/Header",
                "builtin_interfaces/Time",
            ],
        ),
    ],
)
def test_a_definition_appends_each_dependency_once(type_name: str, dependencies: list[str]) -> None:
    definition = ros2msg_definition(type_name)
    found = [line[5:] for line in definition.splitlines() if line.startswith("MSG: ")]
    assert found == dependencies
