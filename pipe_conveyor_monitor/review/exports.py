"""A recording's signals out to other tools: a CSV of the force streams for a spreadsheet,
an .rrd with the live supervisor's entity paths and blueprint, and a plot for a person; and
a site's incidents as a timeline, a row per conveyor.
"""

from __future__ import annotations

import csv
import datetime
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib as mpl

mpl.use("Agg")  # files only, no screen
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.ticker import FuncFormatter

from pipe_conveyor_monitor.core.units import NS_PER_S
from pipe_conveyor_monitor.review.incidents import RecordedIncident
from pipe_conveyor_monitor.review.streams import Sample, Signal
from pipe_conveyor_monitor.visualisation.rerun_sink import (
    ABSOLUTE_LIMIT,
    FEED,
    MEASURED_FORCE,
    PREDICTED_FORCE,
    STRAIN,
    RerunSettings,
    RerunSink,
    SinkMode,
    join_rrd_pieces,
)

if TYPE_CHECKING:
    from pipe_conveyor_monitor.review.site_review import TimelineIncident

__all__ = ["write_csv", "write_plot", "write_rrd", "write_site_plot"]

RRD_BLOCK = 100_000
"""Samples sent to rerun (and the encoded stream written) at a time: some 10 MB of lists."""
PLOT_BINS = 1500
"""Time bins of the plot; each keeps its smallest and largest force (bounded memory)."""
LEVEL_COLOURS = {1: "#f2c14e", 2: "#d1495b", 3: "#7d7d7d"}
DAY_S = 86400.0


def write_csv(path: Path, samples: Iterable[Sample]) -> int:
    """Rows ``time_s,utc,gauge,measured_force_n,predicted_force_n`` (the latest prediction
    at that time), one per measured force; returns the number of rows.
    """
    rows = 0
    predicted = math.nan
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["time_s", "utc", "gauge", "measured_force_n", "predicted_force_n"])
        for sample in samples:
            if sample.signal is Signal.PREDICTED:
                predicted = sample.value
            elif sample.signal is Signal.MEASURED:
                utc = datetime.datetime.fromtimestamp(sample.time_s, tz=datetime.UTC)
                writer.writerow(
                    [
                        f"{sample.time_s:.6f}",
                        utc.isoformat(timespec="milliseconds").replace("+00:00", "Z"),
                        sample.gauge,
                        f"{sample.value:.6g}",
                        "" if math.isnan(predicted) else f"{predicted:.6g}",
                    ]
                )
                rows += 1
    return rows


def write_rrd(path: Path, samples: Iterable[Sample], absolute_limit: float) -> str | None:
    """The signals as the live supervisor streams them to rerun, written to ``path``;
    None, or the sink's failure. They go to rerun in columns, an entity's values of
    ``RRD_BLOCK`` samples at a time, and the encoded stream is written beside ``path``
    after each block (a full disk is an OSError like any other write's), then made one
    stream at ``path`` (:func:`join_rrd_pieces`).

    Raises:
        OSError: ``path`` cannot be written.
    """
    sink = RerunSink(RerunSettings(mode=SinkMode.BYTES))
    block = _RrdBlock(absolute_limit)
    pieces = path.with_name(f".{path.name}.parts")
    try:
        with pieces.open("wb") as stream:
            for sample in samples:
                if block.add(sample) >= RRD_BLOCK:
                    block.send(sink)
                    stream.write(sink.take())
            block.send(sink)
            sink.close()
            stream.write(sink.take())
        if sink.failure is None:
            join_rrd_pieces(pieces, path)
    finally:
        pieces.unlink(missing_ok=True)
    return sink.failure


