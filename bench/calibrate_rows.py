"""Time, peak memory and output size of ``calibrate --json`` on a large CSV: the study's five
sizes at several feeds, with 2 % noise, repeated to ``--rows`` rows.

    PYTHONPATH=test:bench .venv/bin/python bench/calibrate_rows.py [--rows 1000000]

calibrate runs as its own process; its peak resident memory comes from getrusage. A
benchmark, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipe_conveyor_monitor.physics.parameters import ModelParameters
from pipe_conveyor_monitor.physics.predictor import LateralForceModel

REPO = Path(__file__).parents[1]


def write_rows(path: Path, rows: int) -> None:
    rng = np.random.default_rng(7)
    sizes = rng.choice([0.01, 0.02, 0.03, 0.04, 0.05], size=rows)
    flows = rng.choice([40.0, 83.3, 120.0, 166.7], size=rows)
    forces = LateralForceModel(ModelParameters()).predict(sizes, flows, 2.0)
    forces *= 1.0 + 0.02 * rng.standard_normal(rows)
    table = np.column_stack([sizes, flows, forces])
    header = "particle_size_m,mass_flow_kg_s,lateral_force_n"
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.6g")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=1_000_000)
    arguments = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        data = Path(directory) / "rows.csv"
        write_rows(data, arguments.rows)
        started = time.monotonic()
        result = subprocess.run(
            [sys.executable, "-m", "pipe_conveyor_monitor.tools.calibrate", str(data), "--json"],
            capture_output=True,
            check=True,
            cwd=REPO,
        )
        wall = time.monotonic() - started
        size_mb = data.stat().st_size / 1e6
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # KiB on Linux
    print(
        f"calibrate --json, {arguments.rows} rows ({size_mb:.1f} MB of CSV): {wall:.1f} s, "
        f"peak memory {peak_mb:.0f} MB, {len(result.stdout)} bytes of JSON"
    )


if __name__ == "__main__":
    main()
