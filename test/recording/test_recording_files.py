"""The recorder's files: names that cannot collide, one owner per name, true counts and
backed-off retries on a filesystem that fills, and retention.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from mcap_files import read_linearly, read_with_rosbags
from recorder_inputs import SECOND, SPEC, TOPIC, FakeWallClock, force
from small_filesystem import small_filesystem

from pipe_conveyor_monitor.recording.files import RetentionSettings, StoredFile, expired
from pipe_conveyor_monitor.recording.mcap_recorder import McapRecorder, RecordingSettings

pytestmark = pytest.mark.unit

DAY = 86400.0


def recorder(
    directory: Path,
    clock: FakeWallClock,
    file_clock_s: FakeWallClock | None = None,
    **settings: object,
) -> McapRecorder:
    """A recorder of one topic named and paced by ``clock``; its files aged by
    ``file_clock_s`` (the same clock unless given).
    """
    files_clock = file_clock_s or clock
    recording = McapRecorder(
        RecordingSettings(directory=directory, identity="a_supervisor", **settings),  # type: ignore[arg-type]
        clock,
        file_clock_s=lambda: files_clock() / 1e9,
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
    assert list(second.take_notices()) == [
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
        assert recording.take_notices()[-1].startswith("recording again, to ")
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
    assert any(n.startswith(f"deleted {old}") for n in recording.take_notices())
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
    (line,) = [n for n in recording.take_notices() if n.startswith("deleted")]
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


YEAR = 365 * DAY


def test_retention_ages_files_by_the_wall_clock_whatever_clock_names_them(
    tmp_path: Path,
) -> None:
    """A replay's /clock two years ahead: nothing a wall-clock age would keep goes, neither
    the directory's earlier files nor this run's own.
    """
    wall = FakeWallClock()
    replayed = FakeWallClock()
    replayed.now = wall.now + int(2 * YEAR * 1e9)
    earlier = {
        "pipe_conveyor_a_supervisor_20251201T000000Z_000_incident.mcap": 10 * DAY,
        "pipe_conveyor_a_supervisor_20251205T000000Z_000.mcap": DAY,
    }
    for name, age in earlier.items():
        (tmp_path / name).write_bytes(b"earlier")
        os.utime(tmp_path / name, (wall.now / 1e9 - age,) * 2)
    recording = recorder(
        tmp_path,
        replayed,
        wall,
        retention=RetentionSettings(max_age_s=30 * DAY, incident_retention_s=YEAR),
    )
    recording.note_incident(True)
    recording.write(TOPIC, force(1.0), log_time_ns=replayed.now, publish_time_ns=0)
    recording.close()
    (own,) = recording.status.files
    assert own.name == "pipe_conveyor_a_supervisor_20271206T054640Z_000_incident.mcap"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*earlier, own.name])
    assert not [n for n in recording.take_notices() if n.startswith("deleted")]


def test_the_recorder_ages_files_by_the_real_wall_clock_by_default(tmp_path: Path) -> None:
    replayed = FakeWallClock()
    replayed.now = time.time_ns() + int(2 * YEAR * 1e9)
    recording = McapRecorder(
        RecordingSettings(
            directory=tmp_path,
            identity="a_supervisor",
            retention=RetentionSettings(max_age_s=DAY, incident_retention_s=DAY),
        ),
        replayed,
    )
    recording.add_channel(SPEC)
    recording.write(TOPIC, force(1.0), log_time_ns=replayed.now, publish_time_ns=0)
    recording.close()
    (own,) = recording.status.files
    assert own.exists()


def test_two_replays_of_one_recording_into_one_directory_keep_both_files(
    tmp_path: Path,
) -> None:
    """Same replayed clock, same start, an incident in each: the second file takes the next
    index instead of being renamed over the first's incident file.
    """
    kept: list[Path] = []
    for value in (1.0, 2.0):
        clock = FakeWallClock()
        recording = recorder(tmp_path, clock)
        recording.note_incident(True)
        recording.write(TOPIC, force(value), log_time_ns=clock.now, publish_time_ns=0)
        recording.close()
        kept.extend(recording.status.files)
    assert [p.name for p in kept] == [
        "pipe_conveyor_a_supervisor_20251206T054640Z_000_incident.mcap",
        "pipe_conveyor_a_supervisor_20251206T054640Z_001_incident.mcap",
    ]
    assert [[r.message.wrench.force.x for r in read_with_rosbags([p])] for p in kept] == [
        [1.0],
        [2.0],
    ]


def test_an_incident_name_taken_meanwhile_is_never_replaced(tmp_path: Path) -> None:
    clock = FakeWallClock()
    recording = recorder(tmp_path, clock)
    recording.note_incident(True)
    recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    (path,) = recording.status.files
    squatter = path.with_name(path.stem + "_incident.mcap")
    squatter.write_bytes(b"another file")
    recording.close()
    assert squatter.read_bytes() == b"another file"
    assert recording.status.files == (path,)
    assert [r.message.wrench.force.x for r in read_with_rosbags([path])] == [1.0]
    assert any(
        n.startswith(f"{path} holds an incident but keeps its name")
        for n in recording.take_notices()
    )


def test_a_budget_smaller_than_one_file_keeps_the_newest_and_says_what_it_deleted(
    tmp_path: Path,
) -> None:
    clock = FakeWallClock()
    recording = recorder(
        tmp_path, clock, split_seconds=1.0, retention=RetentionSettings(max_total_bytes=1000)
    )
    for k in range(4):
        recording.write(TOPIC, force(float(k)), log_time_ns=clock.now, publish_time_ns=0)
        clock.now += 2 * SECOND
    recording.close()
    created = recording.status.files
    assert len(created) == 4
    left = list(tmp_path.iterdir())
    assert left == [created[-1]]
    deleted = [n for n in recording.take_notices() if n.startswith("deleted")]
    assert [n.split(" ")[1] for n in deleted] == [str(p) for p in created[:-1]]


def test_a_symlink_planted_at_the_lock_creates_nothing_outside_the_directory(
    tmp_path: Path,
) -> None:
    directory, outside = tmp_path / "recordings", tmp_path / "outside"
    directory.mkdir()
    outside.mkdir()
    (directory / "pipe_conveyor_a_supervisor.lock").symlink_to(outside / "planted")
    clock = FakeWallClock()
    recording = recorder(directory, clock)
    assert not recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    recording.close()
    assert list(outside.iterdir()) == []
    status = recording.status
    assert not status.ok
    assert status.message.startswith(f"cannot open a recording in {directory}: ")
    assert "pipe_conveyor_a_supervisor.lock" in status.message


def test_a_symlink_planted_at_the_next_file_name_is_passed_over(tmp_path: Path) -> None:
    outside = tmp_path / "outside"
    outside.mkdir()
    clock = FakeWallClock()
    name = "pipe_conveyor_a_supervisor_20251206T054640Z_000.mcap"
    (tmp_path / name).symlink_to(outside / "planted.mcap")
    recording = recorder(tmp_path, clock)
    recording.write(TOPIC, force(1.0), log_time_ns=clock.now, publish_time_ns=0)
    recording.close()
    assert list(outside.iterdir()) == []
    (path,) = recording.status.files
    assert path.name == "pipe_conveyor_a_supervisor_20251206T054640Z_001.mcap"