class _RrdBlock:
    """Samples gathered per entity as the supervisor logs them (the predicted force with
    the absolute limit beside it, an event as a warning), sent as rerun's columns.
    """

    def __init__(self, absolute_limit: float) -> None:
        self._limit = absolute_limit
        self._scalars: dict[str, tuple[list[int], list[float]]] = {}
        self._warnings: tuple[list[int], list[str]] = ([], [])
        self._count = 0

    def _clear(self) -> None:
        self._scalars, self._warnings, self._count = {}, ([], []), 0

    def add(self, sample: Sample) -> int:
        """Take ``sample`` if rerun shows its signal; the samples taken since the last send."""
        stamp = round(sample.time_s * NS_PER_S)
        match sample.signal:
            case Signal.MEASURED:
                self._scalar(MEASURED_FORCE.format(sample.gauge), stamp, sample.value)
            case Signal.PREDICTED:
                self._scalar(PREDICTED_FORCE, stamp, sample.value)
                self._scalar(ABSOLUTE_LIMIT, stamp, self._limit)
            case Signal.STRAIN:
                self._scalar(STRAIN.format(sample.gauge), stamp, sample.value)
            case Signal.FILL_RATIO | Signal.PARTICLE_SIZE | Signal.MASS_FLOW:
                self._scalar(FEED.format(sample.signal.value), stamp, sample.value)
            case Signal.EVENT:
                self._warnings[0].append(stamp)
                self._warnings[1].append(sample.text)
            case _:
                return self._count
        self._count += 1
        return self._count

    def _scalar(self, entity: str, stamp_ns: int, value: float) -> None:
        stamps, values = self._scalars.setdefault(entity, ([], []))
        stamps.append(stamp_ns)
        values.append(value)

    def send(self, sink: RerunSink) -> None:
        """Everything taken, to ``sink``, and start afresh."""
        for entity, (stamps, values) in self._scalars.items():
            sink.send_scalars(entity, np.array(stamps, dtype=np.int64), np.array(values))
        stamps, texts = self._warnings
        if stamps:
            sink.send_warnings(np.array(stamps, dtype=np.int64), texts, ["WARN"] * len(texts))
        self._clear()


def _plot_stations(
    axis: Axes, stations: dict[str, _Envelope], rotation_limit: float | None
) -> None:
    """Each station's overlap offset (degrees) against the rotation limit, both ways."""
    for station, envelope in sorted(stations.items()):
        axis.plot(*envelope.line(), linewidth=1.0, label=f"overlap, {station}")
    if rotation_limit is not None:
        for sign in (1.0, -1.0):
            axis.axhline(
                sign * math.degrees(rotation_limit),
                color="#f2c14e",
                linestyle="--",
                label="rotation limit" if sign > 0 else None,
            )
    axis.set_ylabel("overlap from its\nset place (degrees)")
    axis.legend(loc="upper left", fontsize=8)
    axis.grid(alpha=0.3)


class _Envelope:
    """The smallest and largest value in each of PLOT_BINS time bins."""

    def __init__(self, start_s: float, end_s: float) -> None:
        self.start = start_s
        self.width = max(end_s - start_s, 1e-9) / PLOT_BINS
        self.low = np.full(PLOT_BINS, np.nan)
        self.high = np.full(PLOT_BINS, np.nan)

    def add(self, time_s: float, value: float) -> None:
        k = min(PLOT_BINS - 1, max(0, int((time_s - self.start) / self.width)))
        self.low[k] = np.fmin(self.low[k], value)
        self.high[k] = np.fmax(self.high[k], value)

    def line(self) -> tuple[np.ndarray, np.ndarray]:
        """Times (s from the start) and values, low then high within each bin."""
        kept = ~np.isnan(self.low)
        t = (np.flatnonzero(kept) + 0.5) * self.width
        times = np.repeat(t, 2)
        values = np.column_stack([self.low[kept], self.high[kept]]).ravel()
        return times, values


