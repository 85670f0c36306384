"""review on what a plant PC leaves behind: the split parts of a run read as one; a file cut
short by a killed recorder read up to its damage, saying how much was recovered and where
it stopped; files with nothing usable (empty, not MCAP, cut in its header, foreign,
missing) one clear line and exit status 2, never a traceback.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest
from mcap.writer import Writer
from mcap_files import counts, read_with_rosbags, split_at

from pipe_conveyor_monitor.tools.review import main as review

pytestmark = pytest.mark.ros


def json_report(capsys: pytest.CaptureFixture[str], tmp_path: Path, *files: Path) -> dict[str, Any]:
    path = tmp_path / "report.json"
    assert review([*map(str, files), "--json", str(path)]) == 0
    capsys.readouterr()
    loaded = json.loads(path.read_text(encoding="utf-8"))
    assert isinstance(loaded, dict)
    return loaded


def refusal(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert review(list(argv)) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.splitlines()
    assert line.startswith("review: error: ")
    assert "Traceback" not in captured.err
    return line


def test_the_split_parts_of_a_run_read_as_the_whole(
    feed_steps_recording: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = json_report(capsys, tmp_path, *feed_steps_recording)
    (recording,) = feed_steps_recording
    middle = (read_with_rosbags([recording])[len(read_with_rosbags([recording])) // 2]).log_time_ns
    parts = split_at(recording, middle, tmp_path)
    split = json_report(capsys, tmp_path, *parts)
    assert [f["messages"] for f in split["files"]] != [0, 0]
    assert sum(f["messages"] for f in split["files"]) == sum(f["messages"] for f in whole["files"])
    for key in ("start", "end", "topics", "incidents"):
        assert split[key] == whole[key]


def test_a_file_cut_short_is_read_up_to_its_damage(
    feed_steps_recording: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (recording,) = feed_steps_recording
    cut = tmp_path / "killed.mcap"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) * 6 // 10])
    assert review([str(cut)]) == 0
    text = capsys.readouterr().out
    report = json_report(capsys, tmp_path, cut)
    (entry,) = report["files"]
    assert entry["finished"] is False
    total = sum(counts(read_with_rosbags([recording])).values())
    assert 0.3 * total < entry["messages"] < 0.9 * total
    assert (
        f"killed.mcap: {entry['messages']} messages, unfinished: read until the last record "
        f"is cut short at byte {len(data) * 6 // 10}"
    ) in text
    assert report["duration_s"] < 0.9 * 34.0


@pytest.mark.parametrize(
    ("content", "said"),
    [
        (b"", "empty.mcap: not an MCAP file"),
        (b"particle_size_m,mass_flow_kg_s\n0.03,83.3\n", "empty.mcap: not an MCAP file"),
        (b"\x89MCAP0\r\n\x01\x02", "no messages"),
    ],
    ids=["empty", "csv", "cut-in-its-header"],
)
def test_a_file_with_nothing_usable_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes, said: str
) -> None:
    path = tmp_path / "empty.mcap"
    path.write_bytes(content)
    assert said in refusal(capsys, str(path))


def test_a_recording_of_other_topics_says_it_holds_nothing_of_this_suite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "camera.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="test")
        schema = writer.register_schema("Info", "jsonschema", b"{}")
        channel = writer.register_channel("/camera/info", "json", schema)
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()  # type: ignore[no-untyped-call]
    line = refusal(capsys, str(path))
    assert "no topic of this suite in the recording" in line
    assert "/camera/info" in line


def test_a_missing_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert "cannot read" in refusal(capsys, str(tmp_path / "gone.mcap"))


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_a_fifo_or_a_device_is_refused_by_name_without_being_opened(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    """A FIFO would block the open for good; /dev/zero would never end."""
    path = tmp_path / "recording.mcap"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero")
    assert "recording.mcap: not a regular file" in refusal(capsys, str(path))
