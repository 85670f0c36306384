"""Warning latency: an injected step overload (a 40 N lump on the simulated rig), repeated,
from the stamp of its first sample to the WARN.

    PYTHONPATH=test:bench .venv/bin/python bench/latency.py [--trials 50] [--smoke]
        [--json FILE]

The whole suite runs in this process as ``monitor`` runs it (one scenario of ``--trials``
lumps, 1 s each, 2 s apart); its nodes start once the supervisor and an observer have
matched every publisher, so the rig's first sample is the first received. For each lump:
the stamp latency (the ``exceeds_prediction`` event's own time, i.e. the stamp of the
measurement that opened it, minus the lump's first sample) and the wall latency (when the
event reached the observer, system clock, minus the same stamp). Floor: the debounce plus
the low-pass's group delay at 0 Hz. Target: p99 of the wall latency <= floor + 20 ms.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from common import Result, arguments, report
from diagnostic_msgs.msg import DiagnosticStatus
from model_probe import values
from ros_harness import RosHarness
from scenario_files import LUMP_FORCE_N, STEADY_FEED
from scipy import signal
from suite_run import start_suite

from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.detection.overload import DetectionLimits
from pipe_conveyor_monitor.nodes.executors import MonitorExecutor
from pipe_conveyor_monitor.nodes.qos import EVENT_QOS

FIRST_LUMP_S, LUMP_S, SPACING_S = 2.5, 1.0, 2.0
MARGIN_S = 0.020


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=50)
    options = arguments(__doc__, parser)
    trials = 2 if options.smoke else options.trials
    arrivals: list[tuple[DiagnosticStatus, int]] = []

    def arrived(status: DiagnosticStatus) -> None:
        if (values(status)["state"], values(status)["rule"]) == ("opened", "exceeds_prediction"):
            arrivals.append((status, time.time_ns()))

    with tempfile.TemporaryDirectory() as directory, RosHarness(MonitorExecutor) as ros:
        path = scenario(Path(directory) / "lumps.yaml", trials)
        ros.node("events").create_subscription(
            DiagnosticStatus, "/supervisor/overload", arrived, EVENT_QOS
        )
        run = start_suite(ros, path, Path(directory) / "recordings")
        ros.spin_until(
            lambda: len(arrivals) >= trials,
            awaiting=f"{trials} warnings",
            timeout_s=FIRST_LUMP_S + trials * SPACING_S + 30.0,
        )
        first = run.first_sample_s()
        run.stop_publishers()
    onsets = first + FIRST_LUMP_S + SPACING_S * np.arange(trials)
    stamp = np.array([float(values(s)["time_s"]) for s, _ in arrivals[:trials]]) - onsets
    wall = np.array([ns / 1e9 for _, ns in arrivals[:trials]]) - onsets
    floor = floor_s()
    rows = []
    for name, latencies in (("stamp", stamp), ("wall", wall)):
        for q in (50, 99):
            value = 1e3 * float(np.percentile(latencies, q))
            targeted = name == "wall" and q == 99
            rows.append(
                Result(
                    benchmark="latency",
                    figure=f"{name} latency p{q}, {trials} lumps",
                    value=value,
                    unit="ms",
                    floor=1e3 * floor,
                    target=f"<= floor + {1e3 * MARGIN_S:g} ms" if targeted else "",
                    met=value <= 1e3 * (floor + MARGIN_S) if targeted else None,
                    note="floor: debounce + group delay" if targeted else "",
                )
            )
    report(rows, options.json)


if __name__ == "__main__":
    main()
