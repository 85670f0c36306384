"""review's exports of a recording: the CSV holds every measured force with the prediction
of its time, the .rrd has the live supervisor's entity paths and values, the plot is a
picture of the recording.
"""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from mcap_files import read_with_rosbags
from rrd_files import column_values, read_rrd

from pipe_conveyor_monitor.review import exports
from pipe_conveyor_monitor.review.streams import Sample, Signal
from pipe_conveyor_monitor.tools.review import main as review
from pipe_conveyor_monitor.visualisation.rerun_sink import rerun_binary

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


def test_an_rrd_sent_in_many_blocks_is_one_stream_that_rerun_verifies_and_reads(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(exports, "RRD_BLOCK", 100)
    forces = [float(k) for k in range(1000)]
    samples = [
        Sample(Signal.MEASURED, "gauge_0", 1.0 + k / 100, 0.0, f) for k, f in enumerate(forces)
    ]
    samples.insert(500, Sample(Signal.EVENT, "gauge_0", 6.0, 0.0, 0.0, text="opened: a lump"))
    path = tmp_path / "blocks.rrd"
    assert exports.write_rrd(path, samples, absolute_limit=150.0) is None
    assert list(tmp_path.iterdir()) == [path]  # its parts are gone
    verified = subprocess.run(
        [rerun_binary(), "rrd", "verify", str(path)], capture_output=True, text=True, check=False
    )
    assert verified.returncode == 0, verified.stderr
    table = read_rrd(path)
    assert column_values(table, "/conveyor/force/measured/gauge_0") == forces
    (text,) = [n for n in table.column_names if n.startswith("/conveyor/warnings:TextLog:text")]
    assert [t for t in table.column(text).to_pylist() if t] == [["opened: a lump"]]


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
