"""TDMS recordings written with npTDMS for the replay tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from nptdms import ChannelObject, TdmsWriter

GROUP = "bridge"


def write_recording(
    path: Path,
    channels: dict[str, np.ndarray],
    *,
    increment_s: float | None = 0.001,
    start: np.datetime64 | None = None,
) -> Path:
    """One group of channels with LabVIEW's waveform properties (when given)."""
    properties: dict[str, object] = {}
    if increment_s is not None:
        properties["wf_increment"] = increment_s
    if start is not None:
        properties["wf_start_time"] = start
    with TdmsWriter(path) as writer:
        writer.write_segment(
            [
                ChannelObject(GROUP, name, data, properties=properties)
                for name, data in channels.items()
            ]
        )
    return path
