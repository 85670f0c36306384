"""The steady force's standard error comes from batch means, and a force file that cannot
be used is an error, never a number.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipe_conveyor_monitor.virtual_rig.errors import SimulationFailedError
from pipe_conveyor_monitor.virtual_rig.wall_force import batch_means, read_force_series

pytestmark = pytest.mark.unit


def test_batch_means_of_independent_samples_match_their_plain_standard_error() -> None:
    values = np.random.default_rng(2).normal(10.0, 2.0, 100_000)
    result = batch_means(values)
    assert result.mean == pytest.approx(10.0, abs=0.05)
    assert result.standard_error == pytest.approx(2.0 / np.sqrt(len(values)), rel=0.5)


def test_batch_means_widen_the_error_of_correlated_samples() -> None:
    rng = np.random.default_rng(4)
    slow = np.repeat(rng.normal(0.0, 1.0, 200), 100)  # 200 independent levels, held 100 each
    result = batch_means(slow)
    assert result.standard_error > 5.0 * slow.std() / np.sqrt(len(slow))


def test_too_few_samples_and_bad_files_are_named_errors(tmp_path: Path) -> None:
    with pytest.raises(SimulationFailedError, match="need at least 20"):
        batch_means(np.ones(19))
    with pytest.raises(SimulationFailedError, match="no patch force to read"):
        read_force_series(tmp_path / "absent.txt", 1e-3, 0.0)
    bad = tmp_path / "patch_force.txt"
    bad.write_text("# header\n10 1.5\n20 nan\n", encoding="utf-8")
    with pytest.raises(SimulationFailedError, match="not finite"):
        read_force_series(bad, 1e-3, 0.0)
    bad.write_text("# header\n10 1.5\n20 2.5\n", encoding="utf-8")
    series = read_force_series(bad, 1e-3, 0.015)
    assert series.time.tolist() == [0.01, 0.02]
    assert series.between(0.015, 0.02).tolist() == [2.5]
