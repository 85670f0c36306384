"""Calibration rows from the supervisor's recordings: the plant parameters the recording
holds for its lateral_force_model, and a row per gauge and steady window.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pipe_conveyor_monitor.detection.feed_health import FeedBounds
from pipe_conveyor_monitor.physics.calibration import CalibrationData
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.steady_windows import (
    SteadyWindow,
    WindowSettings,
    steady_windows,
)
from pipe_conveyor_monitor.review.streams import samples
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics
from pipe_conveyor_monitor.tools.calibration_csv import CalibrationTable, check_bounds
from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = ["recorded_model_parameters", "recorded_windows", "window_table"]

MODEL_NODE = "lateral_force_model"


def _suite(recordings: Recordings) -> SuiteTopics:
    """Where the suite's topics are in ``recordings``.

    Raises:
        ToolInputError: no messages (and what was damaged), or none of this suite.
    """
    recordings.span_ns()
    try:
        return SuiteTopics.of(recordings.channels())
    except ToolInputError as error:
        raise ToolInputError(f"{', '.join(map(str, recordings.paths))}: {error}") from None


def recorded_model_parameters(recordings: Recordings) -> dict[str, Any]:
    """The parameters of the recording's lateral_force_model (empty if it holds none),
    as the values they were (numbers, names), from the metadata record's text.
    """
    suite = _suite(recordings)
    record = f"parameters {suite.namespace}/{MODEL_NODE}"
    for summary in recordings.files:
        if record in summary.metadata:
            return {k: _value(v) for k, v in summary.metadata[record].items()}
    return {}


def _value(text: str) -> object:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def recorded_windows(recordings: Recordings, settings: WindowSettings) -> list[SteadyWindow]:
    """The steady windows of the recordings with feed on the belt (mass flow above 0).

    Raises:
        ToolInputError: not a recording of this suite, or no steady window in it.
    """
    suite = _suite(recordings)
    windows = [
        w
        for w in steady_windows(samples(recordings, suite), settings)
        if w.point.mass_flow > 0 and w.point.lateral_force > 0
    ]
    if not windows:
        raise ToolInputError(
            f"no steady window in the recording: no feed held for {settings.steady_for:g} s "
            "with the belt loaded, a force measured and no incident open"
        )
    return windows


def window_table(
    windows: list[SteadyWindow], *, default_belt_speed: float, bounds: FeedBounds
) -> CalibrationTable:
    """The windows as calibration rows, numbered from 1 in place of CSV lines.

    Raises:
        ToolInputError: a window's feed outside the model's bounds.
    """
    points = [w.point for w in windows]
    data = CalibrationData.of(points, belt_speed=default_belt_speed)
    numbers = np.arange(1, len(windows) + 1, dtype=np.int64)
    check_bounds(Path("steady window"), data, numbers, bounds)
    return CalibrationTable(Path("recording"), data, numbers, ())
