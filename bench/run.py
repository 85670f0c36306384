"""``make bench``: every benchmark, each as a process of its own, then one table.

    PYTHONPATH=test:bench .venv/bin/python bench/run.py [--smoke [--jobs N]] [--only NAME ...]
        [--json bench/results.json]

Writes the rows of all benchmarks with the machine's description to the JSON file and
prints a table: figure, floor (the bare library in the same run), ratio, target, met or
missed. ``--smoke`` runs each benchmark briefly, only to show that it still runs (CI does
this); its figures mean nothing, so ``--jobs`` may run that many at once, each benchmark in
a ROS domain of its own.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from common import BENCH, Result, machine

BENCHMARKS = (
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
)


def run(name: str, smoke: bool, domain: int) -> tuple[list[Result], float]:
    """The rows of one benchmark and its wall time, s; its nodes in ROS domain ``domain``."""
    print(f"--- {name}", flush=True)
    with tempfile.TemporaryDirectory() as directory:
        out = Path(directory) / "rows.json"
        command = [sys.executable, str(BENCH / f"{name}.py"), "--json", str(out)]
        start = time.monotonic()
        subprocess.run(
            command + (["--smoke"] if smoke else []),
            check=True,
            env=os.environ | {"ROS_DOMAIN_ID": str(domain)},
        )
        wall = time.monotonic() - start
        rows = [
            Result(**{k: v for k, v in r.items() if k != "ratio"})
            for r in json.loads(out.read_text("utf-8"))
        ]
    return rows, wall


def domains(count: int) -> list[int]:
    """``count`` ROS domain ids from this run's own (ROS_DOMAIN_ID) on, within 1..100."""
    first = int(os.environ["ROS_DOMAIN_ID"])
    return [1 + (first - 1 + k) % 100 for k in range(count)]


def table(rows: list[Result]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| benchmark | figure | value | floor | ratio | target | met |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        floor = "" if row.floor is None else f"{row.floor:.4g}"
        ratio = "" if row.ratio is None else f"{row.ratio:.2f}"
        met = "" if row.met is None else ("met" if row.met else "**missed**")
        lines.append(
            f"| {row.benchmark} | {row.figure} | {row.value:.4g} {row.unit} | {floor} | {ratio} "
            f"| {row.target} | {met} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--smoke", action="store_true")
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, default=list(BENCHMARKS))
    parser.add_argument("--json", type=Path, default=BENCH / "results.json")
    parser.add_argument("--jobs", type=int, default=1, help="benchmarks at once (--smoke only)")
    options = parser.parse_args()
    if options.jobs > 1 and not options.smoke:
        parser.error("--jobs runs benchmarks side by side: their figures would mean nothing")
    with ThreadPoolExecutor(max_workers=options.jobs) as pool:
        results = pool.map(
            run, options.only, [options.smoke] * len(options.only), domains(len(options.only))
        )
    rows: list[Result] = []
    walls: dict[str, float] = {}
    for name, (found, wall) in zip(options.only, results, strict=True):
        walls[name] = wall
        rows += found
    host = machine()
    options.json.write_text(
        json.dumps(
            {
                "machine": host,
                "smoke": options.smoke,
                "wall_s": walls,
                "rows": [r.__dict__ | {"ratio": r.ratio} for r in rows],
            },
            indent=1,
        ),
        encoding="utf-8",
    )
    print(f"\nmachine: {host['cores']} cores, {host['cpu']}, Python {host['python']}")
    print(table(rows))
    print(f"\nrows written to {options.json}")


if __name__ == "__main__":
    main()
