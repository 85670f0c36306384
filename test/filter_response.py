"""Measuring the streaming low-pass's gain from its own output, for tests and benchmarks."""

from __future__ import annotations

import numpy as np

from pipe_conveyor_monitor.acquisition.low_pass import LowPassDesign, StreamingLowPass


def measured_gain_db(design: LowPassDesign, frequency_hz: float, *, block: int = 256) -> float:
    """Steady-state gain (dB) for a sine of ``frequency_hz``, fed to the filter in blocks:
    RMS of the second half of 10 s of output over RMS of the input.
    """
    rate = design.sample_rate_hz
    t = np.arange(int(10 * rate)) / rate
    sine = np.sin(2 * np.pi * frequency_hz * t)
    low_pass = StreamingLowPass(design, channels=1)
    out = np.concatenate(
        [low_pass.process(sine[i : i + block, None]) for i in range(0, t.size, block)]
    )
    settled = slice(t.size // 2, None)
    amplitude_in = np.sqrt(2 * np.mean(sine[settled] ** 2))
    amplitude_out = np.sqrt(2 * np.mean(out[settled, 0] ** 2))
    return float(20 * np.log10(amplitude_out / amplitude_in))
