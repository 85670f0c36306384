"""Reading MCAP files back in tests with independent readers: rosbags (through the summary,
decoding with the file's own definitions) and mcap's stream reader (linearly, record by record,
as a truncated file must be read).
"""

from __future__ import annotations

import collections
import dataclasses
import io
import json
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from rosbags.highlevel import AnyReader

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


def split_at(path: Path, at_ns: int, directory: Path) -> list[Path]:
    """The file as two, as the recorder's split parts would be: messages logged before
    ``at_ns`` in the first, the rest in the second; schemas, channels and metadata in both.
    """
    parts = [directory / f"{path.stem}_part{k}.mcap" for k in (0, 1)]
    with path.open("rb") as stream, parts[0].open("wb") as first, parts[1].open("wb") as second:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        writers, channel_ids = [], []
        for output in (first, second):
            writer = Writer(output)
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
                writer.add_metadata(record.name, dict(record.metadata))
            writers.append(writer)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            part = int(message.log_time >= at_ns)
            writers[part].add_message(
                channel_ids[part][channel.id],
                message.log_time,
                message.data,
                message.publish_time,
                message.sequence,
            )
        for writer in writers:
            writer.finish()  # type: ignore[no-untyped-call]
    return parts
