"""calibrate: the report, the parameters file the node accepts, its doubts, and one clear
line (exit 2) for every input it cannot use, whatever the file holds.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ros_harness import RosHarness

from pipe_conveyor_monitor.calibration.errors import CalibrationInputError
from pipe_conveyor_monitor.calibration.recorded_windows import (
    recorded_model_parameters,
    recorded_windows,
)
from pipe_conveyor_monitor.core.units import nanoseconds
from pipe_conveyor_monitor.nodes.lateral_force_model import LateralForceModelNode
from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.setting_changes import SettingChange
from pipe_conveyor_monitor.review.steady_windows import WindowSettings
from pipe_conveyor_monitor.tools.calibrate import main
from pipe_conveyor_monitor.tools.parameters_file import read_node_parameters

pytestmark = pytest.mark.ros

REPO = Path(__file__).parents[2]
STUDY_CSV = REPO / "config" / "calibration" / "study_rig_dem.csv"
SHIPPED_PARAMETERS = REPO / "config" / "lateral_force_model.yaml"
HEADER = "particle_size_m,mass_flow_kg_s,lateral_force_n\n"
STUDY_DEM_FORCES = [31.5, 44.9, 57.2, 64.3, 70.1]  # N at 10-50 mm, rated feed: the study's table
STUDY_ROWS = "".join(
    f"{d},166.6667,{f}\n"
    for d, f in zip((0.01, 0.02, 0.03, 0.04, 0.05), STUDY_DEM_FORCES, strict=True)
)


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert isinstance(report, dict)
    return report


def refusal(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """The one line calibrate prints when it exits 2."""
    assert main(list(argv)) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.splitlines()
    assert line.startswith("calibrate: error: ")
    return line


def test_json_report_has_the_fit_its_standard_errors_and_a_bounded_summary(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(capsys, str(STUDY_CSV))
    q = report["fractal_dimension"]
    # the model ships with this table's fit (rounded to its six digits)
    assert q["value"] == pytest.approx(ModelParameters().fractal_dimension, abs=1e-5)
    assert 0 < q["standard_error"] < 0.05
    assert report["summary"]["rows"] == 5
    assert report["summary"]["max_abs_relative_error"] < 0.033
    assert report["summary"]["worst_line"] == 4  # the 30 mm row, -3.2 % (the study's table)
    assert report["warnings"] == []
    assert "fit" not in report  # the per-row table only with --rows


def test_rows_adds_every_row_with_its_file_line(capsys: pytest.CaptureFixture[str]) -> None:
    report = run_json(capsys, str(STUDY_CSV), "--rows")
    fit = report["fit"]
    assert [row["measured_n"] for row in fit] == STUDY_DEM_FORCES
    assert [row["line"] for row in fit] == [2, 3, 4, 5, 6]
    assert set(fit[0]) == {
        "line",
        "particle_size_m",
        "mass_flow_kg_s",
        "belt_speed_m_s",
        "measured_n",
        "predicted_n",
        "relative_error",
        "interval_n",
        "measurement_interval_n",
        "inside",
    }
    assert report["evaluation"] == []


def test_each_row_has_its_predictions_interval_and_a_measurements_wider_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(capsys, str(STUDY_CSV), "--rows")
    intervals = report["intervals"]
    assert intervals["degrees_of_freedom"] == 3
    assert intervals["student_t"] == pytest.approx(3.182, abs=1e-3)
    for row in report["fit"]:
        assert 0 < row["interval_n"] < row["measurement_interval_n"] < 0.15 * row["predicted_n"]
        assert row["inside"] is True
    # narrowest amid the sizes fitted (30 mm), widest at the end furthest in ln d (10 mm)
    widths = [row["interval_n"] / row["predicted_n"] for row in report["fit"]]
    assert min(widths) == widths[2]
    assert max(widths) == widths[0]
    assert report["summary"]["inside_interval"] == 5
    assert report["measurement_scatter"] is None  # five distinct feeds: no replicates
    assert report["sample_interval"] is None


def test_the_text_rows_print_each_predictions_interval_beside_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([str(STUDY_CSV), "--rows"]) == 0
    text = capsys.readouterr().out
    assert "95 % interval of a prediction: +-3.44 % to +-6.49 % over the rows" in text
    row_10mm = next(line for line in text.splitlines() if line.startswith("     2 "))
    assert row_10mm.split()[-3:] == ["2.06", "3.14", "yes"]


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
    covariance = report["intervals"]["covariance"]
    assert shipped["uncertainty"] == pytest.approx(covariance, rel=1e-5)


def test_evaluate_predicts_a_second_csv_with_the_fitted_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "rig_measured.csv"
    other.write_text(HEADER + "0.03,166.6667,52.0\n0.05,83.33335,33.0\n", encoding="utf-8")
    report = run_json(capsys, str(STUDY_CSV), "--evaluate", str(other), "--rows")
    evaluation, fitted = report["evaluation"], report["fit"]
    assert [row["measured_n"] for row in evaluation] == [52.0, 33.0]
    # the same feed as a fitted point: its prediction, against the new measurement
    assert evaluation[0]["predicted_n"] == pytest.approx(fitted[2]["predicted_n"], rel=1e-12)
    assert evaluation[0]["relative_error"] == pytest.approx(
        fitted[2]["predicted_n"] / 52.0 - 1, rel=1e-12
    )
    # half the feed of the 50 mm point: half its force
    assert evaluation[1]["predicted_n"] == pytest.approx(fitted[4]["predicted_n"] / 2, rel=1e-12)
    assert report["evaluation_summary"]["rows"] == 2


def test_evaluate_marks_each_held_out_row_inside_or_outside_its_interval(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "rig_measured.csv"
    # the 30 mm prediction is 55.36 N +- 4.55 N for a measurement
    other.write_text(HEADER + "0.03,166.6667,52.0\n0.03,166.6667,61.0\n", encoding="utf-8")
    report = run_json(capsys, str(STUDY_CSV), "--evaluate", str(other), "--rows")
    assert [row["inside"] for row in report["evaluation"]] == [True, False]
    assert report["evaluation_summary"]["inside_interval"] == 1
    assert report["measurement_scatter"] is None  # the scatter is the fitted table's


def test_a_belt_speed_column_is_used_row_by_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Twice the speed, half the material in the section: the same force needs twice the flow."""
    data = tmp_path / "speeds.csv"
    rows = "".join(
        f"{d},{2 * 166.6667},{f},4.0\n"
        for d, f in zip((0.01, 0.02, 0.03, 0.04, 0.05), STUDY_DEM_FORCES, strict=True)
    )
    data.write_text(HEADER.rstrip("\n") + ",belt_speed_m_s\n" + rows, encoding="utf-8")
    at_four = run_json(capsys, str(data))
    at_two = run_json(capsys, str(STUDY_CSV))
    assert at_four["fractal_dimension"]["value"] == pytest.approx(
        at_two["fractal_dimension"]["value"], rel=1e-6
    )
    assert at_four["scale"]["value"] == pytest.approx(at_two["scale"]["value"], rel=1e-6)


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


