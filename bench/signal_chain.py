"""The whole signal chain beside a bare ``scipy.signal.sosfilt`` on the same blocks.

    PYTHONPATH=test .venv/bin/python bench/signal_chain.py [--channels 16] [--rate 10000]
        [--seconds 60] [--smoke] [--json FILE]

The chain (:class:`SignalChain`: quarter bridge, saturation and non-finite accounting, the
20 Hz low-pass, decimation to 100 Hz, force) processes blocks of 10, 100 and 1000 samples
stamped as a source delivers them; the floor is sosfilt with the same second-order sections
and its state carried from block to block, on the same blocks. One core (the process is
pinned). Also the low-pass's measured gain at 2, 20 and 50 Hz (4th order, 1 kHz). Target:
the chain <= 2 x the floor at blocks of 100 and more.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from common import Result, arguments, report
from filter_response import measured_gain_db
from scipy import signal

from pipe_conveyor_monitor.acquisition.force_calibration import ForceCalibration
from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign
from pipe_conveyor_monitor.acquisition.samples import SampleBlock
from pipe_conveyor_monitor.acquisition.signal_chain import ChainSettings, SignalChain
from pipe_conveyor_monitor.core.units import NS_PER_S

BLOCKS = (10, 100, 1000)


def per_block_us(channels: int, rate: float, block: int, seconds: float) -> tuple[float, float]:
    """(chain, bare sosfilt) time per block, us, over ``seconds`` of signal."""
    rng = np.random.default_rng(1)
    ratios = -1e-4 + 1e-6 * rng.standard_normal((block, channels))
    design = LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=rate)
    chain = SignalChain(
        ChainSettings(low_pass=design, publish_rate_hz=100.0),
        ForceCalibration.uniform(channels, 1.0e5),
        channels,
    )
    period_ns = round(NS_PER_S / rate)
    offsets_ns = period_ns * np.arange(block, dtype=np.int64)
    blocks = max(1, int(seconds * rate / block))
    stamped = [SampleBlock(k * block * period_ns + offsets_ns, ratios) for k in range(blocks)]

    start = time.perf_counter()
    for samples in stamped:
        chain.process(samples)
    chain_s = time.perf_counter() - start

    sos = design.sections()
    state = np.zeros((sos.shape[0], 2, channels))
    start = time.perf_counter()
    for _ in range(blocks):
        _, state = signal.sosfilt(sos, ratios, axis=0, zi=state)
    bare_s = time.perf_counter() - start
    return 1e6 * chain_s / blocks, 1e6 * bare_s / blocks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--channels", type=int, default=16)
    parser.add_argument("--rate", type=float, default=10_000.0, help="sample rate, Hz")
    parser.add_argument("--seconds", type=float, default=60.0, help="signal per block size, s")
    options = arguments(__doc__, parser)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    seconds = 1.0 if options.smoke else options.seconds
    rows = []
    for block in BLOCKS:
        chain_us, bare_us = per_block_us(options.channels, options.rate, block, seconds)
        targeted = block >= 100
        rows.append(
            Result(
                benchmark="signal_chain",
                figure=f"chain, {options.channels} channels, blocks of {block}",
                value=chain_us,
                unit="us per block",
                floor=bare_us,
                target="<= 2 x floor" if targeted else "",
                met=chain_us <= 2.0 * bare_us if targeted else None,
                note=f"{options.rate:g} Hz, {seconds:g} s of signal",
            )
        )
    response = LowPassDesign(cutoff_hz=20.0, order=4, sample_rate_hz=1000.0)
    for frequency in (2.0, 20.0, 50.0):
        rows.append(
            Result(
                benchmark="signal_chain",
                figure=f"low-pass gain at {frequency:g} Hz (20 Hz, 4th order, 1 kHz)",
                value=measured_gain_db(response, frequency),
                unit="dB",
            )
        )
    report(rows, options.json)


if __name__ == "__main__":
    main()