def write_plot(
    path: Path,
    samples: Iterable[Sample],
    *,
    start_s: float,
    end_s: float,
    incidents: Sequence[RecordedIncident],
    absolute_limit: float | None,
    fill_ratio_limit: float | None,
    title: str,
    rotation_limit: float | None = None,
) -> None:
    """Measured force per gauge against the prediction and the limit, the fill ratio, a
    station's overlap offset (degrees, against ``rotation_limit`` in rad) when the recording
    has one, incidents shaded by level; time in s from the start.
    """
    gauges: dict[str, _Envelope] = {}
    stations: dict[str, _Envelope] = {}
    predicted, fill = _Envelope(start_s, end_s), _Envelope(start_s, end_s)
    for sample in samples:
        if sample.signal is Signal.OVERLAP_OFFSET:
            stations.setdefault(sample.gauge, _Envelope(start_s, end_s)).add(
                sample.time_s, math.degrees(sample.value)
            )
        if sample.signal is Signal.MEASURED:
            gauges.setdefault(sample.gauge, _Envelope(start_s, end_s)).add(
                sample.time_s, sample.value
            )
        elif sample.signal is Signal.PREDICTED:
            predicted.add(sample.time_s, sample.value)
        elif sample.signal is Signal.FILL_RATIO:
            fill.add(sample.time_s, sample.value)
    rows = 3 if stations else 2
    figure, axes = plt.subplots(
        rows,
        1,
        figsize=(11, 6.5 + 2.0 * (rows - 2)),
        sharex=True,
        gridspec_kw={"height_ratios": [3, 1, 1.5][:rows]},
    )
    forces, feed = axes[0], axes[1]
    for gauge, envelope in sorted(gauges.items()):
        forces.plot(*envelope.line(), linewidth=0.8, label=f"measured, {gauge}")
    forces.plot(*predicted.line(), color="black", linewidth=1.4, label="predicted")
    if absolute_limit is not None:
        forces.axhline(absolute_limit, color="#d1495b", linestyle="--", label="absolute limit")
    feed.plot(*fill.line(), color="#00798c", linewidth=1.0, label="fill ratio")
    if fill_ratio_limit is not None:
        feed.axhline(fill_ratio_limit, color="#f2c14e", linestyle="--", label="fill ratio limit")
    if stations:
        _plot_stations(axes[2], stations, rotation_limit)
    for incident in incidents:
        end = incident.end_s if incident.end_s is not None else end_s
        colour = LEVEL_COLOURS.get(incident.level, "#7d7d7d")
        for axis in axes:
            axis.axvspan(incident.start_s - start_s, end - start_s, color=colour, alpha=0.25)
    forces.set_ylabel("lateral force (N)")
    forces.set_title(title)
    forces.legend(loc="upper left", fontsize=8)
    forces.grid(alpha=0.3)
    feed.set_ylabel("fill ratio (1)")
    axes[-1].set_xlabel(
        "time from the start of the recording (s); shaded: incidents (yellow WARN, red ERROR)"
    )
    feed.legend(loc="upper left", fontsize=8)
    feed.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _utc(seconds: float) -> datetime.datetime:
    return datetime.datetime.fromtimestamp(seconds, datetime.UTC)


def write_site_plot(
    path: Path,
    spans: Mapping[str, tuple[float, float]],
    incidents: Sequence[TimelineIncident],
    title: str,
) -> int:
    """A row per conveyor of ``spans`` (its recording's first and last time, s since the
    epoch) in grey, its incidents over it coloured by level (open ones hatched, to the end
    of its recording); UTC on the time axis. Returns the bars of incidents drawn.
    """
    names = sorted(spans)
    figure, axis = plt.subplots(figsize=(11, 1.2 + 0.6 * len(names)))

    def days(seconds: float) -> float:
        return seconds / DAY_S  # matplotlib's dates: days since its epoch, 1970-01-01 UTC

    drawn = 0
    for row, name in enumerate(names):
        first, last = spans[name]
        axis.broken_barh(
            [(days(first), days(last) - days(first))], (row - 0.4, 0.8), color="#e6e6e6"
        )
        for incident in (i for i in incidents if i.conveyor == name):
            end = last if incident.end_s is None else incident.end_s
            width = max(days(end) - days(incident.start_s), 1e-9)
            axis.broken_barh(
                [(days(incident.start_s), width)],
                (row - 0.3, 0.6),
                facecolor=LEVEL_COLOURS.get(incident.level, "#7d7d7d"),
                edgecolor="#3b3b3b" if incident.end_s is None else "none",
                linewidth=0.0,
                hatch="//" if incident.end_s is None else None,
            )
            drawn += 1
    axis.set_yticks(range(len(names)), names)
    axis.set_ylim(-0.6, len(names) - 0.4)
    axis.xaxis_date(tz=datetime.UTC)
    axis.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{_utc(x * DAY_S):%Y-%m-%d %H:%M}"))
    axis.set_xlabel(
        "UTC; grey: recorded; incidents yellow WARN, red ERROR, grey STALE (hatched: open)"
    )
    axis.set_title(title)
    axis.grid(axis="x", alpha=0.3)
    figure.autofmt_xdate()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return drawn
