"""The model demo: the real node fed the study's five sizes at rated feed, each prediction
printed next to the study's DEM force, within 4 % of it.
"""

from __future__ import annotations

import re

import pytest

from pipe_conveyor_monitor.tools.model_demo import main

pytestmark = pytest.mark.unit

ROW = re.compile(r"^\s*(\d+) mm .* (\d+\.\d+) N\s+(\d+\.\d) N\s+([+-]\d+\.\d) %$")
STUDY_DEM = {10: 31.5, 20: 44.9, 30: 57.2, 40: 64.3, 50: 70.1}  # mm: N, the study's table


def test_the_demo_prints_one_prediction_per_size_within_4_percent_of_the_study(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [m for line in lines if (m := ROW.match(line))]
    assert [int(m[1]) for m in rows] == list(STUDY_DEM)
    for match in rows:
        study = STUDY_DEM[int(match[1])]
        predicted = float(match[2])
        assert float(match[3]) == study
        assert abs(predicted / study - 1) < 0.04
        assert float(match[4]) == pytest.approx(100 * (predicted / study - 1), abs=0.051)
    assert lines[-1] == "diagnostics: OK: predicting"
