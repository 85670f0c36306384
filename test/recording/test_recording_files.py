"""The recorder's files: names that cannot collide, one owner per name, true counts and
backed-off retries on a filesystem that fills, and retention.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from mcap_files import read_linearly, read_with_rosbags
from small_filesystem import small_filesystem
from test_mcap_recorder import SECOND, SPEC, TOPIC, FakeWallClock, force

from pipe_conveyor_monitor.recording.files import RetentionSettings, StoredFile, expired
from pipe_conveyor_monitor.recording.mcap_recorder import McapRecorder, RecordingSettings

DAY = 86400.0


def recorder(directory: Path, clock: FakeWallClock, **settings: object) -> McapRecorder:
    recording = McapRecorder(
        RecordingSettings(directory=directory, identity="a_supervisor", **settings),  # type: ignore[arg-type]
        clock,
    )
    recording.add_channel(SPEC)
    return recording


def test_a_file_is_never_opened_over_an_existing_one(tmp_path: Path) -> None:
    clock = FakeWallClock()
    taken = tmp_path / "pipe_conveyor_a_supervisor_20251206T054640Z_000.mcap"
    taken.write_bytes(b"somebody else's")
    recording = recorder(tmp_path, clock)
    recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    recording.close()
    assert taken.read_bytes() == b"somebody else's"
    (path,) = recording.status.files
    assert path.name == "pipe_conveyor_a_supervisor_20251206T054640Z_001.mcap"


def test_a_second_recorder_of_the_same_name_takes_its_own_and_says_so(tmp_path: Path) -> None:
    clock = FakeWallClock()
    first, second = recorder(tmp_path, clock), recorder(tmp_path, clock)
    for recording in (first, second):
        recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    assert list(second.notices) == [
        f"another recorder records as pipe_conveyor_a_supervisor in {tmp_path}: "
        "this one records as pipe_conveyor_a_supervisor-2"
    ]
    first.close()
    second.close()
    assert first.status.files[0].name.startswith("pipe_conveyor_a_supervisor_2025")
    assert second.status.files[0].name.startswith("pipe_conveyor_a_supervisor-2_2025")
    assert len(read_with_rosbags([*first.status.files, *second.status.files])) == 2


def test_a_filesystem_that_fills_is_reported_with_true_counts_and_backed_off_retries(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    clock = FakeWallClock()
    with small_filesystem(tmp_path, 256 * 1024, monkeypatch) as disk:
        with capsys.disabled():
            print(f"\n  recording onto a filling filesystem: {disk.kind}")
        recording = recorder(disk.directory, clock, chunk_bytes=4096, retry_period_s=1.0)
        sent = 0
        while recording.status.ok:  # fill the disk with messages, 10 ms apart
            recording.write(TOPIC, force(float(sent)), log_time_ns=clock.now, publish_time_ns=0)
            sent += 1
            clock.now += SECOND // 100
            recording.flush()
        status = recording.status
        assert "No space left on device" in status.message
        assert "next attempt in 1 s" in status.message
        # the counts are true: what is counted written is in the file, readable to its end
        (full,) = status.files
        found = read_linearly(full)
        assert len(found.messages) == status.written
        assert status.written + status.not_written == sent
        # the disk stays full for a minute of attempts: a few attempts, no file per attempt
        for _ in range(6000):
            clock.now += SECOND // 100
            recording.write(TOPIC, force(0.0), log_time_ns=clock.now, publish_time_ns=0)
        assert "next attempt in 32 s" in recording.status.message  # 1, 2, 4, 8, 16, 32
        assert sorted(p.name for p in disk.directory.glob("*.mcap")) == [full.name]
        # room again: recording resumes in a new file at the next attempt
        disk.free(full)
        clock.now += 33 * SECOND
        assert recording.write(TOPIC, force(7.0), log_time_ns=clock.now, publish_time_ns=0)
        again = recording.status
        assert again.ok, again.message
        assert recording.notices[-1].startswith("recording again, to ")
        recording.close()
        resumed = recording.status.files[-1]
        assert [r.message.wrench.force.x for r in read_with_rosbags([resumed])] == [7.0]


def stored(name: str, size: int, age_days: float, now: float) -> StoredFile:
    return StoredFile(Path(name), size, now - age_days * DAY)


def test_retention_deletes_the_oldest_beyond_size_and_age_and_keeps_incidents() -> None:
    now = 1e9
    files = [
        stored("s_20250101T000000Z_000_incident.mcap", 100, 40, now),
        stored("s_20250102T000000Z_001.mcap", 100, 39, now),
        stored("s_20250201T000000Z_002.mcap", 100, 10, now),
        stored("s_20250202T000000Z_003.mcap", 100, 9, now),
        stored("s_20250203T000000Z_004.mcap", 100, 1, now),
    ]
    settings = RetentionSettings(
        max_total_bytes=250, max_age_s=30 * DAY, incident_retention_s=365 * DAY
    )
    doomed = [(f.path.name, reason) for f, reason in expired(files, now, settings)]
    assert doomed == [
        ("s_20250102T000000Z_001.mcap", "older than 2.592e+06 s"),
        ("s_20250201T000000Z_002.mcap", "over the 250 byte budget"),
        ("s_20250202T000000Z_003.mcap", "over the 250 byte budget"),
    ]  # 200 bytes left: the incident file (kept) and the newest


def test_the_recorder_applies_retention_to_its_own_finished_files_only(tmp_path: Path) -> None:
    clock = FakeWallClock()
    old = tmp_path / "pipe_conveyor_a_supervisor_20240101T000000Z_000.mcap"
    foreign = tmp_path / "pipe_conveyor_a_supervisor_x_20240101T000000Z_000.mcap"
    for path in (old, foreign):
        path.write_bytes(b"old")
        os.utime(path, (clock.now / 1e9 - 400 * DAY,) * 2)
    recording = recorder(tmp_path, clock, retention=RetentionSettings(max_age_s=30 * DAY))
    recording.note_incident(True)
    recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    recording.close()
    assert not old.exists()
    assert foreign.exists()  # another recorder's
    assert any(n.startswith(f"deleted {old}") for n in recording.notices)
    (kept,) = recording.status.files
    assert kept.name.endswith("_000_incident.mcap")


def test_retention_deleting_many_files_says_so_in_one_line(tmp_path: Path) -> None:
    clock = FakeWallClock()
    for k in range(50):
        old = tmp_path / f"pipe_conveyor_a_supervisor_20240101T0000{k:02d}Z_000.mcap"
        old.write_bytes(b"old")
        os.utime(old, (clock.now / 1e9 - 400 * DAY + k,) * 2)
    recording = recorder(tmp_path, clock, retention=RetentionSettings(max_age_s=30 * DAY))
    recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    recording.close()
    (line,) = [n for n in recording.notices if n.startswith("deleted")]
    assert line == (
        f"deleted 50 files (150 bytes) in {tmp_path}, "
        "pipe_conveyor_a_supervisor_20240101T000000Z_000.mcap to "
        "pipe_conveyor_a_supervisor_20240101T000049Z_000.mcap: 50 older than 2.592e+06 s"
    )


def test_a_clean_close_leaves_no_lock_file_behind(tmp_path: Path) -> None:
    clock = FakeWallClock()
    recording = recorder(tmp_path, clock)
    recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    assert [p.suffix for p in tmp_path.iterdir()].count(".lock") == 1
    recording.close()
    assert [p.suffix for p in tmp_path.iterdir()] == [".mcap"]
