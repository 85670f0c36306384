"""Scenario files for the tests: a steady feed with one lump wedged at the gauges."""

from __future__ import annotations

from pathlib import Path

import yaml

from pipe_conveyor_monitor.acquisition.sources.scenario import EventKind, load_scenario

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


FEED_STEPS_SCENARIO = Path(__file__).parents[1] / "config" / "scenarios" / "feed_steps.yaml"
"""The shipped calibration scenario: five particle sizes, a dropout, a lump."""
_FEED_STEPS = load_scenario(FEED_STEPS_SCENARIO)
(_DROPOUT,) = [e for e in _FEED_STEPS.events if e.kind is EventKind.DROPOUT]
(_LUMP,) = [e for e in _FEED_STEPS.events if e.kind is EventKind.LUMP]
DROPOUT_START_S, DROPOUT_S = _DROPOUT.start, _DROPOUT.duration
STEPS_LUMP_START_S, STEPS_LUMP_S = _LUMP.start, _LUMP.duration