def test_the_text_report_shows_the_fit_and_with_rows_each_rows_error_in_percent(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(capsys, str(STUDY_CSV))
    assert main([str(STUDY_CSV), "--rows"]) == 0
    text = capsys.readouterr().out.splitlines()
    q = report["fractal_dimension"]
    assert f"  fractal dimension Q = {q['value']:.6g} +/- {q['standard_error']:.2g}" in text
    assert text[3].startswith("fit: 5 rows, relative error RMS ")
    rows = [line.split() for line in text[text.index("fit rows:") + 2 :]]
    assert [int(row[0]) for row in rows] == [2, 3, 4, 5, 6]
    for _, size, _, _, measured, predicted, percent, _, _, _, _ in rows:
        assert float(measured) == STUDY_DEM_FORCES[round(float(size) * 100) - 1]
        # forces printed to 0.01 N and errors to 0.01 %: recomputed, they agree to 0.03 %
        assert float(percent) == pytest.approx(
            100 * (float(predicted) / float(measured) - 1), abs=0.03
        )


def test_doubts_are_named_in_text_and_json_with_their_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "doubtful.csv"
    rows = STUDY_ROWS + "0.03,166.6667,2900\n" + "0.01,166.6667,31.5\n"
    data.write_text(HEADER.rstrip("\n") + ",notes\n" + rows.replace("\n", ",x\n"), encoding="utf-8")
    report = run_json(capsys, str(data))
    warnings = {w["name"]: w for w in report["warnings"]}
    assert set(warnings) == {"outliers", "duplicate_rows", "ignored_columns"}
    assert warnings["outliers"]["lines"] == [7]
    assert warnings["duplicate_rows"]["lines"] == [8]
    assert main([str(data)]) == 0
    text = capsys.readouterr().out
    assert "warning: outliers: 1 row(s) with a relative error whose modified z-score" in text
    assert "(lines 7)" in text
    assert "warning: ignored_columns: column(s) 'notes' ignored" in text


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("particle_size_m,lateral_force_n\n0.01,30\n0.02,40\n", "missing column(s) mass_flow_kg_s"),
        (
            HEADER + "0.01,166,thirty\n0.02,166,40\n",
            ":2: lateral_force_n is not a number: 'thirty'",
        ),
        (HEADER + "0.01,166,30\n", "1 calibration point(s) cannot determine 2 parameters"),
        (HEADER + "0.01,166,30\n-0.02,166,40\n", ":3: particle_size_m must lie in (0, 0.25) m"),
        (HEADER + "0.01,166,nan\n0.02,166,40\n", ":2: lateral_force_n is not finite"),
        (HEADER, "no data rows"),
        (HEADER + "0.01,0,30\n0.02,166,40\n", ":2: mass_flow_kg_s must lie in (0, 11781] kg/s"),
        (HEADER + "1e308,166,30\n0.02,166,40\n", ":2: particle_size_m must lie in (0, 0.25) m"),
        (HEADER + "0.01,1e308,30\n0.02,166,40\n", ":2: mass_flow_kg_s must lie in (0, 11781]"),
        (HEADER + "0.01,166\n", ":2: 2 value(s), the header names 3"),
        (
            HEADER.rstrip("\n") + ",belt_speed_m_s\n0.01,166,30,1e-300\n0.02,166,40,2\n",
            ":2: belt_speed_m_s must lie in [0.01, 20] m/s",
        ),
        (HEADER + "0.01,166,30\0\n", ":2: lateral_force_n is not a number: "),
    ],
)
def test_bad_csv_is_one_clear_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    data = tmp_path / "bad.csv"
    data.write_text(content, encoding="utf-8")
    assert message in refusal(capsys, str(data))


