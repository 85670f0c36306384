"""Reading MCAP files back in tests with independent readers: rosbags (through the summary,
decoding with the file's own definitions) and mcap's stream reader (linearly, record by record,
as a truncated file must be read).
"""

from __future__ import annotations

import collections
import dataclasses
import io
import struct
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader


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
