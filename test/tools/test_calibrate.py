"""calibrate: the report, the parameters file the node accepts, and refusals of bad CSV."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from ros_harness import RosHarness

from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.tools.calibrate import main
from pipe_conveyor_monitor.tools.parameters_file import read_node_parameters

REPO = Path(__file__).parents[2]
STUDY_CSV = REPO / "config" / "calibration" / "study_rig_dem.csv"
SHIPPED_PARAMETERS = REPO / "config" / "lateral_force_model.yaml"
HEADER = "particle_size_m,mass_flow_kg_s,lateral_force_n\n"
STUDY_DEM_FORCES = [31.5, 44.9, 57.2, 64.3, 70.1]  # N at 10-50 mm, rated feed: the study's table


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert isinstance(report, dict)
    return report


def test_json_report_has_the_fit_its_standard_errors_and_each_points_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(capsys, str(STUDY_CSV))
    assert {"fractal_dimension", "scale", "fit", "evaluation"} <= report.keys()
    q = report["fractal_dimension"]
    assert isinstance(q, dict)
    assert q["value"] == pytest.approx(2.494, abs=1e-3)
    assert 0 < q["standard_error"] < 0.05
    fit = report["fit"]
    assert isinstance(fit, list)
    assert [row["measured_n"] for row in fit] == STUDY_DEM_FORCES
    assert set(fit[0]) == {
        "particle_size_m",
        "mass_flow_kg_s",
        "measured_n",
        "predicted_n",
        "relative_error",
    }
    assert max(abs(row["relative_error"]) for row in fit) < 0.033
    assert report["evaluation"] == []


def test_the_shipped_parameters_file_is_the_fit_of_the_shipped_table(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(capsys, str(STUDY_CSV), "--params-file", str(SHIPPED_PARAMETERS))
    shipped = read_node_parameters(SHIPPED_PARAMETERS)
    assert shipped["fractal_dimension"] == pytest.approx(
        report["fractal_dimension"]["value"], rel=1e-5
    )
    assert shipped["scale"] == pytest.approx(report["scale"]["value"], rel=1e-5)
    assert shipped["fractal_dimension"] == ModelParameters().fractal_dimension
    assert shipped["scale"] == ModelParameters().scale


def test_evaluate_predicts_a_second_csv_with_the_fitted_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "rig_measured.csv"
    other.write_text(HEADER + "0.03,166.6667,52.0\n0.05,83.33335,33.0\n", encoding="utf-8")
    report = run_json(capsys, str(STUDY_CSV), "--evaluate", str(other))
    evaluation, fitted = report["evaluation"], report["fit"]
    assert isinstance(evaluation, list)
    assert isinstance(fitted, list)
    assert [row["measured_n"] for row in evaluation] == [52.0, 33.0]
    # the same feed as a fitted point: its prediction, against the new measurement
    assert evaluation[0]["predicted_n"] == pytest.approx(fitted[2]["predicted_n"], rel=1e-12)
    assert evaluation[0]["relative_error"] == pytest.approx(
        fitted[2]["predicted_n"] / 52.0 - 1, rel=1e-12
    )
    # half the feed of the 50 mm point: half its force
    assert evaluation[1]["predicted_n"] == pytest.approx(fitted[4]["predicted_n"] / 2, rel=1e-12)


def test_output_is_a_parameters_file_the_node_runs_with(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], ros: RosHarness
) -> None:
    data = tmp_path / "plant.csv"
    data.write_text(HEADER + "0.01,100,20\n0.03,100,34\n0.06,100,47\n", encoding="utf-8")
    base = tmp_path / "base.yaml"
    base.write_text(
        SHIPPED_PARAMETERS.read_text(encoding="utf-8").replace(
            "hardware_id: pipe_conveyor", "hardware_id: conveyor_7"
        ),
        encoding="utf-8",
    )
    output = tmp_path / "plant.yaml"
    report = run_json(capsys, str(data), "--params-file", str(base), "--output", str(output))
    assert "/**/lateral_force_model" in yaml.safe_load(output.read_text(encoding="utf-8"))
    node = ros.add(
        LateralForceModelNode(
            context=ros.context, cli_args=["--ros-args", "--params-file", str(output)]
        )
    )
    assert node.get_parameter("fractal_dimension").value == report["fractal_dimension"]["value"]
    assert node.get_parameter("scale").value == report["scale"]["value"]
    assert node.get_parameter("hardware_id").value == "conveyor_7"  # the base file's, kept


def test_the_text_report_shows_the_fit_and_each_points_error_in_percent(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(capsys, str(STUDY_CSV))
    assert main([str(STUDY_CSV)]) == 0
    text = capsys.readouterr().out.splitlines()
    q = report["fractal_dimension"]
    assert f"  fractal dimension Q = {q['value']:.6g} +/- {q['standard_error']:.2g}" in text
    rows = [line.split() for line in text[text.index("fit:") + 2 :]]
    assert [float(row[0]) for row in rows] == [0.01, 0.02, 0.03, 0.04, 0.05]
    for size, _, measured, predicted, percent, _ in rows:
        assert float(measured) == STUDY_DEM_FORCES[round(float(size) * 100) - 1]
        # forces printed to 0.01 N and errors to 0.01 %: recomputed, they agree to 0.03 %
        assert float(percent) == pytest.approx(
            100 * (float(predicted) / float(measured) - 1), abs=0.03
        )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("particle_size_m,lateral_force_n\n0.01,30\n0.02,40\n", "missing column(s) mass_flow_kg_s"),
        (
            HEADER + "0.01,166,thirty\n0.02,166,40\n",
            ":2: lateral_force_n is not a number: 'thirty'",
        ),
        (HEADER + "0.01,166,30\n", "1 calibration point(s) cannot determine 2 parameters"),
        (HEADER + "0.01,166,30\n-0.02,166,40\n", ":3: particle_size_m must be > 0 m"),
        (HEADER + "0.01,166,nan\n0.02,166,40\n", ":2: lateral_force_n is not finite"),
        (HEADER, "no data rows"),
    ],
)
def test_bad_csv_is_a_clear_message_and_a_non_zero_exit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    data = tmp_path / "bad.csv"
    data.write_text(content, encoding="utf-8")
    assert main([str(data)]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("calibrate: error: ")
    assert message in captured.err
    assert "Traceback" not in captured.err


def test_a_missing_file_is_a_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([str(tmp_path / "absent.csv")]) == 1
    assert "absent.csv: cannot read" in capsys.readouterr().err