def test_a_spreadsheets_byte_order_mark_is_read_as_utf_8(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "excel.csv"
    data.write_text(HEADER + STUDY_ROWS, encoding="utf-8-sig")
    assert run_json(capsys, str(data))["summary"]["rows"] == 5


def test_a_file_that_is_not_utf_8_is_refused_also_for_evaluation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    latin = tmp_path / "latin.csv"
    latin.write_bytes((HEADER + "0.01,166,31.5 # \u00b1\n").encode("latin-1"))
    assert "latin.csv: not UTF-8 text" in refusal(capsys, str(latin))
    assert "latin.csv: not UTF-8 text" in refusal(capsys, str(STUDY_CSV), "--evaluate", str(latin))


def test_an_output_that_cannot_be_written_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("", encoding="utf-8")
    for output in (tmp_path, blocker / "fit.yaml"):
        assert f"{output}: cannot write" in refusal(capsys, str(STUDY_CSV), "--output", str(output))
    # written whole or not at all: no part of a file left beside the one asked for
    assert [p.name for p in tmp_path.parent.glob(f".{tmp_path.name}.*")] == []
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]


def test_missing_or_unreadable_inputs_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert "absent.csv: cannot read" in refusal(capsys, str(tmp_path / "absent.csv"))
    assert "not a regular file" in refusal(capsys, str(tmp_path))  # a directory
    assert "belt speed must lie in [0.01, 20] m/s" in refusal(
        capsys, str(STUDY_CSV), "--belt-speed", "1e308"
    )


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    text=st.one_of(
        st.text(),
        st.lists(
            st.lists(
                st.one_of(
                    st.floats().map(repr), st.sampled_from(["", "x", "0", "1e308", "-1"]), st.text()
                ),
                min_size=0,
                max_size=5,
            ),
            max_size=8,
        ).map(lambda rows: HEADER + "\n".join(",".join(r) for r in rows)),
    )
)
def test_any_file_gives_a_fit_or_one_clear_line_never_a_traceback(
    capsys: pytest.CaptureFixture[str], text: str
) -> None:
    with tempfile.TemporaryDirectory() as directory:
        data = Path(directory) / "any.csv"
        data.write_text(text, encoding="utf-8", errors="surrogateescape")
        status = main([str(data), "--json"])
    captured = capsys.readouterr()
    if status == 0:
        assert "fractal_dimension" in json.loads(captured.out)
    else:
        assert status == 2
        (line,) = captured.err.splitlines()
        assert line.startswith("calibrate: error: ")


