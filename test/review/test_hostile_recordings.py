"""review, replay and calibrate on files a disk or a person got wrong: a chunk whose bytes
flipped is named and skipped, the chunks after it read; files built to break a reader
(lengths of 2^40 and 2^63, chunks declaring 2^60 bytes, decompression bombs) are one line
and exit status 2 when nothing of them can be used; a footer pointing anywhere is read
linearly and said; messages that are not of their type (cut short, a garbage definition, a
suite topic of another type) are counted and named. Never a traceback, and the reading
process stays within a bound of memory whatever the file claims.
"""

from __future__ import annotations

import functools
import json
import random
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import lz4.frame  # type: ignore[import-untyped]
import pytest
import zstandard
from mcap.opcode import Opcode
from mcap_files import chunk_offsets, flipped_chunk, force, small_recording, without_topic
from rclpy.serialization import serialize_message
from std_msgs.msg import String

pytestmark = pytest.mark.process

BIN = Path(sys.prefix) / "bin"
PEAK_MEMORY = Path(__file__).parents[1] / "peak_memory.py"
MAGIC = b"\x89MCAP0\r\n"
PEAK_RSS_BOUND_KB = 200_000
"""What a reading process may take whatever a file claims (it takes 68-80 MB on each file
here; a 1 GiB bomb decompressed would take over 1 GB)."""
COMMAND_TIMEOUT_S = 60.0
FOOTER_BYTES = 29


def run(command: str, *arguments: str, tmp_path: Path) -> tuple[int, str, str, int]:
    """The installed command on ``arguments``: exit status, stdout, stderr, and the peak
    resident memory of its process (kB, from the kernel's rusage of that process alone).
    """
    peak = tmp_path / f"{command}.peak"
    result = subprocess.run(
        [sys.executable, str(PEAK_MEMORY), str(peak), str(BIN / command), *arguments],
        capture_output=True,
        text=True,
        check=False,
        timeout=COMMAND_TIMEOUT_S,
    )
    return result.returncode, result.stdout, result.stderr, int(peak.read_text(encoding="utf-8"))


def patched(path: Path, at: int, data: bytes) -> Path:
    content = bytearray(path.read_bytes())
    content[at : at + len(data)] = data
    path.write_bytes(bytes(content))
    return path


@functools.cache
def gibibyte_of_zeros(compression: str) -> bytes:
    """1 GiB of zeros compressed (a MiB at a time: never held whole)."""
    piece, pieces = bytes(1 << 20), 1024
    if compression == "zstd":
        zstd = zstandard.ZstdCompressor(level=1).compressobj(size=len(piece) * pieces)
        return b"".join(zstd.compress(piece) for _ in range(pieces)) + zstd.flush()
    lz4_frame = lz4.frame.LZ4FrameCompressor()
    data = lz4_frame.begin() + b"".join(lz4_frame.compress(piece) for _ in range(pieces))
    return bytes(data + lz4_frame.flush())


def bomb_chunk(compression: str, declared: int) -> bytes:
    """A chunk record whose data decompress to 1 GiB of zeros, declaring ``declared``
    bytes.
    """
    data = gibibyte_of_zeros(compression)
    name = compression.encode()
    content = (
        struct.pack("<QQQII", 1000 * 10**9, 1001 * 10**9, declared, 0, len(name))
        + name
        + struct.pack("<Q", len(data))
        + data
    )
    return struct.pack("<BQ", Opcode.CHUNK, len(content)) + content


def with_chunk(path: Path, chunk: bytes) -> Path:
    """``path`` holding the magic, a header, ``chunk`` and a data end record."""
    header_content = struct.pack("<I", 4) + b"ros2" + struct.pack("<I", 4) + b"test"
    header = struct.pack("<BQ", Opcode.HEADER, len(header_content)) + header_content
    data_end = struct.pack("<BQI", Opcode.DATA_END, 4, 0)
    path.write_bytes(MAGIC + header + chunk + data_end)
    return path


