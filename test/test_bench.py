"""``make bench`` still runs: every benchmark, briefly (``--smoke``, one at a time: on the one
core a test worker keeps to, the recorder's 20,000 msg/s flood beside the demo starved the
demo's supervisor past its scenario's end), as CI's
proof that the scripts work. Their figures are not checked here (no timing in the tests); that each
benchmark gave its rows, with numbers, is.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from plant_network import namespaces_unavailable

pytestmark = [pytest.mark.process, pytest.mark.slow]

REPO = Path(__file__).parents[1]
BENCHMARKS = {
    "recorder",
    "signal_chain",
    "node_cpu",
    "station",
    "station_false_alarms",
    "latency",
    "review",
    "soak",
    "site",
    "virtual_rig",
}
"""The benchmarks that give rows; ``site`` only where network namespaces can be made."""


def tracebacks(stderr: str) -> str:
    """Every traceback in ``stderr`` (a failed benchmark's own, not only the runner's, which
    may come after other benchmarks' output), each to 2,000 characters, and the tail.
    """
    starts = [found.start() for found in re.finditer(r"^Traceback \(", stderr, re.MULTILINE)]
    return "\n...\n".join([*(stderr[k : k + 2000] for k in starts), stderr[-1500:]])


def test_every_benchmark_runs_and_the_table_lists_its_rows(tmp_path: Path) -> None:
    results = tmp_path / "results.json"
    done = subprocess.run(
        [
            sys.executable,
            str(REPO / "bench" / "run.py"),
            "--smoke",
            "--jobs",
            "1",
            "--json",
            str(results),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env=os.environ | {"PYTHONPATH": f"{REPO / 'test'}:{REPO / 'bench'}"},
        check=False,
    )
    assert done.returncode == 0, tracebacks(done.stderr)
    document = json.loads(results.read_text("utf-8"))
    rows = document["rows"]
    expected = BENCHMARKS - ({"site"} if namespaces_unavailable() else set())
    assert {row["benchmark"] for row in rows} == expected
    assert all(math.isfinite(row["value"]) for row in rows)
    assert document["machine"]["cores"].isdigit()
    table = done.stdout[done.stdout.index("| benchmark |") :]
    assert all(f"| {row['benchmark']} | {row['figure']} |" in table for row in rows)
