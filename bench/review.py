"""Throughput (MB/s) and peak memory of ``review`` summarising large recordings, beside
rosbags' ``AnyReader`` reading the same file in the same run.

    PYTHONPATH=test:bench .venv/bin/python bench/review.py [--sizes-mb 100 1000 10000]
        [--source FILE.mcap] [--peers-up-to-mb 1000] [--repeats 3] [--smoke] [--json FILE]

The source is a recording of ``monitor`` on its default scenario (made first, unless
``--source`` names one); the smallest recording is the source repeated end to end until it
reaches its size, written by the suite's own recorder (its chunk size and compression),
each copy's log times, header stamps and incident times shifted by whole seconds, so that it
reads as one long run with an incident in every copy, and the source's metadata records
written as the supervisor writes them (its settings at the start, at the finish every
incident of every copy in the incidents record); the larger ones are that file repeated
chunk by chunk (``large_recordings``). Each reader runs as its own process (the peers
on the files up to ``--peers-up-to-mb``: at 10 GB they take over an hour);
peak resident memory comes from getrusage. Review and the ceiling run ``--repeats`` times
on each file, one after the other (this machine's speed wanders by 1.5 x within minutes):
the shortest time of each, the largest peak. rosbags is timed iterating the raw messages (the
floor: reading, no decoding) and deserialising every one; small-mcap's ``read_message``
likewise (CRCs checked); the ceiling is reading the file and decompressing its chunks,
nothing else. Targets: review >= 100 MB/s and >= 0.5 x the ceiling, peak memory <= 300 MB,
not slower than either peer. Also: ``review --rrd`` of the smallest file (the report and
every signal written for rerun), and how late ``replay`` publishes the source's messages
against their due time (no subscriber).
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

from common import REPO, Result, arguments, report
from diagnostic_msgs.msg import DiagnosticStatus
from large_recordings import repeated
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.recording.mcap_file import ChannelSpec
from pipe_conveyor_monitor.recording.mcap_recorder import (
    McapRecorder,
    RecordingSettings,
)

TARGET_MB_S, TARGET_PEAK_MIB = 100.0, 300.0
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
DECOMPRESS_ONLY = """
import os, sys
import numpy as np
import zstandard
from pipe_conveyor_monitor.review.mcap_reading import read_index
path = sys.argv[1]
size = os.path.getsize(path)
with open(path, "rb") as stream:
    decompressor = zstandard.ZstdDecompressor()
    head = 53  # a zstd chunk record's head: opcode, length, times, sizes, CRC, name, length
    total = 0
    for chunks in read_index(stream, size).chunks.tables(stream, size):
        rows = chunks.in_file_order()
        offsets = chunks.offset[rows].astype(np.int64)
        lengths = chunks.length[rows].astype(np.int64)
        first = 0
        while first < len(rows):
            last = int(np.searchsorted(offsets, offsets[first] + 16 * 2**20, "left"))
            last = max(last - 1, first + 1)
            base = int(offsets[first])
            span = int(offsets[last - 1] + lengths[last - 1]) - base
            block = memoryview(os.pread(stream.fileno(), span, base))
            for k in range(first, last):
                at = int(offsets[k]) - base
                total += len(decompressor.decompress(block[at + head : at + int(lengths[k])]))
            first = last
print(total)
"""
"""The ceiling: the file read in 16 MiB blocks and every chunk decompressed, nothing else
(the summary read as review reads it)."""
SMALL_MCAP_RAW = """
import sys
from small_mcap import read_message
with open(sys.argv[1], "rb") as stream:
    n = sum(1 for _ in read_message(stream, validate_crc=True))
