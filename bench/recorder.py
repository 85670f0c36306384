"""The supervisor recording a flood of force messages from another process, beside a bare
rclpy raw subscriber on EventsExecutor receiving the same flood in the same run.

    PYTHONPATH=test .venv/bin/python bench/recorder.py [--rates 1000 5000 10000 20000]
        [--seconds 5] [--smoke] [--json FILE]

Per rate: the paced publisher (bench/bare.py) publishes belt/lateral_force best effort for
``--seconds``, once to the bare counter and once to the ``supervisor`` command (defaults,
recording to a temporary directory); the supervisor's share is what its MCAP file holds, read
back from the file's summary. Target: >= 0.9 x the bare share at every rate, and all of them
at 10,000 msg/s.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from common import BENCH, REPO, Result, arguments, recorded_counts, report

TOPIC = "/belt/lateral_force"
ZERO_LOSS_RATE = 10_000


def published(rate: float, seconds: float) -> int:
    """Run the publisher to its end; the count it sent."""
    out = subprocess.run(
        [sys.executable, str(BENCH / "bare.py"), "publish", TOPIC, str(rate), str(seconds)],
        capture_output=True,
        text=True,
        check=True,
        timeout=seconds + 60,
    )
    return int(out.stdout.split()[-1])


def bare_share(rate: float, seconds: float) -> tuple[int, int]:
    """(sent, received) with the bare counter."""
    counter = subprocess.Popen(
        [sys.executable, str(BENCH / "bare.py"), "count", TOPIC],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert counter.stdout is not None
    counter.stdout.readline()  # ready
    sent = published(rate, seconds)
    counter.send_signal(signal.SIGINT)
    received = int(counter.stdout.read().split()[-1])
    counter.wait(timeout=30)
    return sent, received


def supervisor_share(rate: float, seconds: float) -> tuple[int, int]:
    """(sent, recorded) with the supervisor recording."""
    with tempfile.TemporaryDirectory() as directory:
        supervisor = subprocess.Popen(
            [
                str(REPO / ".venv" / "bin" / "supervisor"),
                "--ros-args",
                "-p",
                f"recording.directory:={directory}",
                "-p",
                "stale_timeout:=600.0",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            sent = published(rate, seconds)
        finally:
            supervisor.send_signal(signal.SIGINT)
            supervisor.wait(timeout=60)
        recorded = recorded_counts(Path(directory)).get(TOPIC, 0)
    return sent, recorded


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[1000, 5000, 10000, 20000])
    parser.add_argument("--seconds", type=float, default=5.0)
    options = arguments(__doc__, parser)
    rates, seconds = ([1000.0], 1.0) if options.smoke else (options.rates, options.seconds)
    rows = []
    for rate in rates:
        sent_bare, bare = bare_share(rate, seconds)
        sent, recorded = supervisor_share(rate, seconds)
        floor, share = 100.0 * bare / sent_bare, 100.0 * recorded / sent
        zero_loss = rate == ZERO_LOSS_RATE
        rows.append(
            Result(
                benchmark="recorder",
                figure=f"supervisor records, {rate:.0f} msg/s for {seconds:g} s",
                value=share,
                unit="% of sent",
                floor=floor,
                target="100 % and >= 0.9 x floor" if zero_loss else ">= 0.9 x floor",
                met=share >= 0.9 * floor and (recorded == sent or not zero_loss),
                note=f"recorded {recorded} of {sent}; bare subscriber {bare} of {sent_bare}",
            )
        )
    report(rows, options.json)


if __name__ == "__main__":
    main()
