"""What every benchmark shares: the environment (DDS on this machine, in a domain of its
own), one result row, the machine's description, and how a script hands its rows over.

A benchmark prints figures; it asserts nothing. Each row is a figure beside its floor (the
same work done by the bare library, measured in the same run, where there is one), the
ratio, the target, and whether the target is met.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from mcap.reader import make_reader

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the ROS packages

REPO = Path(__file__).parents[1]
BENCH = Path(__file__).parent

__all__ = ["BENCH", "REPO", "Result", "arguments", "machine", "recorded_counts", "report"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class Result:
    """One figure. ``floor``: the bare library's figure in the same run (None: no floor);
    ``target``: in words, e.g. ``<= 2 x floor``; ``met``: None where there is no target.
    """

    benchmark: str
    figure: str
    value: float
    unit: str
    floor: float | None = None
    target: str = ""
    met: bool | None = None
    note: str = ""

    @property
    def ratio(self) -> float | None:
        """The figure over its floor."""
        return None if not self.floor else self.value / self.floor


def arguments(
    description: str, parser: argparse.ArgumentParser | None = None
) -> argparse.Namespace:
    """The options every benchmark takes: ``--smoke`` (a short run that proves the script
    still works; its figures mean little) and ``--json FILE`` (where the rows go).
    """
    parser = parser or argparse.ArgumentParser(description=description)
    parser.add_argument("--smoke", action="store_true", help="a short run, figures not meant")
    parser.add_argument("--json", type=Path, help="write the result rows to this file")
    return parser.parse_args()


def machine() -> dict[str, str]:
    """Cores and CPU model (Linux), Python and the platform."""
    model = "unknown"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cores": str(cores), "cpu": model, "python": sys.version.split()[0]}


def report(rows: Sequence[Result], json_path: Path | None) -> None:
    """Print each row; write them all to ``json_path`` when given."""
    for row in rows:
        floor = "" if row.floor is None else f" (floor {row.floor:.4g}, ratio {row.ratio:.2f})"
        verdict = "" if row.met is None else f" [{row.target}: {'met' if row.met else 'MISSED'}]"
        print(f"{row.benchmark}: {row.figure} = {row.value:.4g} {row.unit}{floor}{verdict}")
    if json_path is not None:
        records = [dataclasses.asdict(row) | {"ratio": row.ratio} for row in rows]
        json_path.write_text(json.dumps(records, indent=1), encoding="utf-8")


def recorded_counts(directory: Path) -> dict[str, int]:
    """Messages per topic in the MCAP files (from their summaries)."""
    counts: dict[str, int] = {}
    for path in directory.glob("*.mcap"):
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        assert summary.statistics is not None
        topics = {c.id: c.topic for c in summary.channels.values()}
        for channel, n in summary.statistics.channel_message_counts.items():
            counts[topics[channel]] = counts.get(topics[channel], 0) + n
    return counts