def written(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def refused(command: str, path: Path, tmp_path: Path, *more: str) -> str:
    """``command`` on ``path``: exit 2, one line on standard error naming the file, no
    traceback, its memory within the bound; the line.
    """
    status, out, err, peak_kb = run(command, *more, str(path), tmp_path=tmp_path)
    assert status == 2, (out, err)
    (line,) = err.splitlines()
    assert line.startswith(f"{command}: error: "), line
    assert str(path) in line, line
    assert peak_kb < PEAK_RSS_BOUND_KB, peak_kb
    return line


UNUSABLE: dict[str, Callable[[Path], Path]] = {
    "random bytes after the magic": lambda p: written(p, MAGIC + random.Random(7).randbytes(65536)),
    "a record length of 2^63": lambda p: written(
        p, MAGIC + struct.pack("<BQ", Opcode.CHUNK, 2**63) + bytes(64)
    ),
    "a record length of 2^40": lambda p: written(
        p, MAGIC + struct.pack("<BQ", Opcode.MESSAGE, 2**40) + bytes(64)
    ),
    "a chunk declaring 2^60 bytes": lambda p: patched(
        small_recording(p), chunk_offsets(p)[0] + 9 + 16, struct.pack("<Q", 2**60)
    ),
    "a zstd bomb declaring its 1 GiB": lambda p: with_chunk(p, bomb_chunk("zstd", 1 << 30)),
    "a zstd bomb declaring 1 kB": lambda p: with_chunk(p, bomb_chunk("zstd", 1000)),
    "an lz4 bomb declaring its 1 GiB": lambda p: with_chunk(p, bomb_chunk("lz4", 1 << 30)),
    "an lz4 bomb declaring 1 kB": lambda p: with_chunk(p, bomb_chunk("lz4", 1000)),
}


@pytest.mark.parametrize("case", list(UNUSABLE))
def test_a_file_built_to_break_the_reader_is_one_line_and_exit_2_in_bounded_memory(
    tmp_path: Path, case: str
) -> None:
    path = UNUSABLE[case](tmp_path / "hostile.mcap")
    assert "no messages" in refused("review", path, tmp_path)


def test_replay_and_calibrate_refuse_them_the_same_way(tmp_path: Path) -> None:
    """They read through the same reader: one case shows it."""
    path = UNUSABLE["a zstd bomb declaring 1 kB"](tmp_path / "hostile.mcap")
    assert "no messages" in refused("replay", path, tmp_path)
    assert "no messages" in refused("calibrate", path, tmp_path, "--mcap")


def test_a_bomb_is_refused_by_what_it_declares(tmp_path: Path) -> None:
    path = UNUSABLE["a zstd bomb declaring its 1 GiB"](tmp_path / "bomb.mcap")
    line = refused("review", path, tmp_path)
    assert "a chunk declaring 1073741824 bytes, over the reader's 64 MiB" in line


@pytest.mark.parametrize("summary_start", [2**40, 2**63 + 5], ids=["past-the-end", "2^63"])
def test_a_footer_pointing_outside_the_file_is_read_linearly_and_said(
    tmp_path: Path, summary_start: int
) -> None:
    path = small_recording(tmp_path / "footer.mcap")
    footer_at = path.stat().st_size - len(MAGIC) - FOOTER_BYTES
    patched(path, footer_at + 9, struct.pack("<Q", summary_start))
    status, out, err, _ = run("review", str(path), tmp_path=tmp_path)
    assert status == 0, err
    assert "footer.mcap: 3 messages, unfinished" in out
    assert (
        f"DAMAGED summary, read linearly: the footer's summary offset {summary_start} is "
        "outside the file"
    ) in out


def test_messages_that_are_not_of_their_type_are_skipped_and_counted(tmp_path: Path) -> None:
    """A message cut short, a garbage definition, a suite topic recorded as another type:
    the report says how many of the topic's messages it could not read, and why.
    """
    cut = small_recording(
        tmp_path / "cut.mcap",
        payloads=[force(1.0, 1000), force(2.0, 1001)[:20], force(3.0, 1002)],
    )
    status, out, err, _ = run(
        "review", str(cut), "--csv", str(tmp_path / "f.csv"), tmp_path=tmp_path
    )
    assert status == 0, err
    assert (
        "UNREADABLE: 1 messages on /belt/lateral_force skipped; the first: /belt/lateral_force "
        "at log time 1001.000000 s, recorded as geometry_msgs/msg/WrenchStamped: "
    ) in out
    text = String()
    text.data = "forty newtons"
    other = small_recording(
        tmp_path / "string.mcap",
        type_name="std_msgs/msg/String",
        payloads=[bytes(serialize_message(text))] * 3,
    )
    status, out, err, _ = run("review", str(other), tmp_path=tmp_path)
    assert status == 0, err
    assert (
        "UNREADABLE: 3 messages on /belt/lateral_force skipped; the first: /belt/lateral_force: "
        "recorded as std_msgs/msg/String, not geometry_msgs/msg/WrenchStamped"
    ) in out
    garbage = small_recording(
        tmp_path / "garbage.mcap", type_name="!!/msg/@@", definition=b"\xff\xfe((("
    )
    status, out, err, _ = run("review", str(garbage), tmp_path=tmp_path)
    assert status == 0, err
    assert "UNREADABLE: 3 messages on /belt/lateral_force skipped" in out
    assert "Traceback" not in err


def test_a_chunk_with_flipped_bytes_is_named_and_the_chunks_after_it_are_read(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    (recording,) = feed_steps_recording
    damaged, chunk, offset, held = flipped_chunk(recording, tmp_path)
    intact_json, damaged_json = tmp_path / "intact.json", tmp_path / "damaged.json"
    assert run("review", str(recording), "--json", str(intact_json), tmp_path=tmp_path)[0] == 0
    status, out, err, _ = run(
        "review", str(damaged), "--json", str(damaged_json), tmp_path=tmp_path
    )
    assert status == 0, err
    intact, report = (
        json.loads(p.read_text(encoding="utf-8")) for p in (intact_json, damaged_json)
    )
    (entry,) = report["files"]
    assert entry["messages"] == intact["files"][0]["messages"] - held
    (lost,) = entry["lost_chunks"]
    assert (lost["offset"], lost["messages"]) == (offset, held)
    assert f"DAMAGED chunk at byte {offset} skipped (" in out
    assert f", {held} messages): " in out
    assert f"lost: {held} messages in 1 damaged chunks; the chunks after them were read" in out
    lost_from, lost_to = chunk.message_start_time / 1e9, chunk.message_end_time / 1e9
    kept = [i["start_s"] for i in intact["incidents"] if not lost_from <= i["start_s"] <= lost_to]
    assert [i["start_s"] for i in report["incidents"]] == kept
    assert kept
    assert report["end"] == intact["end"]


def test_replay_says_what_it_skipped_and_exits_1(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    (recording,) = feed_steps_recording
    damaged, _, offset, held = flipped_chunk(recording, tmp_path)
    status, out, err, _ = run("replay", str(damaged), "--rate", "100", tmp_path=tmp_path)
    assert status == 1, (out, err)
    assert f"replay: DAMAGED chunk at byte {offset} skipped (" in err
    assert f"replay: lost: {held} messages in 1 damaged chunks" in err


def test_a_recording_whose_overload_events_are_gone_still_reports_every_incident(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    """The events lost (a chunk, a full queue, a topic left out of a copy): each finished
    file's incident record still says what happened, typed as the supervisor held it.
    """
    (recording,) = feed_steps_recording
    silent = without_topic(recording, "/supervisor/overload", tmp_path / "no_events.mcap")
    intact_json, silent_json = tmp_path / "intact.json", tmp_path / "silent.json"
    assert run("review", str(recording), "--json", str(intact_json), tmp_path=tmp_path)[0] == 0
    status, _, err, _ = run("review", str(silent), "--json", str(silent_json), tmp_path=tmp_path)
    assert status == 0, err
    intact, silent_report = (
        json.loads(p.read_text(encoding="utf-8")) for p in (intact_json, silent_json)
    )
    assert any(t["name"] == "/supervisor/overload" for t in intact["topics"])
    assert not any(t["name"] == "/supervisor/overload" for t in silent_report["topics"])
    assert silent_report["incidents"] == intact["incidents"]
    assert intact["incidents"]
    assert {i["source"] for i in silent_report["incidents"]} == {"record"}
