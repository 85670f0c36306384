"""Scenario files for the tests: a steady feed with one lump wedged at the gauges."""

from __future__ import annotations

from pathlib import Path

import yaml

STEADY_FEED = {"time": 0.0, "particle_size": 0.03, "mass_flow": 83.3}  # m, kg/s: fill 0.71
LUMP_FORCE_N = 40.0


def lump_scenario(path: Path, *, duration: float, lump_start: float, lump_duration: float) -> Path:
    """Write a scenario of ``duration`` s with a 40 N lump from ``lump_start`` (s)."""
    document = {
        "duration": duration,
        "feed": [STEADY_FEED],
        "events": [
            {"kind": "lump", "start": lump_start, "duration": lump_duration, "force": LUMP_FORCE_N}
        ],
    }
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return path


FEED_STEPS = (0.01, 0.02, 0.03, 0.04, 0.05)
"""m: the particle sizes of the calibration steps, each held STEP_S."""
STEP_S = 6.0
STEP_MASS_FLOW = 40.0  # kg/s: fill ratio 0.34 at 2 m/s
DROPOUT_START_S, DROPOUT_S = 14.0, 1.0
STEPS_LUMP_START_S, STEPS_LUMP_S = 31.0, 2.0


def feed_steps_scenario(path: Path) -> Path:
    """Write a 34 s scenario: the feed steps through FEED_STEPS, then 30 mm with a 40 N lump
    from 31 s; the acquisition drops out for 1 s at 14 s.
    """
    steps = [
        {"time": k * STEP_S, "particle_size": size, "mass_flow": STEP_MASS_FLOW}
        for k, size in enumerate(FEED_STEPS)
    ]
    document = {
        "duration": 34.0,
        "feed": [
            *steps,
            {"time": len(FEED_STEPS) * STEP_S, "particle_size": 0.03, "mass_flow": STEP_MASS_FLOW},
        ],
        "events": [
            {"kind": "dropout", "start": DROPOUT_START_S, "duration": DROPOUT_S},
            {
                "kind": "lump",
                "start": STEPS_LUMP_START_S,
                "duration": STEPS_LUMP_S,
                "force": LUMP_FORCE_N,
            },
        ],
    }
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return path
