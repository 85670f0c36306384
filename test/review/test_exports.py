"""review's exports of a recording: the CSV holds every measured force with the prediction
of its time, the .rrd has the live supervisor's entity paths and values, the plot is a
picture of the recording.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from mcap_files import read_with_rosbags
from rrd_files import column_values, read_rrd

from pipe_conveyor_monitor.tools.review import main as review

pytestmark = pytest.mark.ros

MEASURED = "/belt/lateral_force"


def recorded_forces(files: list[Path]) -> list[float]:
    """The measured forces in the files, by rosbags, in stamp order."""
    messages = [r.message for r in read_with_rosbags(files) if r.topic == MEASURED]
    messages.sort(key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    return [m.wrench.force.x for m in messages]


def test_the_csv_has_a_row_per_measured_force_with_the_latest_prediction(
    feed_steps_recording: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "forces.csv"
    assert review([*map(str, feed_steps_recording), "--csv", str(path)]) == 0
    with path.open(newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert f"wrote {len(rows)} rows to {path}" in capsys.readouterr().out
    forces = sorted(
        (float(r["time_s"]), float(r["measured_force_n"])) for r in rows if r["gauge"] == "gauge_0"
    )
    assert [f for _, f in forces] == pytest.approx(recorded_forces(feed_steps_recording), rel=1e-5)
    predicted = [float(r["predicted_force_n"]) for r in rows if r["predicted_force_n"]]
    assert len(predicted) > 0.9 * len(rows)
    assert 5.0 < min(predicted) < max(predicted) < 25.0  # 10 to 50 mm at 40 kg/s


def test_the_rrd_has_the_live_entity_paths_and_the_recorded_forces(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    path = tmp_path / "review.rrd"
    assert review([*map(str, feed_steps_recording), "--rrd", str(path)]) == 0
    offline = read_rrd(path)
    (viewer,) = feed_steps_recording[0].parent.glob("monitor_*.rrd")
    live = read_rrd(viewer)
    scalars = {n.split(":")[0] for n in live.column_names if ":Scalars" in n}
    assert scalars <= {n.split(":")[0] for n in offline.column_names}
    entity = "/conveyor/force/measured/gauge_0"
    assert column_values(offline, entity) == pytest.approx(
        recorded_forces(feed_steps_recording), rel=1e-9
    )


def test_the_plot_is_a_picture_of_the_recording(
    feed_steps_recording: list[Path], tmp_path: Path
) -> None:
    path = tmp_path / "review.png"
    assert review([*map(str, feed_steps_recording), "--plot", str(path)]) == 0
    image = np.asarray(matplotlib.image.imread(path))
    height, width = image.shape[:2]
    assert width >= 1000
    assert height >= 600
    assert image[..., :3].std() > 0.05  # drawn on, not a blank page
