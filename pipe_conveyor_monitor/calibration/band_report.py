"""What ``calibrate --stations`` learned, as typed records: per roller its coefficients on
the feed terms, its scatter and how many samples its interval covers (in the learning and on
held-out recordings), and the steady windows used; as JSON or as text.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pipe_conveyor_monitor.calibration.station_band import BandSamples, BandWindow, coverage
from pipe_conveyor_monitor.detection.roller_band import RollerBand

__all__ = ["BandReport", "RollerFit", "band_report"]


@dataclasses.dataclass(frozen=True)
class RollerFit:
    """A roller's band: coefficients by term (1 per unit of the term), the scatter of its
    relative force about them (a share, 1, and a force, N), its half-width in scatters, and
    the share of samples inside it.
    """

    gauge: str
    coefficients: dict[str, float]
    scatter: float
    scatter_force_n: float
    quantile: float
    inside_learning: float
    inside_held_out: float | None

    def text(self) -> str:
        terms = ", ".join(f"{term} {value:+.5f}" for term, value in self.coefficients.items())
        held_out = (
            "" if self.inside_held_out is None else f", {100 * self.inside_held_out:.1f} % held out"
        )
        return (
            f"  {self.gauge}: {terms}; scatter {self.scatter:.5f} and {self.scatter_force_n:.4f} N"
            f" / median, band +-{self.quantile:.2f} of it; inside "
            f"{100 * self.inside_learning:.1f} % of the learning{held_out}"
        )


@dataclasses.dataclass(frozen=True)
class BandReport:
    """Everything ``calibrate --stations`` reports."""

    station: str
    data: str
    held_out: str | None
    confidence: float
    terms: list[str]
    samples: int
    independent_samples: int
    held_out_samples: int | None
    fill_ratio_range: list[float]
    belt_speed_range: list[float] | None
    rollers: list[RollerFit]
    windows: list[BandWindow]
    output: str | None

    def json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def text(self) -> str:
        speeds = (
            "no belt speed heard"
            if self.belt_speed_range is None
            else "belt speed {:.3g} to {:.3g} m/s".format(*self.belt_speed_range)
        )
        held_out = (
            ""
            if self.held_out is None
            else f"; held out on {self.held_out} ({self.held_out_samples} samples)"
        )
        lines = [
            f"station {self.station}: band learned on {self.data} ({self.samples} samples in "
            f"{len(self.windows)} steady windows, worth {self.independent_samples} independent "
            f"ones){held_out}",
            f"  each roller's force over the ring's median on {', '.join(self.terms)}: a band "
            f"holding {100 * self.confidence:g} % of its normal readings, with 99 % confidence",
            "  fill ratio {:.3g} to {:.3g}, ".format(*self.fill_ratio_range) + speeds,
            *(roller.text() for roller in self.rollers),
            f"steady windows ({len(self.windows)}):",
        ]
        origin = min(w.start_s for w in self.windows)
        lines += [
            f"  {w.number:4d}  {w.start_s - origin:8.2f} s .. {w.end_s - origin:8.2f} s  fill "
            f"ratio {w.fill_ratio:.3f}"
            + ("" if w.belt_speed is None else f"  {w.belt_speed:.3g} m/s")
            + f"  {w.samples} patterns"
            for w in self.windows
        ]
        if self.output:
            lines.append(f"parameters written to {self.output}")
        return "\n".join(lines)


def band_report(
    band: RollerBand,
    learning: BandSamples,
    held_out: BandSamples | None,
    *,
    data: str,
    held_out_data: str | None,
    output: str | None,
) -> BandReport:
    """The report of ``band`` learned on ``learning`` (and held out on ``held_out``)."""
    inside = coverage(band, learning)
    outside = None if held_out is None else coverage(band, held_out)
    rollers = [
        RollerFit(
            gauge=found.gauge,
            coefficients=dict(zip(band.terms, band.coefficients[k], strict=True)),
            scatter=band.scatter[k],
            scatter_force_n=band.scatter_force[k],
            quantile=band.quantiles[k],
            inside_learning=found.share,
            inside_held_out=None if outside is None else outside[k].share,
        )
        for k, found in enumerate(inside)
    ]
    return BandReport(
        station=learning.geometry.name,
        data=data,
        held_out=held_out_data,
        confidence=band.confidence,
        terms=list(band.terms),
        samples=len(learning.feeds),
        independent_samples=band.independent_samples,
        held_out_samples=None if outside is None else outside[0].samples,
        fill_ratio_range=list(band.fill_ratio_range),
        belt_speed_range=None if band.belt_speed_range is None else list(band.belt_speed_range),
        rollers=rollers,
        windows=learning.windows,
        output=output,
    )
