"""The demo as a station: the shipped simulated station (config/simulated_station.yaml) run
by the monitor command on a scenario whose overlap turns past the limit. belt_rotation is
the one incident, raised on station_3 once the overlap has been 30 degrees off for the
debounce; the recording holds the station's pattern with the overlap turning, and review
lists the incident; redetected with its recorded settings it is the same incident, with a
rotation limit beyond the overlap's 72 degrees it is gone, and with one of 50 degrees it
opens later, as the overlap passes 50 degrees.
"""

from __future__ import annotations

import json
import math
import statistics
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import yaml
from mcap_files import read_with_rosbags

from pipe_conveyor_monitor.core.units import NS_PER_S

pytestmark = pytest.mark.process

REPO = Path(__file__).parents[2]
BIN = Path(sys.prefix) / "bin"
RATE = math.radians(12.0)  # rad/s: 12 degrees a second, from 2 s for 6 s
DEBOUNCE_S = 1.0


def test_the_simulated_station_turning_raises_belt_rotation_and_review_shows_it(
    tmp_path: Path,
) -> None:
    scenario = tmp_path / "turning.yaml"
    scenario.write_text(
        yaml.safe_dump(
            {
                "duration": 10.0,
                "feed": [{"time": 0.0, "particle_size": 0.03, "mass_flow": 83.3}],
                "events": [
                    {"kind": "overlap_rotation", "start": 2.0, "duration": 6.0, "rate": RATE}
                ],
            }
        ),
        "utf-8",
    )
    parameters = yaml.safe_load((REPO / "config" / "simulated_station.yaml").read_text("utf-8"))
    parameters["/**/supervisor"]["ros__parameters"]["belt_rotation_debounce"] = DEBOUNCE_S
    station = tmp_path / "station.yaml"
    station.write_text(yaml.safe_dump(parameters), "utf-8")
    output = tmp_path / "out"
    command = [str(BIN / "monitor"), "--scenario", scenario, "--params-file", station]
    demo = subprocess.run(
        [*map(str, command), "--output", str(output)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert demo.returncode == 0, demo.stdout + demo.stderr
    assert "incidents (1), times from the start:" in demo.stdout, demo.stdout
    assert "WARN   belt_rotation on station_3: the overlap" in demo.stdout

    recordings = sorted(output.glob("*.mcap"))
    report, plot = tmp_path / "review.json", tmp_path / "review.png"
    reviewed = subprocess.run(
        [str(BIN / "review"), *map(str, recordings), "--json", str(report), "--plot", str(plot)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert reviewed.returncode == 0, reviewed.stderr
    (incident,) = json.loads(report.read_text("utf-8"))["incidents"]
    assert (incident["rule"], incident["subject"]) == ("belt_rotation", "station_3")
    # the plot has the station's panel: taller than one of forces and feed alone (6.5 in)
    assert np.asarray(matplotlib.image.imread(plot)).shape[0] >= 8 * 110
    patterns = [r for r in read_with_rosbags(recordings) if r.topic == "/station/pattern"]
    offsets = [
        (r.log_time_ns, math.degrees(float(kv.value)))
        for r in patterns
        for kv in r.message.values
        if kv.key == "overlap_offset_rad" and kv.value != "none"
    ]
    # on its roller before it turns (the first second's patterns), and where the turn ended
    # (6 s at 12 degrees a second) over the last second's: a window a loaded machine took
    # only part of a roller's forces in may read a few degrees off while the belt turns
    assert statistics.median(d for _, d in offsets[:10]) == pytest.approx(0.0, abs=3.0)
    last_second = [d for t, d in offsets if t >= offsets[-1][0] - NS_PER_S]
    assert statistics.median(last_second) == pytest.approx(72.0, abs=3.0)

    def redetected(*overrides: str) -> list[str]:
        sets = [part for text in overrides for part in ("--set", text)]
        done = subprocess.run(
            [str(BIN / "review"), *map(str, recordings), "--redetect", *sets],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert done.returncode == 0, done.stderr
        heading = "redetected with the recorded settings"
        lines = done.stdout.splitlines()
        (start,) = [k for k, line in enumerate(lines) if line.startswith(heading)]
        return lines[start:]

    recorded = redetected()
    assert recorded[0].endswith(": 1 incidents (1 recorded)"), recorded
    assert "as recorded" in recorded[1]
    assert "belt_rotation on station_3" in recorded[1]
    beyond = redetected(f"belt_rotation_limit={math.radians(80.0)}")
    assert beyond[0].endswith(": 0 incidents (1 recorded)"), beyond
    assert "GONE" in beyond[1]
    later = redetected(f"belt_rotation_limit={math.radians(50.0)}")
    assert later[0].endswith(": 1 incidents (1 recorded)"), later
    (moved,) = [
        line for line in later[1:] if "belt_rotation on station_3" in line and "NEW" in line
    ]
    moved_start = float(moved.split()[0])
    (was,) = [line for line in later[1:] if "GONE" in line]
    # 20 degrees more of turning at 12 degrees a second: 1.7 s later
    assert float(was.split()[0]) + 1.2 <= moved_start <= float(was.split()[0]) + 2.4
