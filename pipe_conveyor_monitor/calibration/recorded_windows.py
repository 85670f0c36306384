"""Calibration rows from the supervisor's recordings: the plant parameters the recording
holds for its lateral_force_model, and a row per gauge and steady window.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pipe_conveyor_monitor.calibration.csv_table import CalibrationTable, check_bounds
from pipe_conveyor_monitor.calibration.errors import CalibrationInputError
from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.feed_health import FeedBounds
from pipe_conveyor_monitor.physics.calibration import CalibrationData
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.setting_changes import SettingChange, recorded_value, settings_at
from pipe_conveyor_monitor.review.steady_windows import (
    SteadyWindow,
    WindowSettings,
    steady_windows,
)
from pipe_conveyor_monitor.review.streams import Sample, Signal, samples
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics

__all__ = ["recorded_model_parameters", "recorded_windows", "window_table"]

MODEL_NODE = "lateral_force_model"


def _suite(recordings: Recordings) -> SuiteTopics:
    """Where the suite's topics are in ``recordings``.

    Raises:
        CalibrationInputError: no messages (and what was damaged), or none of this suite.
    """
    recordings.span_ns()
    try:
        return SuiteTopics.of(recordings.channels())
    except CalibrationInputError as error:
        raise CalibrationInputError(f"{', '.join(map(str, recordings.paths))}: {error}") from None


FITTED = frozenset({"fractal_dimension", "scale"})
"""The model's parameters a calibration fits: their values in the recording do not matter."""


def recorded_model_parameters(
    recordings: Recordings, windows: list[SteadyWindow], changes: list[SettingChange]
) -> dict[str, Any]:
    """The parameters of the recording's lateral_force_model in force over ``windows``
    (empty if it holds none), as the values they were (numbers, names): the metadata
    record's, then each of ``changes`` before a window's start.

    Raises:
        CalibrationInputError: a parameter the fit depends on changed between the windows.
    """
    suite = _suite(recordings)
    node = f"{suite.namespace}/{MODEL_NODE}"
    start: Mapping[str, str] = {}
    for summary in recordings.files:
        start = summary.metadata.get(f"parameters {node}", start)
    if not start:
        return {}
    in_force = [
        settings_at(start, changes, node, int(window.start_s * NS_PER_S)) for window in windows
    ] or [dict(start)]
    for earlier, later, window in zip(in_force, in_force[1:], windows[1:], strict=False):
        names = (set(earlier) | set(later)) - FITTED
        differ = sorted(n for n in names if earlier.get(n) != later.get(n))
        if differ:
            name = differ[0]
            raise CalibrationInputError(
                f"{', '.join(map(str, recordings.paths))}: {node}'s {name} changed from "
                f"{earlier.get(name)} to {later.get(name)} before the window at "
                f"{window.start_s:.2f} s: windows of different models cannot be fitted as one"
            )
    return {k: recorded_value(v) for k, v in in_force[0].items()}


def recorded_windows(
    recordings: Recordings, settings: WindowSettings
) -> tuple[list[SteadyWindow], list[SettingChange]]:
    """The steady windows of the recordings with feed on the belt (mass flow above 0), and
    every parameter change on the way.

    Raises:
        CalibrationInputError: not a recording of this suite, or no steady window in it.
    """
    suite = _suite(recordings)
    changes: list[SettingChange] = []

    def noting_changes(found: Iterable[Sample]) -> Iterator[Sample]:
        for sample in found:
            if sample.signal is Signal.SETTING:
                changes.append(
                    SettingChange(
                        int(sample.received_s * NS_PER_S), sample.gauge, sample.rule, sample.text
                    )
                )
            yield sample

    windows = [
        w
        for w in steady_windows(noting_changes(samples(recordings, suite)), settings)
        if w.point.mass_flow > 0 and w.point.lateral_force > 0
    ]
    if not windows:
        raise CalibrationInputError(
            f"no steady window in the recording: no feed held for {settings.steady_for:g} s "
            "with the belt loaded, a force measured and no incident open"
        )
    return windows, changes


def window_table(
    windows: list[SteadyWindow], *, default_belt_speed: float, bounds: FeedBounds
) -> CalibrationTable:
    """The windows as calibration rows, numbered from 1 in place of CSV lines.

    Raises:
        CalibrationInputError: a window's feed outside the model's bounds.
    """
    points = [w.point for w in windows]
    data = CalibrationData.of(points, belt_speed=default_belt_speed)
    numbers = np.arange(1, len(windows) + 1, dtype=np.int64)
    check_bounds(Path("steady window"), data, numbers, bounds)
    return CalibrationTable(Path("recording"), data, numbers, ())
