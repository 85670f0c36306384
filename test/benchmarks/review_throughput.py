"""Throughput (MB/s) and peak memory of ``review`` on a large recording, beside rosbags
reading the same file, and the timing error of ``replay``.

    PYTHONPATH=.:test .venv/bin/python test/benchmarks/review_throughput.py \
        SOURCE.mcap [--size-gb 1.0] [--keep FILE.mcap] [--replay-s 60]

The large recording is SOURCE (a recording of the monitor) repeated end to end until it
reaches ``--size-gb``, written by the suite's own recorder (its chunk size and compression):
each copy's log times, header stamps and incident times shifted by whole seconds, so that it
reads as one long run with an incident in every copy. Each reader runs as its own process;
peak resident memory comes from getrusage. rosbags is timed twice: iterating the raw
messages, and deserialising every one. The replay plays the first ``--replay-s`` s of SOURCE
with no subscriber and prints how late its messages went out. A benchmark, not a test:
nothing here asserts.
"""

from __future__ import annotations

import argparse
import math
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message

from pipe_conveyor_monitor.recording.mcap_recorder import (
    ChannelSpec,
    McapRecorder,
    RecordingSettings,
)

REPO = Path(__file__).parents[2]
NS_PER_S = 1_000_000_000
GIB = 1024**3
STAMPED = {
    "geometry_msgs/msg/WrenchStamped",
    "geometry_msgs/msg/Vector3Stamped",
    "diagnostic_msgs/msg/DiagnosticArray",
    "rcl_interfaces/msg/Log",
}
"""Types whose CDR starts with a builtin_interfaces/Time (after the 4-byte encapsulation)."""
TIME_KEYS = ("time_s", "start_s", "end_s")

ROSBAGS_RAW = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
with AnyReader([Path(sys.argv[1])]) as reader:
    n = sum(1 for _ in reader.messages())
print(n)
"""
ROSBAGS_DECODED = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
with AnyReader([Path(sys.argv[1])]) as reader:
    n = 0
    for connection, _, raw in reader.messages():
        reader.deserialize(raw, connection.msgtype)
        n += 1
print(n)
"""


def shifted(type_name: str, data: bytes, shift_s: int) -> bytes:
    """The message with its stamp (and an overload event's times) ``shift_s`` s later."""
    if type_name in STAMPED:
        (sec,) = struct.unpack_from("<i", data, 4)
        return data[:4] + struct.pack("<i", sec + shift_s) + data[8:]
    if type_name == "diagnostic_msgs/msg/DiagnosticStatus":
        status = deserialize_message(data, DiagnosticStatus)
        for kv in status.values:
            if kv.key in TIME_KEYS and kv.value:
                kv.value = f"{float(kv.value) + shift_s:.6f}"
        return bytes(serialize_message(status))
    return data


def write_large(source: Path, target: Path, size_bytes: int) -> tuple[int, int]:
    """SOURCE repeated into one file of at least ``size_bytes``; (copies, messages)."""
    with source.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        assert summary.statistics is not None
        stats = summary.statistics
        span_s = math.ceil((stats.message_end_time - stats.message_start_time) / NS_PER_S) + 1
        channels = {c.id: c for c in summary.channels.values()}
        schemas = summary.schemas
        messages = [
            (channels[m.channel_id].topic, schemas[channels[m.channel_id].schema_id].name, m)
            for _, _, m in reader.iter_messages(log_time_order=True)
        ]
    now = [messages[0][2].log_time]
    settings = RecordingSettings(
        directory=target.parent, prefix=target.stem, split_bytes=4 * GIB, split_seconds=1e9
    )
    recorder = McapRecorder(settings, lambda: now[0])
    for channel in channels.values():
        schema = schemas[channel.schema_id]
        recorder.add_channel(
            ChannelSpec(
                topic=channel.topic,
                type_name=schema.name,
                definition=schema.data.decode(),
                offered_qos=channel.metadata.get("offered_qos_profiles", ""),
            )
        )
    copies = written = 0
    while True:
        shift_s = copies * span_s
        for topic, type_name, message in messages:
            now[0] = message.log_time + shift_s * NS_PER_S
            recorder.write(topic, shifted(type_name, message.data, shift_s), now[0], now[0])
            written += 1
        copies += 1
        recorder.flush()
        (path,) = recorder.status.files or (None,)
        if path is not None and path.stat().st_size >= size_bytes:
            break
    recorder.close()
    (path,) = recorder.status.files
    path.rename(target)
    return copies, written


MEASURE = """
import resource, subprocess, sys, time
started = time.perf_counter()
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)
print(time.perf_counter() - started, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""
"""Runs a command as its only child: its wall time (s) and peak resident memory (KiB)."""


def measured(command: list[str]) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MiB) of ``command``, run on its own."""
    result = subprocess.run(
        [sys.executable, "-c", MEASURE, *command],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    wall, peak_kib = result.stdout.split()
    return float(wall), int(peak_kib) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="a recording of the monitor")
    parser.add_argument("--size-gb", type=float, default=1.0)
    parser.add_argument(
        "--keep", type=Path, help="write the large file here and keep it (used as it is if there)"
    )
    parser.add_argument("--replay-s", type=float, default=60.0)
    arguments = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))

    with tempfile.TemporaryDirectory() as scratch:
        large = arguments.keep or Path(scratch) / "large.mcap"
        if large.exists():
            print(f"recording: {large} as it is")
        else:
            started = time.perf_counter()
            copies, messages = write_large(arguments.source, large, int(arguments.size_gb * GIB))
            print(
                f"recording: {messages} messages ({copies} copies of {arguments.source.name}), "
                f"written in {time.perf_counter() - started:.0f} s"
            )
        size_mb = large.stat().st_size / 1e6
        print(f"recording: {size_mb:.0f} MB")
        python = sys.executable
        runs = [
            ("review", [python, "-m", "pipe_conveyor_monitor.tools.review", str(large)]),
            ("rosbags, raw messages", [python, "-c", ROSBAGS_RAW, str(large)]),
            ("rosbags, every message deserialised", [python, "-c", ROSBAGS_DECODED, str(large)]),
        ]
        print(f"{'reader':38} {'wall s':>8} {'MB/s':>8} {'peak MiB':>9}")
        for name, command in runs:
            wall, peak = measured(command)
            print(f"{name:38} {wall:8.1f} {size_mb / wall:8.1f} {peak:9.0f}")

    end = str(arguments.replay_s)
    command = [python, "-m", "pipe_conveyor_monitor.tools.replay", str(arguments.source)]
    result = subprocess.run(
        [*command, "--end", end], capture_output=True, text=True, check=True, cwd=REPO
    )
    print(f"replay of the first {end} s of {arguments.source.name}: {result.stdout.strip()}")


if __name__ == "__main__":
    main()
