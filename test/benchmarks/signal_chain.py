"""Figures of the signal chain: the 20 Hz low-pass's measured response (4th order, 1 kHz),
and the throughput on one core of the whole :class:`SignalChain` (quarter bridge, saturation
and non-finite accounting, low-pass, decimation to 100 Hz, force calibration), fed blocks of
samples stamped as a source delivers them.

    PYTHONPATH=.:test .venv/bin/python test/benchmarks/signal_chain.py [--channels 16]

Prints the gain at 2, 20 and 50 Hz, samples per second (one sample = one channel's reading)
and the real-time factor. A benchmark, not a test: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from filter_response import measured_gain_db

from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.signal_chain import ChainSettings, SignalChain


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--channels", type=int, default=16)
    parser.add_argument("--rate", type=float, default=10_000.0, help="sample rate, Hz")
    parser.add_argument("--block", type=int, default=1000, help="samples per block")
    parser.add_argument("--seconds", type=float, default=600.0, help="signal length, s")
    arguments = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

    response = LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=1000.0)
    gains = ", ".join(
        f"{f:g} Hz {measured_gain_db(response, f):+.2f} dB" for f in (2.0, 20.0, 50.0)
    )
    print(f"low-pass 20 Hz, order 4, 1 kHz, measured in blocks of 256: {gains}")

    rng = np.random.default_rng(1)
    ratios = -1e-4 + 1e-6 * rng.standard_normal((arguments.block, arguments.channels))
    settings = ChainSettings(
        low_pass=LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=arguments.rate),
        publish_rate_hz=100.0,
    )
    chain = SignalChain(
        settings, ForceCalibration.uniform(arguments.channels, 1.0e5), arguments.channels
    )
    period_ns = round(1e9 / arguments.rate)
    offsets_ns = period_ns * np.arange(arguments.block, dtype=np.int64)
    blocks = int(arguments.seconds * arguments.rate / arguments.block)

    start = time.perf_counter()
    for k in range(blocks):
        chain.process(SampleBlock(k * arguments.block * period_ns + offsets_ns, ratios))
    elapsed = time.perf_counter() - start

    rows = blocks * arguments.block
    signal_s = rows / arguments.rate  # what was processed, whole blocks only
    print(
        f"{arguments.channels} channels at {arguments.rate:g} Hz, blocks of {arguments.block}: "
        f"{rows * arguments.channels / elapsed:.3g} samples/s on one core, "
        f"{signal_s / elapsed:.1f} x real time "
        f"({elapsed:.2f} s for {signal_s:g} s of signal)"
    )


if __name__ == "__main__":
    main()