RIG_FRACTAL_DIMENSION = ModelParameters().fractal_dimension  # the simulated rig's model
RIG_RIPPLE_PERIOD_S = 0.5  # idlers 1 m apart, belt at 2 m/s
T_99_3_DOF = 5.841  # two-sided 99 % quantile of Student's t with 5 windows - 2 parameters


def test_a_recording_of_feed_steps_recovers_the_rigs_q_within_its_standard_error(
    capsys: pytest.CaptureFixture[str], feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    output = tmp_path / "fit.yaml"
    files = map(str, feed_steps_recording)
    report = run_json(
        capsys,
        "--mcap",
        *files,
        "--ripple-period",
        str(RIG_RIPPLE_PERIOD_S),
        "--output",
        str(output),
    )
    q = report["fractal_dimension"]
    # the standard error is estimated from 3 degrees of freedom: the rig's Q lies within
    # one of them 61 % of the time, within the 99 % interval (5.84 of them) reliably
    assert abs(q["value"] - RIG_FRACTAL_DIMENSION) <= T_99_3_DOF * q["standard_error"]
    assert q["value"] == pytest.approx(RIG_FRACTAL_DIMENSION, rel=5e-4)
    windows = report["windows"]
    assert [round(w["particle_size_m"], 3) for w in windows] == [0.01, 0.02, 0.03, 0.04, 0.05]
    assert all(w["mass_flow_kg_s"] == 40.0 and w["samples"] > 300 for w in windows)
    assert report["summary"]["rows"] == 5
    # the plant parameters came from the recording; the file is one the node accepts
    written = read_node_parameters(output)
    assert written["fractal_dimension"] == pytest.approx(q["value"])
    assert written["inner_diameter"] == 0.25
    # one sample scatters about the window's mean (the idlers' ripple) far more than the
    # windows' means about the fit: the node's measurement interval takes the samples'
    scatter = report["measurement_scatter"]["relative"]
    assert written["uncertainty"]["measurement_scatter"] == pytest.approx(scatter)
    assert scatter > 10 * written["uncertainty"]["residual_scatter"]
    # what auto takes: t sqrt(u^2 + sigma^2), u a hundredth of sigma here
    low, high = report["sample_interval"]
    assert report["intervals"]["measurement_relative"][1] < low <= high
    assert high == pytest.approx(report["intervals"]["student_t"] * scatter, rel=1e-3)


def test_csv_and_mcap_together_or_neither_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert "give either a CSV file or --mcap FILE..." in refusal(capsys)
    assert "give either a CSV file or --mcap FILE..." in refusal(
        capsys, str(STUDY_CSV), "--mcap", str(tmp_path / "x.mcap")
    )


def test_a_recording_without_steady_feed_is_refused_by_name(
    capsys: pytest.CaptureFixture[str], feed_steps_recording: list[Path]
) -> None:
    line = refusal(capsys, "--mcap", *map(str, feed_steps_recording), "--steady-for", "20")
    assert "no steady window in the recording: no feed held for 20 s" in line


def test_the_model_parameters_in_force_over_the_windows_are_used_and_a_change_between_them_refused(
    feed_steps_recording: list[Path],
) -> None:
    recordings = Recordings(feed_steps_recording)
    windows, recorded_changes = recorded_windows(recordings, WindowSettings())
    assert recorded_changes == []  # nothing was changed in that run
    first, second = windows[0].start_s, windows[1].start_s

    def change(at_s: float, name: str, value: str) -> SettingChange:
        return SettingChange(nanoseconds(at_s), "/lateral_force_model", name, value)

    before = recorded_model_parameters(
        recordings, windows, [change(first - 1, "bulk_density", "900.0")]
    )
    assert before["bulk_density"] == 900.0
    fitted_only = recorded_model_parameters(
        recordings, windows, [change((first + second) / 2, "fractal_dimension", "2.2")]
    )
    assert fitted_only["bulk_density"] == 1200.0
    with pytest.raises(CalibrationInputError) as refused:
        recorded_model_parameters(
            recordings, windows, [change((first + second) / 2, "bulk_density", "900.0")]
        )
    assert "/lateral_force_model's bulk_density changed from 1200.0 to 900.0 before the window" in (
        str(refused.value)
    )


def test_predict_gives_any_feeds_prediction_with_its_intervals(
    capsys: pytest.CaptureFixture[str],
) -> None:
    report = run_json(
        capsys, str(STUDY_CSV), "--predict", "0.03", "166.6667", "--predict", "0.06", "80", "3"
    )
    at_30mm, at_60mm = report["predictions"]
    fitted = LateralForceModel(ModelParameters())
    # the 30 mm row's feed: the row's prediction and intervals (3.44 % is the narrowest)
    assert at_30mm["predicted_n"] == pytest.approx(55.36, abs=0.01)
    assert at_30mm["interval_n"] / at_30mm["predicted_n"] == pytest.approx(0.0344, abs=1e-4)
    assert at_60mm["belt_speed_m_s"] == 3.0
    assert at_60mm["predicted_n"] == pytest.approx(float(fitted.predict(0.06, 80.0, 3.0)), rel=1e-5)
    # beyond the largest size fitted the model is less sure than at it (50 mm: +-5.05 %)
    assert at_60mm["interval_n"] / at_60mm["predicted_n"] > 0.0505
    assert at_60mm["measurement_interval_n"] > at_60mm["interval_n"]


@pytest.mark.parametrize(
    ("values", "named"),
    [
        (["0.3", "100"], "--predict: particle size must lie in (0, 0.25) m, got 0.3"),
        (["0.03", "nan"], "--predict: mass flow must lie in (0, 11781] kg/s, got nan"),
        (["0.03", "100", "50"], "--predict: belt speed must lie in [0.01, 20] m/s, got 50"),
        (["0.03"], "--predict takes SIZE_M MASS_FLOW_KG_S [BELT_SPEED_M_S], got 1 values"),
    ],
)
def test_a_feed_to_predict_outside_the_models_bounds_is_refused_naming_it(
    capsys: pytest.CaptureFixture[str], values: list[str], named: str
) -> None:
    assert refusal(capsys, str(STUDY_CSV), "--predict", *values) == f"calibrate: error: {named}"
