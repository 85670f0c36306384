"""Warning latency: an injected step overload (a 40 N lump on the simulated rig), repeated,
from the stamp of its first sample to the WARN; plain, and while the recorder splits its
file every second and enforces retention over 10,000 stored files.

    PYTHONPATH=test:bench .venv/bin/python bench/latency.py [--trials 50]
        [--stored-files 10000] [--smoke] [--json FILE]

The whole suite runs in this process as ``monitor`` runs it (one scenario of ``--trials``
lumps, 1 s each, 2 s apart); its nodes start once the supervisor and an observer have
matched every publisher, so the rig's first sample is the first received. For each lump:
the stamp latency (the ``exceeds_prediction`` event's own time, i.e. the stamp of the
measurement that opened it, minus the lump's first sample) and the wall latency (when the
event reached the observer, system clock, minus the same stamp). Floor: the debounce plus
the low-pass's group delay at 0 Hz. Target: p99 of the wall latency <= floor + 20 ms, in
both runs. In the second, the recording directory holds ``--stored-files`` finished files of
the supervisor's (1 KiB each, 20 days old), ``recording.split_duration`` is 1 s and
``recording.max_total_size`` a little below their total, so every split scans them all and
deletes the oldest.
"""

from __future__ import annotations

import argparse
import datetime
import os
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from common import Result, arguments, report
from diagnostic_msgs.msg import DiagnosticStatus
from model_probe import values
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from scenario_files import LUMP_FORCE_N, STEADY_FEED
from scipy import signal
from suite_run import start_suite

from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.core.units import seconds
from pipe_conveyor_monitor.detection.overload import DetectionLimits
from pipe_conveyor_monitor.nodes.executors import node_executor
from pipe_conveyor_monitor.nodes.process import share_the_interpreter
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS

FIRST_LUMP_S, LUMP_S, SPACING_S = 2.5, 1.0, 2.0
MARGIN_S = 0.020
STORED_BYTES = 1024
STEM = "pipe_conveyor_supervisor"  # the default prefix and the supervisor's identity


def scenario(path: Path, trials: int) -> Path:
    lumps = [
        {
            "kind": "lump",
            "start": FIRST_LUMP_S + k * SPACING_S,
            "duration": LUMP_S,
            "force": LUMP_FORCE_N,
        }
        for k in range(trials)
    ]
    duration = FIRST_LUMP_S + trials * SPACING_S + 1.0
    path.write_text(yaml.safe_dump({"duration": duration, "feed": [STEADY_FEED], "events": lumps}))
    return path


def floor_s() -> float:
    """Debounce + the 20 Hz 4th-order low-pass's group delay near 0 Hz (at 1 kHz)."""
    design = LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=1000.0)
    _, delay = signal.group_delay(signal.sos2tf(design.sections()), w=[1e-4])
    return DetectionLimits().debounce + float(delay[0]) / 1000.0


def store_old_files(directory: Path, count: int) -> int:
    """``count`` finished-looking files of the supervisor's in ``directory``, 20 days old;
    their total size, bytes.
    """
    directory.mkdir(parents=True)
    days_ago = time.time() - 20 * 86400.0
    for k in range(count):
        started = datetime.datetime.fromtimestamp(days_ago + k, tz=datetime.UTC)
        path = directory / f"{STEM}_{started:%Y%m%dT%H%M%SZ}_{k:03d}.mcap"
        path.write_bytes(bytes(STORED_BYTES))
        os.utime(path, (days_ago + k, days_ago + k))
    return count * STORED_BYTES


def latencies(
    trials: int, directory: Path, overrides: Sequence[Parameter[Any]] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """(stamp, wall) latencies (s) of ``trials`` lumps, recording to ``directory``."""
    arrivals: list[tuple[DiagnosticStatus, int]] = []

    def arrived(status: DiagnosticStatus) -> None:
        if (values(status)["state"], values(status)["rule"]) == ("opened", "exceeds_prediction"):
            arrivals.append((status, time.time_ns()))

    with RosHarness(node_executor) as ros:
        path = scenario(directory.parent / f"{directory.name}.yaml", trials)
        ros.node("events").create_subscription(
            DiagnosticStatus, "/supervisor/overload", arrived, EVENT_QOS
        )
        run = start_suite(ros, path, directory, overrides)
        ros.spin_until(
            lambda: len(arrivals) >= trials,
            awaiting=f"{trials} warnings",
            timeout_s=FIRST_LUMP_S + trials * SPACING_S + 30.0,
        )
        first = run.first_sample_s()
        run.stop_publishers()
    onsets = first + FIRST_LUMP_S + SPACING_S * np.arange(trials)
    stamp = np.array([float(values(s)["time_s"]) for s, _ in arrivals[:trials]]) - onsets
    wall = np.array([seconds(ns) for _, ns in arrivals[:trials]]) - onsets
    return stamp, wall


def main() -> None:
    share_the_interpreter()  # as monitor and every node's process do
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--stored-files", type=int, default=10_000)
    options = arguments(__doc__, parser)
    trials = 1 if options.smoke else options.trials
    stored = 100 if options.smoke else options.stored_files
    floor = floor_s()
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        plain = latencies(trials, Path(scratch) / "plain")
        busy_directory = Path(scratch) / "busy"
        total = store_old_files(busy_directory, stored)
        busy = latencies(
            trials,
            busy_directory,
            [
                Parameter("recording.split_duration", value=1.0),
                Parameter("recording.max_total_size", value=total - 50 * STORED_BYTES),
            ],
        )
        left = len(list(busy_directory.glob(f"{STEM}_*.mcap")))
    for run, (stamp, wall) in (
        (f"{trials} lumps", plain),
        (f"{trials} lumps, splitting every 1 s over {stored} stored files", busy),
    ):
        for name, measured in (("stamp", stamp), ("wall", wall)):
            for q in (50, 99):
                value = 1e3 * float(np.percentile(measured, q))
                targeted = name == "wall" and q == 99
                rows.append(
                    Result(
                        benchmark="latency",
                        figure=f"{name} latency p{q}, {run}",
                        value=value,
                        unit="ms",
                        floor=1e3 * floor,
                        target=f"<= floor + {1e3 * MARGIN_S:g} ms" if targeted else "",
                        met=value <= 1e3 * (floor + MARGIN_S) if targeted else None,
                        note="floor: debounce + group delay" if targeted else "",
                    )
                )
    print(f"latency: {stored} files stored before the busy run, {left} after it")
    report(rows, options.json)


if __name__ == "__main__":
    main()
