"""A site's recordings reviewed together: each conveyor's recording directory reviewed as
one conveyor's (:func:`~.report.review`), the conveyors in parallel processes, and their
incidents in one table in time order, each with its conveyor.

A directory that holds MCAP files is one conveyor, named after the directory; one that
holds none is a site, each of its subdirectories that holds MCAP files a conveyor.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import datetime
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.report import review

__all__ = ["SiteIncident", "SiteReview", "TimelineIncident", "conveyor_recordings", "site_review"]

INCIDENT_FIELDS = ("subject", "rule", "level", "start_s", "end_s", "state", "peak", "limit")
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


@dataclasses.dataclass(frozen=True)
class TimelineIncident:
    """One bar of a site's timeline: its conveyor, start and end (s since the epoch; None:
    still open when the recording ends) and level (DiagnosticStatus's number).
    """

    conveyor: str
    start_s: float
    end_s: float | None
    level: int


@dataclasses.dataclass(frozen=True)
class SiteIncident:
    """One incident of the site's table: its conveyor and the incident as its conveyor's
    review gives it (subject: the gauge, ``feed`` or ``prediction``; times in s).
    """

    conveyor: str
    subject: str
    rule: str
    level: int
    start_s: float
    end_s: float | None
    state: str
    peak: float
    limit: float


@dataclasses.dataclass(frozen=True)
class SiteReview:
    """Each conveyor's review (its JSON, by conveyor), the conveyors that could not be
    reviewed and why, and every incident in time order.
    """

    conveyors: dict[str, dict[str, Any]]
    failed: dict[str, str]
    incidents: list[SiteIncident]

    def as_json(self) -> dict[str, Any]:
        """The site's report as plain JSON values."""
        return {
            "conveyors": self.conveyors,
            "failed": self.failed,
            "incidents": [dataclasses.asdict(i) for i in self.incidents],
        }

    def timeline(self) -> tuple[dict[str, tuple[float, float]], list[TimelineIncident]]:
        """Each reviewed conveyor's recorded span (s since the epoch) and the incidents as
        the site's timeline plot draws them.
        """
        spans = {
            name: (_epoch_s(report["start"]), _epoch_s(report["end"]))
            for name, report in self.conveyors.items()
        }
        bars = [TimelineIncident(i.conveyor, i.start_s, i.end_s, i.level) for i in self.incidents]
        return spans, bars

    def as_text(self) -> str:
        """The site's table for a person."""
        lines = [f"site of {len(self.conveyors) + len(self.failed)} conveyors:"]
        for name, report in self.conveyors.items():
            lines.append(
                f"  {name}: {report['namespace'] or '/'}, {len(report['files'])} files, "
                f"{report['start']} to {report['end']}, {len(report['incidents'])} incidents"
            )
        for name, why in self.failed.items():
            lines.append(f"  {name}: NOT REVIEWED: {why}")
        width = max((len(i.conveyor) for i in self.incidents), default=8)
        lines.append(f"incidents ({len(self.incidents)}), in time:")
        for i in self.incidents:
            start = datetime.datetime.fromtimestamp(i.start_s, datetime.UTC)
            lasted = "open" if i.end_s is None else f"{i.end_s - i.start_s:8.2f} s"
            lines.append(
                f"  {start:%Y-%m-%dT%H:%M:%S.%f}Z  {i.conveyor:{width}}  {i.subject:10} "
                f"{i.rule:19} {LEVELS.get(i.level, str(i.level)):5} {lasted:>10}  {i.state:7} "
                f"peak {i.peak:.4g} (limit {i.limit:.4g})"
            )
        return "\n".join(lines)


def _epoch_s(iso: str) -> float:
    return datetime.datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()


def conveyor_recordings(directories: Sequence[Path]) -> dict[str, list[Path]]:
    """Each conveyor's MCAP files, by conveyor name.

    Raises:
        ReviewError: a directory that is none, holds no conveyor, or two of one name.
    """
    found: dict[str, list[Path]] = {}
    for directory in directories:
        if not directory.is_dir():
            raise ReviewError(f"{directory}: not a directory of recordings")
        files = sorted(directory.glob("*.mcap"))
        conveyors = (
            {directory.name: files}
            if files
            else {
                sub.name: sorted(sub.glob("*.mcap"))
                for sub in sorted(directory.iterdir())
                if sub.is_dir() and any(sub.glob("*.mcap"))
            }
        )
        if not conveyors:
            raise ReviewError(f"{directory}: no MCAP files in it or in its folders")
        for name, paths in conveyors.items():
            if name in found:
                raise ReviewError(
                    f"two conveyors named {name!r}: {found[name][0].parent}, {directory}"
                )
            found[name] = paths
    return found


def _reviewed(files: list[Path]) -> dict[str, Any]:
    """One conveyor's review as JSON (run in a worker process)."""
    return review(Recordings(files)).as_json()


def site_review(conveyors: Mapping[str, list[Path]], jobs: int) -> SiteReview:
    """Every conveyor reviewed, ``jobs`` at a time in processes of their own, and the
    site's table.
    """
    reports: dict[str, dict[str, Any]] = {}
    failed: dict[str, str] = {}
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {name: pool.submit(_reviewed, files) for name, files in conveyors.items()}
        for name, future in futures.items():
            try:
                reports[name] = future.result()
            except (ReviewError, OSError) as error:
                failed[name] = str(error)
    incidents = [
        SiteIncident(conveyor=name, **{k: incident[k] for k in INCIDENT_FIELDS})
        for name, report in reports.items()
        for incident in report["incidents"]
    ]
    incidents.sort(key=lambda i: (i.start_s, i.conveyor))
    return SiteReview(reports, failed, incidents)