print(n)
"""
"""small-mcap, a peer reader: every message raw, CRCs checked (as review checks them)."""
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
        records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    now = [messages[0][2].log_time]
    settings = RecordingSettings(
        directory=target.parent, prefix=target.stem, split_bytes=64 * GIB, split_seconds=1e9
    )
    recorded = [json.loads(text) for _, text in sorted(records.pop("incidents", {}).items())]
    incidents: dict[str, str] = {}

    def closing() -> dict[str, dict[str, str]]:
        return {"incidents": incidents}

    recorder = McapRecorder(settings, lambda: now[0], closing_metadata=closing)
    for name, record in records.items():
        recorder.set_metadata(name, record)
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
        for incident in recorded:
            shifted_incident = incident | {
                key: incident[key] + shift_s for key in TIME_KEYS if incident.get(key)
            }
            incidents[f"{len(incidents):07d}"] = json.dumps(shifted_incident)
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


def source_recording(directory: Path, smoke: bool) -> Path:
    """A recording of ``monitor`` on the default scenario (smoke: on a 4 s lump scenario)."""
    command = [str(REPO / ".venv" / "bin" / "monitor"), "--output", str(directory)]
    if smoke:
        scenario = directory / "lump.yaml"
        scenario.write_text(
            "duration: 4.0\nfeed: [{time: 0.0, particle_size: 0.03, mass_flow: 83.3}]\n"
            "events: [{kind: lump, start: 1.5, duration: 1.0, force: 40.0}]\n",
            encoding="utf-8",
        )
        command += ["--scenario", str(scenario)]
    made = subprocess.run(command, capture_output=True, text=True, check=False)
    if made.returncode != 0:
        raise SystemExit(f"review: the source recording failed: {made.stderr[-2000:]}")
    (path,) = directory.glob("*.mcap")
    return path


def best_of(repeats: int, commands: list[list[str]]) -> list[tuple[float, float]]:
    """Each command run ``repeats`` times, in turn with the others: its shortest wall time
    (s) and its largest peak memory (MiB).
    """
    runs = [[measured(command) for command in commands] for _ in range(repeats)]
    return [
        (min(run[k][0] for run in runs), max(run[k][1] for run in runs))
        for k in range(len(commands))
    ]


def rows_for(large: Path, copies: int, peers: bool, repeats: int) -> list[Result]:
    """The rows of review and the ceiling (best of ``repeats``, in turn) and (``peers``) of
    rosbags and small-mcap on ``large``.
    """
    size_mb = large.stat().st_size / 1e6
    python = sys.executable
    (review_s, review_mib), (ceiling_s, _) = best_of(
        repeats,
        [
            [python, "-m", "pipe_conveyor_monitor.tools.review", str(large)],
            [python, "-c", DECOMPRESS_ONLY, str(large)],
        ],
    )
    speed, ceiling = size_mb / review_s, size_mb / ceiling_s
    label = f"{size_mb:.0f} MB ({copies} copies)"
    rows = [
        Result(
            benchmark="review",
            figure=f"reading and decompressing only (the ceiling), {label}",
            value=ceiling,
            unit="MB/s",
        ),
        Result(
            benchmark="review",
            figure=f"review peak memory, {label}",
            value=review_mib,
            unit="MiB",
            target=f"<= {TARGET_PEAK_MIB:g} MiB",
            met=review_mib <= TARGET_PEAK_MIB,
        ),
    ]
    met = speed >= TARGET_MB_S and speed >= 0.5 * ceiling
    note = f"{review_s:.1f} s; floor: reading and decompressing only ({ceiling_s:.1f} s)"
    if peers:
        for name, script in (
            ("rosbags AnyReader raw", ROSBAGS_RAW),
            ("small-mcap read_message raw, CRCs checked", SMALL_MCAP_RAW),
        ):
            peer_s, peer_mib = measured([python, "-c", script, str(large)])
            met = met and speed >= size_mb / peer_s
            rows.append(
                Result(
                    benchmark="review",
                    figure=f"{name}, {label}",
                    value=size_mb / peer_s,
                    unit="MB/s",
                    floor=ceiling,
                    note=f"peak {peer_mib:.0f} MiB",
                )
            )
        decoded_s, decoded_mib = measured([python, "-c", ROSBAGS_DECODED, str(large)])
        note += (
            f"; rosbags deserialising each: {size_mb / decoded_s:.1f} MB/s, {decoded_mib:.0f} MiB"
        )
    target = f">= {TARGET_MB_S:g} MB/s, >= 0.5 x the ceiling" + (", >= the peers" if peers else "")
    review_row = Result(
        benchmark="review",
        figure=f"review, {label}",
        value=speed,
        unit="MB/s",
        floor=ceiling,
        target=target,
        met=met,
        note=note,
    )
    return [review_row, *rows]


def rrd_row(large: Path, copies: int, review_s: float) -> Result:
    """``review --rrd`` of ``large``: the signals written as an .rrd, the report beside it."""
    size_mb = large.stat().st_size / 1e6
    with tempfile.TemporaryDirectory() as scratch:
        rrd = Path(scratch) / "review.rrd"
        command = [sys.executable, "-m", "pipe_conveyor_monitor.tools.review", str(large)]
        wall_s, peak_mib = measured([*command, "--rrd", str(rrd)])
        rrd_mb = rrd.stat().st_size / 1e6
    return Result(
        benchmark="review",
        figure=f"review --rrd, {size_mb:.0f} MB ({copies} copies)",
        value=wall_s,
        unit="s",
        floor=review_s,
        note=f"the report alone {review_s:.1f} s; {rrd_mb:.0f} MB of .rrd; peak {peak_mib:.0f} MiB",
    )


def replay_row(source: Path, seconds: float) -> Result:
    """How late ``replay`` publishes the first ``seconds`` of ``source`` (no subscriber)."""
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "pipe_conveyor_monitor.tools.replay",
            str(source),
            "--end",
            str(seconds),
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO,
    )
    line = result.stdout.strip().splitlines()[-1]
    p99 = float(line.split("p99 ")[1].split(" ms")[0])
    return Result(
        benchmark="review",
        figure=f"replay of {seconds:g} s of the source, p99 lateness against the due time",
        value=p99,
        unit="ms",
        note=line,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes-mb", type=float, nargs="+", default=[100.0, 1000.0, 10000.0])
    parser.add_argument("--source", type=Path, help="a recording of the monitor")
    parser.add_argument(
        "--peers-up-to-mb",
        type=float,
        default=1000.0,
        help="time rosbags and small-mcap on the files up to this size (MB; at 10 GB they "
        "take over an hour)",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="runs of review and of the ceiling on each file, in turn: the best of them",
    )
    options = arguments(__doc__, parser)
    sizes = [2.0, 5.0] if options.smoke else sorted(options.sizes_mb)
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        source = options.source or source_recording(Path(scratch), options.smoke)
        base = Path(scratch) / "base.mcap"
        source_copies, _ = write_large(source, base, int(sizes[0] * 1e6))
        for size_mb in sizes:
            large = Path(scratch) / f"large_{size_mb:g}.mcap"
            copies = source_copies * repeated(base, large, int(size_mb * 1e6))
            these = rows_for(
                large,
                copies,
                peers=size_mb <= options.peers_up_to_mb,
                repeats=1 if options.smoke else options.repeats,
            )
            rows += these
            if size_mb == sizes[0]:  # the signals of the smallest file to rerun
                review_s = large.stat().st_size / 1e6 / these[0].value
                rows.append(rrd_row(large, copies, review_s))
            large.unlink()
        rows.append(replay_row(source, 2.0 if options.smoke else 30.0))
    report(rows, options.json)


if __name__ == "__main__":
    main()
