"""Reading MCAP files back in tests with independent readers: rosbags (through the summary,
decoding with the file's own definitions) and mcap's stream reader (linearly, record by record,
as a truncated file must be read).
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import io
import json
import shutil
import struct
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from geometry_msgs.msg import WrenchStamped
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader

from pipe_conveyor_monitor.recording.message_definitions import ros2msg_definition

FOXGLOVE = Path(__file__).parent / "foxglove"


@dataclasses.dataclass(frozen=True)
class Recorded:
    topic: str
    log_time_ns: int
    message: Any


def read_with_rosbags(paths: list[Path]) -> list[Recorded]:
    """Every message of the files, decoded by rosbags with the definitions in the files."""
    with AnyReader(paths) as reader:
        return [
            Recorded(connection.topic, time, reader.deserialize(raw, connection.msgtype))
            for connection, time, raw in reader.messages()
        ]


def decode_with_foxglove(paths: list[Path]) -> dict[str, int]:
    """Messages per topic decoded by Foxglove's own TypeScript readers (test/foxglove);
    the test is skipped without Node.js, and fails on any message they cannot decode.
    """
    if shutil.which("node") is None:
        pytest.skip("no Node.js on this machine")
    assert (FOXGLOVE / "node_modules").is_dir(), "run the set-up: npm ci in test/foxglove"
    result = subprocess.run(
        ["node", str(FOXGLOVE / "decode.mjs"), *map(str, paths)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    report = json.loads(result.stdout)
    failures = {t: e["error"] for t, e in report["topics"].items() if e["failed"]}
    assert failures == {}
    return {topic: entry["decoded"] for topic, entry in report["topics"].items()}


def counts(recorded: list[Recorded]) -> dict[str, int]:
    return dict(collections.Counter(r.topic for r in recorded))


@dataclasses.dataclass
class LinearRead:
    """What a record-by-record read of a (possibly truncated) file found."""

    channels: dict[int, Channel]
    messages: list[tuple[str, Message]]
    error: str | None
    """Why reading stopped early (None: the file was read to its end)."""


def read_linearly(path: Path) -> LinearRead:
    """Records in file order (mcap decompresses the chunks), up to the first incomplete one."""
    found = LinearRead({}, [], error=None)
    try:
        for record in StreamReader(io.BytesIO(path.read_bytes())).records:
            if isinstance(record, Channel):
                found.channels[record.id] = record
            elif isinstance(record, Message):
                found.messages.append((found.channels[record.channel_id].topic, record))
    except (McapError, EOFError, ValueError, struct.error) as error:
        found.error = f"{type(error).__name__}: {error}"
    return found


def rewritten(
    path: Path,
    parts: list[Path],
    part_of: Callable[[Channel, Message], int | None],
    metadata_kept: Callable[[str], bool] = lambda _: True,
) -> list[Path]:
    """The file rewritten as ``parts``: each message into the part ``part_of`` names (None:
    left out); schemas, channels and the metadata records ``metadata_kept`` keeps (by name)
    into every part.
    """
    with contextlib.ExitStack() as files:
        reader = make_reader(files.enter_context(path.open("rb")))
        summary = reader.get_summary()
        assert summary is not None
        writers, channel_ids = [], []
        for part in parts:
            writer = Writer(files.enter_context(part.open("wb")))
            writer.start(profile="ros2", library="test")
            schema_ids = {
                schema.id: writer.register_schema(schema.name, schema.encoding, schema.data)
                for schema in summary.schemas.values()
            }
            channel_ids.append(
                {
                    channel.id: writer.register_channel(
                        channel.topic,
                        channel.message_encoding,
                        schema_ids[channel.schema_id],
                        dict(channel.metadata),
                    )
                    for channel in summary.channels.values()
                }
            )
            for record in reader.iter_metadata():
                if metadata_kept(record.name):
                    writer.add_metadata(record.name, dict(record.metadata))
            writers.append(writer)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            index = part_of(channel, message)
            if index is None:
                continue
            writers[index].add_message(
                channel_ids[index][channel.id],
                message.log_time,
                message.data,
                message.publish_time,
                message.sequence,
            )
        for writer in writers:
            writer.finish()  # type: ignore[no-untyped-call]
    return parts


def split_at(path: Path, at_ns: int, directory: Path) -> list[Path]:
    """The file as two, as the recorder's split parts would be: messages logged before
    ``at_ns`` in the first, the rest in the second; schemas, channels and metadata in both.
    """
    parts = [directory / f"{path.stem}_part{k}.mcap" for k in (0, 1)]
    return rewritten(path, parts, lambda _, message: int(message.log_time >= at_ns))


def cut_before(path: Path, at_ns: int, output: Path) -> Path:
    """The file as a crash at ``at_ns`` would have left its messages: those logged before,
    and the metadata of its start but not the incidents record of its finish.
    """
    (copy,) = rewritten(
        path,
        [output],
        lambda _, message: 0 if message.log_time < at_ns else None,
        lambda name: name != "incidents",
    )
    return copy


def without_topic(path: Path, topic: str, output: Path) -> Path:
    """The file without the messages of ``topic`` (its channel and everything else kept)."""
    (copy,) = rewritten(path, [output], lambda channel, _: None if channel.topic == topic else 0)
    return copy


FORCE_TOPIC = "/belt/lateral_force"
WRENCH = "geometry_msgs/msg/WrenchStamped"


def force(value: float, sec: int) -> bytes:
    """A serialized WrenchStamped of gauge_0, ``value`` N, stamped ``sec`` s."""
    message = WrenchStamped()
    message.header.stamp.sec = sec
    message.header.frame_id = "gauge_0"
    message.wrench.force.x = value
    return bytes(serialize_message(message))


def small_recording(
    path: Path,
    *,
    type_name: str = WRENCH,
    definition: bytes | None = None,
    payloads: list[bytes] | None = None,
) -> Path:
    """A finished ros2 MCAP file of ``payloads`` (default: three forces) on the force topic,
    in one chunk.
    """
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(
            type_name,
            "ros2msg",
            ros2msg_definition(type_name).encode() if definition is None else definition,
        )
        channel = writer.register_channel(FORCE_TOPIC, "cdr", schema)
        for k, data in enumerate(payloads or [force(10.0 * k, 1000 + k) for k in range(3)]):
            writer.add_message(channel, (1000 + k) * 10**9, data, (1000 + k) * 10**9)
        writer.finish()  # type: ignore[no-untyped-call]
    return path


def chunk_offsets(path: Path) -> list[int]:
    """Where the file's chunks start, as mcap's own reader finds them in its summary."""
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return sorted(c.chunk_start_offset for c in summary.chunk_indexes)


def flipped_chunk(recording: Path, tmp_path: Path) -> tuple[Path, Chunk, int, int]:
    """A copy of ``recording`` with 8 bytes flipped inside the compressed data of its middle
    chunk: the copy, the intact chunk, its offset and its messages (mcap's own reader on the
    intact file).
    """
    offset = chunk_offsets(recording)[len(chunk_offsets(recording)) // 2]
    with recording.open("rb") as stream:
        stream.seek(offset)
        reader = StreamReader(stream, skip_magic=True, emit_chunks=True)
        chunk = next(r for r in reader.records if isinstance(r, Chunk))
    held = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
    data = bytearray(recording.read_bytes())
    middle = offset + 9 + 8 * 3 + 4 + 4 + len(chunk.compression) + 8 + len(chunk.data) // 2
    for k in range(8):
        data[middle + k] ^= 0xFF
    damaged = tmp_path / "flipped.mcap"
    damaged.write_bytes(bytes(data))
    return damaged, chunk, offset, held
