"""Replay of LabVIEW TDMS recordings generated with npTDMS."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tdms_files import GROUP, write_recording

from pipe_conveyor_monitor.acquisition.errors import SourceConfigError
from pipe_conveyor_monitor.acquisition.reading_units import ReadingUnit
from pipe_conveyor_monitor.acquisition.sources.tdms_replay import TdmsReplay, TdmsReplaySettings

pytestmark = pytest.mark.unit

START = np.datetime64("2026-03-04T05:06:07", "ns")
START_NS = int(START.astype(np.int64))
MS = 1_000_000


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    samples = np.arange(3000, dtype=np.float64)
    return write_recording(
        tmp_path / "incident.tdms",
        {"g0": samples * 1e-4, "g1": -samples * 1e-4, "temperature": samples},
        start=START,
    )


def replay(path: Path, **changes: Any) -> TdmsReplay:
    settings = TdmsReplaySettings(path=path, group=GROUP, channels=("g0", "g1"))
    return TdmsReplay(dataclasses.replace(settings, **changes))


def test_real_time_replay_gives_the_recorded_rows_due_by_now_with_recorded_stamps(
    recording: Path,
) -> None:
    source = replay(recording)
    assert source.sample_rate_hz == pytest.approx(1000.0)
    first = source.read(10**12)
    later = source.read(10**12 + 99 * MS)
    assert (len(first), len(later)) == (1, 99)
    np.testing.assert_array_equal(later.times_ns, START_NS + MS * np.arange(1, 100))
    np.testing.assert_allclose(later.ratio[:, 0], np.arange(1, 100) * 1e-4 * 1e-3)
    np.testing.assert_allclose(later.ratio[:, 1], -later.ratio[:, 0])
    source.close()


def test_fast_replay_takes_half_a_second_per_read_or_the_chunk_asked_for_until_the_end(
    recording: Path,
) -> None:
    source = replay(recording, realtime=False)
    assert [len(source.read(0)) for _ in range(2)] == [500, 500]
    source.close()
    source = replay(recording, realtime=False, chunk_s=1.0)
    lengths = [len(source.read(0)) for _ in range(4)]
    assert lengths == [1000, 1000, 1000, 0]
    assert "finished (3000 samples)" in source.status().message
    source.close()


def test_volts_are_scaled_and_divided_by_the_excitation(recording: Path) -> None:
    source = replay(recording, realtime=False, unit=ReadingUnit.VOLT, scale=2.0, excitation=4.0)
    block = source.read(0)
    np.testing.assert_allclose(block.ratio[10], [10 * 1e-4 * 2.0 / 4.0, -10 * 1e-4 * 2.0 / 4.0])
    source.close()


def test_without_waveform_properties_the_stated_rate_and_replay_clock_are_used(
    tmp_path: Path,
) -> None:
    path = write_recording(
        tmp_path / "bare.tdms", {"g0": np.zeros(50), "g1": np.zeros(50)}, increment_s=None
    )
    with pytest.raises(SourceConfigError, match="states no wf_increment"):
        replay(path)
    source = replay(path, sample_rate_hz=500.0, realtime=False)
    block = source.read(7 * MS)
    np.testing.assert_array_equal(block.times_ns, 7 * MS + 2 * MS * np.arange(50))
    source.close()


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"group": "strain"}, r"no group 'strain'; groups: \['bridge'\]"),
        ({"channels": ("g0", "g7")}, r"lacks channel\(s\) \['g7'\]"),
    ],
)
def test_a_wrong_group_or_channel_is_named_with_what_the_file_has(
    recording: Path, changes: dict[str, Any], message: str
) -> None:
    with pytest.raises(SourceConfigError, match=message):
        replay(recording, **changes)


def test_a_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(SourceConfigError, match="cannot open TDMS file"):
        replay(tmp_path / "none.tdms")
