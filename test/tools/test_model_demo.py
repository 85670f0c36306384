"""make run's demo: five predictions for the study's sizes, each within 4 % of the table."""

from __future__ import annotations

import re

import pytest

from pipe_conveyor_monitor.tools.model_demo import STUDY_FEED, main

ROW = re.compile(r"^\s*(\d+) mm .* (\d+\.\d+) N\s+(\d+\.\d) N\s+([+-]\d+\.\d) %$")


def test_the_demo_prints_one_prediction_per_size_within_4_percent(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([]) == 0
    rows = [m for line in capsys.readouterr().out.splitlines() if (m := ROW.match(line))]
    assert [int(m[1]) for m in rows] == [round(size * 1e3) for size, _ in STUDY_FEED]
    for match, (_, study_force) in zip(rows, STUDY_FEED, strict=True):
        assert float(match[3]) == study_force
        assert abs(float(match[2]) / study_force - 1) < 0.04
