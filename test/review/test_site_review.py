"""review --site over two conveyors' recording directories: one table of both conveyors'
incidents in time order, the same as their two single reviews merged, read in parallel; a
directory that is not a conveyor's is named.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import matplotlib.colors
import matplotlib.image
import numpy as np
import pytest
from mcap_files import cut_before

from pipe_conveyor_monitor.review.exports import LEVEL_COLOURS

pytestmark = pytest.mark.process

BIN = Path(sys.prefix) / "bin"
FIELDS = ("subject", "rule", "level", "start_s", "end_s", "state", "peak", "limit")


def review(*arguments: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / "review"), *arguments], capture_output=True, text=True, check=False, timeout=300
    )


def single(directory: Path, tmp_path: Path) -> list[dict[str, Any]]:
    path = tmp_path / f"{directory.name}.json"
    files = sorted(map(str, directory.glob("*.mcap")))
    assert review(*files, "--json", str(path)).returncode == 0
    incidents: list[dict[str, Any]] = json.loads(path.read_text("utf-8"))["incidents"]
    return incidents


@pytest.fixture
def site(feed_steps_recording: list[Path], tmp_path: Path) -> Path:
    """A site directory: conveyor_1 the whole recording, conveyor_2 the same run cut by a
    crash while its first incident was open (its incidents from the events up to then).
    """
    (recording,) = feed_steps_recording
    root = tmp_path / "site"
    (root / "conveyor_1").mkdir(parents=True)
    (root / "conveyor_2").mkdir()
    shutil.copy(recording, root / "conveyor_1" / recording.name)
    first = single(root / "conveyor_1", tmp_path)[0]
    crash_ns = int((first["start_s"] + first["end_s"]) / 2 * 1e9)
    cut_before(recording, crash_ns, root / "conveyor_2" / recording.name)
    return root


def test_one_table_of_both_conveyors_equal_to_their_two_reviews_merged(
    site: Path, tmp_path: Path
) -> None:
    path = tmp_path / "site.json"
    result = review("--site", str(site), "--jobs", "2", "--json", str(path))
    assert result.returncode == 0, result.stderr
    merged = sorted(
        (
            {"conveyor": name} | {k: incident[k] for k in FIELDS}
            for name in ("conveyor_1", "conveyor_2")
            for incident in single(site / name, tmp_path)
        ),
        key=lambda i: (i["start_s"], i["conveyor"]),
    )
    table = json.loads(path.read_text("utf-8"))["incidents"]
    assert table == merged
    states = {(i["conveyor"], round(i["start_s"], 6)): i["state"] for i in table}
    first = round(min(i["start_s"] for i in table), 6)  # events give it to the microsecond
    assert (states["conveyor_1", first], states["conveyor_2", first]) == ("cleared", "open")
    assert f"incidents ({len(table)}), in time:" in result.stdout


def test_conveyor_directories_given_one_by_one_are_the_same_site(
    site: Path, tmp_path: Path
) -> None:
    whole, apart = tmp_path / "whole.json", tmp_path / "apart.json"
    assert review("--site", str(site), "--json", str(whole)).returncode == 0
    one_by_one = [str(site / "conveyor_1"), str(site / "conveyor_2")]
    assert review("--site", *one_by_one, "--jobs", "1", "--json", str(apart)).returncode == 0
    assert (
        json.loads(whole.read_text("utf-8"))["incidents"]
        == json.loads(apart.read_text("utf-8"))["incidents"]
    )


def test_a_directory_of_no_recording_is_named_and_a_broken_conveyor_does_not_hide_the_others(
    site: Path, tmp_path: Path
) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    refused = review("--site", str(empty))
    assert refused.returncode == 2
    assert refused.stderr == f"review: error: {empty}: no MCAP files in it or in its folders\n"
    (site / "conveyor_3").mkdir()
    (site / "conveyor_3" / "broken.mcap").write_bytes(b"not an mcap file")
    partial = review("--site", str(site))
    assert partial.returncode == 1, partial.stderr
    assert "conveyor_3: NOT REVIEWED: " in partial.stdout
    assert "conveyor_1: " in partial.stdout
    assert review("--site", str(site), "--csv", str(tmp_path / "p.csv")).returncode == 2


def test_the_site_plot_is_a_timeline_with_a_row_per_conveyor_and_a_bar_per_incident(
    site: Path, tmp_path: Path
) -> None:
    path, report = tmp_path / "site.png", tmp_path / "site.json"
    result = review("--site", str(site), "--json", str(report), "--plot", str(path))
    assert result.returncode == 0, result.stderr
    image = np.asarray(matplotlib.image.imread(path))
    assert image.shape[1] >= 1000
    levels = {i["level"] for i in json.loads(report.read_text("utf-8"))["incidents"]}
    assert levels
    for level in levels:  # each level's bars are drawn in its colour
        colour = np.array(matplotlib.colors.to_rgb(LEVEL_COLOURS[level]))
        assert (np.abs(image[..., :3] - colour).max(axis=-1) < 0.02).sum() > 50, level
