"""review: the incident report of the supervisor's recordings.

    review FILE.mcap... [--start T] [--end T] [--json FILE] [--plot FILE.png] [--csv FILE]
           [--rrd FILE.rrd] [--redetect [--set NAME=VALUE ...]]
    review --site DIRECTORY... [--jobs N] [--json FILE] [--plot FILE.png]

Prints the time span, every topic with its type, count, rate and gaps, the recorded
settings, and the incidents with the feed at their peak, cross-checked against the force
streams. ``--start``/``--end``: seconds from the start of the recording, or an ISO time.
``--redetect`` runs detection again on the recorded streams, with the recorded settings and
any ``--set``, each recorded change of a setting taking effect at its time, and lists what
it would have raised beside what was raised. A file this cannot use is one line and exit
status 2; a truncated file is read up to its damage, a damaged chunk is skipped and named,
a message not of its type counted.

``--site``: the directories are conveyors' recording directories (or a site's, with a folder
per conveyor); each conveyor is reviewed as above, ``--jobs`` at a time in processes of
their own, and their incidents listed in one table in time order (``--plot``: as a timeline,
a row per conveyor). A conveyor that cannot be reviewed is named with the reason, and the
status is then 1 (2 when none can be).
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.detection.overload import Incident
from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.incidents import RecordedIncident
from pipe_conveyor_monitor.review.recorded_station import recorded_station
from pipe_conveyor_monitor.review.recordings import Recordings
from pipe_conveyor_monitor.review.redetect import detection_settings, redetect
from pipe_conveyor_monitor.review.report import Review, review
from pipe_conveyor_monitor.review.site_review import conveyor_recordings, site_review
from pipe_conveyor_monitor.review.streams import samples
from pipe_conveyor_monitor.review.suite_topics import SuiteTopics
from pipe_conveyor_monitor.tools.cli import REFUSED, refuse
from pipe_conveyor_monitor.tools.errors import ToolInputError
from pipe_conveyor_monitor.tools.time_arguments import time_argument

__all__ = ["main"]

MATCH_TOLERANCE_S = 0.05


def main(argv: Sequence[str] | None = None) -> int:
    """Print the report (and write what was asked for); 2 when the files cannot be used."""
    arguments = _parser().parse_args(argv)
    try:
        return _site(arguments) if arguments.site else _run(arguments)
    except REFUSED as error:
        return refuse("review", error)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="review", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "files",
        nargs="+",
        type=Path,
        help="MCAP files (the parts of a run); with --site, directories",
    )
    parser.add_argument(
        "--site", action="store_true", help="review conveyors' recording directories together"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=len(os.sched_getaffinity(0)),
        help="conveyors reviewed at once (--site; default: this process's cores)",
    )
    parser.add_argument("--start", help="s from the start of the recording, or an ISO time")
    parser.add_argument("--end", help="s from the start of the recording, or an ISO time")
    parser.add_argument("--json", type=Path, help="write the report as JSON here")
    parser.add_argument("--plot", type=Path, help="write a plot (PNG) here")
    parser.add_argument("--csv", type=Path, help="write the force streams as CSV here")
    parser.add_argument("--rrd", type=Path, help="write the recording as rerun data here")
    parser.add_argument("--redetect", action="store_true", help="run detection again")
    parser.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="a detection setting"
    )
    return parser


def _progress() -> Callable[[int], None]:
    if not sys.stderr.isatty():
        return lambda _: None

    def show(count: int) -> None:
        print(f"\rreview: {count} messages read", end="", file=sys.stderr, flush=True)

    return show


SINGLE_ONLY = ("start", "end", "csv", "rrd", "redetect", "set")


def _site(arguments: argparse.Namespace) -> int:
    given = [f"--{name}" for name in SINGLE_ONLY if getattr(arguments, name)]
    if given:
        raise ToolInputError(f"{', '.join(given)}: for one conveyor's recording, not --site")
    if arguments.jobs < 1:
        raise ToolInputError(f"--jobs {arguments.jobs}: at least 1")
    report = site_review(conveyor_recordings(arguments.files), arguments.jobs)
    if not report.conveyors:
        raise ReviewError("; ".join(f"{name}: {why}" for name, why in report.failed.items()))
    print(report.as_text())
    if arguments.json:
        arguments.json.write_text(json.dumps(report.as_json(), indent=2), encoding="utf-8")
    if arguments.plot:
        spans, bars = report.timeline()
        title = f"site: {len(spans)} conveyors, {len(bars)} incidents"
        _exports().write_site_plot(arguments.plot, spans, bars, title)
    return 1 if report.failed else 0


def _exports() -> ModuleType:
    """The exporters, imported when a file is asked for: matplotlib and rerun take a second
    and 75 MB to import, which a report alone does not need.
    """
    from pipe_conveyor_monitor.review import exports  # noqa: PLC0415

    return exports


def _run(arguments: argparse.Namespace) -> int:
    overrides = dict(_setting(text) for text in arguments.set)
    gauges = overrides.pop("gauges", None)
    detection_settings({}, overrides)  # a bad --set is refused before any work
    recordings = Recordings(arguments.files)
    origin, _ = recordings.span_ns()
    start = time_argument(arguments.start, origin)
    end = time_argument(arguments.end, origin)
    report = review(recordings, start_ns=start, end_ns=end, progress=_progress())
    if sys.stderr.isatty():
        print(file=sys.stderr)
    for line in report.text_lines():
        print(line)
    said = dict(recordings.unreadable)
    try:
        _outputs(arguments, recordings, report, (start, end), (overrides, gauges))
    finally:
        for topic, (count, first) in sorted(recordings.unreadable.items()):
            if said.get(topic, (0, ""))[0] != count:
                print(f"UNREADABLE: {count} messages on {topic} skipped; the first: {first}")
    return 0


def _outputs(
    arguments: argparse.Namespace,
    recordings: Recordings,
    report: Review,
    window: tuple[int | None, int | None],
    asked: tuple[dict[str, str], str | None],
) -> None:
    """The files and the redetection asked for beside the report (``asked``: the ``--set``
    detection settings and gauges).
    """
    start, end = window
    suite = SuiteTopics(report.namespace)
    supervisor = report.settings.get(f"parameters {report.namespace}/supervisor", {})

    if arguments.json:
        arguments.json.write_text(json.dumps(report.as_json(), indent=2), encoding="utf-8")
    if arguments.csv:
        rows = _exports().write_csv(
            arguments.csv, samples(recordings, suite, start_ns=start, end_ns=end)
        )
        print(f"wrote {rows} rows to {arguments.csv}")
    if arguments.rrd:
        limit = _float(supervisor.get("absolute_limit"), None) or 150.0
        failure = _exports().write_rrd(
            arguments.rrd, samples(recordings, suite, start_ns=start, end_ns=end), limit
        )
        if failure:
            raise ToolInputError(f"{arguments.rrd}: {failure}")
        print(f"wrote {arguments.rrd}")
    if arguments.plot:
        _exports().write_plot(
            arguments.plot,
            samples(recordings, suite, start_ns=start, end_ns=end),
            start_s=report.first_ns / NS_PER_S,
            end_s=report.last_ns / NS_PER_S,
            incidents=report.incidents,
            absolute_limit=_float(supervisor.get("absolute_limit"), None),
            fill_ratio_limit=_float(supervisor.get("fill_ratio_limit"), None),
            title=f"{report.namespace or '/'}: recording from {report.as_json()['start']}",
            rotation_limit=_float(supervisor.get("belt_rotation_limit"), None),
        )
        print(f"wrote {arguments.plot}")
    if arguments.redetect:
        overrides, gauges_set = asked
        if not supervisor and gauges_set is None:
            raise ToolInputError(
                f"{', '.join(str(f) for f in arguments.files)}: no settings of "
                f"{report.namespace}/supervisor recorded; --redetect runs on the defaults only "
                "when told the gauges: --set gauges=gauge_0,gauge_1 (and any other setting)"
            )
        settings = detection_settings(supervisor, overrides)
        gauges = (
            tuple(g.strip() for g in gauges_set.split(",") if g.strip())
            if gauges_set is not None
            else _gauges(supervisor.get("gauges"))
        )
        found = redetect(
            samples(recordings, suite, start_ns=start, end_ns=end),
            settings,
            gauges,
            supervisor=suite.topic("supervisor"),
            fixed=frozenset(overrides),
            station=recorded_station(supervisor, ", ".join(map(str, arguments.files))),
        )
        base = "the recorded settings" if supervisor else "the default settings"
        print(
            _comparison(
                report, found, base, overrides | ({"gauges": gauges_set} if gauges_set else {})
            )
        )


def _float(text: str | None, default: float | None) -> float | None:
    try:
        return float(text) if text is not None else default
    except ValueError:
        return default


def _setting(text: str) -> tuple[str, str]:
    name, equals, value = text.partition("=")
    if not equals or not name:
        raise ToolInputError(f"--set {text!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def _gauges(text: str | None) -> tuple[str, ...]:
    if not text:
        return ("gauge_0",)
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return ("gauge_0",)
    return tuple(str(g) for g in value) if isinstance(value, list | tuple) else ()


def _matches(recorded: RecordedIncident, found: Incident) -> bool:
    return (
        recorded.rule == found.rule.value
        and recorded.subject == found.subject
        and abs(recorded.start_s - found.start) <= MATCH_TOLERANCE_S
    )


def _comparison(report: Review, found: list[Incident], base: str, overrides: dict[str, str]) -> str:
    origin = report.first_ns / NS_PER_S
    changed = ", ".join(f"{k}={v}" for k, v in overrides.items())
    title = f"{base} and {changed}" if changed else base
    rows: list[tuple[float, str]] = []
    for incident in found:
        same = any(_matches(r, incident) for r in report.incidents)
        end = "open" if incident.end is None else f"{incident.end - origin:8.2f} s"
        mark = "as recorded" if same else "NEW"
        start = incident.start - origin
        rows.append((start, f"  {start:8.2f} s .. {end}  {mark:11}  {incident.describe()}"))
    for recorded in report.incidents:
        if not any(_matches(recorded, i) for i in found):
            start = recorded.start_s - origin
            rows.append((start, f"  {start:8.2f} s{'':16}{'GONE':11}  {recorded.description}"))
    heading = f"redetected with {title}: {len(found)} incidents ({len(report.incidents)} recorded)"
    return "\n".join([heading, *(line for _, line in sorted(rows))])


if __name__ == "__main__":
    sys.exit(main())
