"""A station's learned normal band: each roller's force relative to the ring's median as a
linear function of the feed, with the band its normal readings stay in. Pure.

A roller's relative force is r_k = (F_k - B_k) / m, m = median_j (F_j - B_j) (1): its force
over its baseline against the ring's, so that one roller changing moves only its own (the
median of six hardly moves). On a sound station it depends on the feed alone, in the spirit
of Molnar et al. (Measurement 94, 2016), as

    r_k = x . beta_k + e_k,   x = (1, fill ratio, belt speed),   Var e_k = a_k^2 + (b_k / m)^2

with only the terms that varied in the learning data. The scatter has two parts: a share of
the ring's force a_k (1: the material's own unsteadiness, the idler ripple a window does not
average out) and a constant force b_k (N: the bridges' noise, a larger share of a light
load). Least squares gives beta_k = (X^T X)^-1 X^T r_k, and a_k^2, b_k^2 from regressing the
squared residuals on (1, 1 / m^2). The samples are the station's
patterns at its period, whose windows overlap: the autocorrelations rho_l of the
standardised residuals z_k = e_k / sqrt(a_k^2 + (b_k / m)^2), summed over the lags l while
they stay above 0, make them worth n' = n / (1 + 2 sum_l rho_l) independent ones. The band
at x0 and m is

    x0 . beta_k +- q_k sqrt(a_k^2 + (b_k / m)^2) sqrt(1 + (n / n') x0^T (X^T X)^-1 x0)

with q_k the share P' of the learning's |z_k| below it, P' = P + 2.33 sqrt(P (1 - P) / n')
for the band to hold the share P (``confidence``) of a roller's normal readings with 99 %
confidence (Wilks' tolerance limits, in their normal approximation). An empirical q_k,
not a normal quantile: the median the forces are taken over is the mean of the middle two,
so a roller's relative force is narrower while it is one of them and wider while not, a
mixture with heavier tails than a normal distribution's. The band holds only over the
feed it was learned on (:meth:`RollerBand.outside`).
"""

from __future__ import annotations

import collections
import dataclasses
import math
import statistics
from collections.abc import Sequence

import numpy as np

from pipe_conveyor_monitor.core.settings import setting

__all__ = [
    "BAND_TERMS",
    "BandError",
    "BandReading",
    "BandSettings",
    "DepartureOnset",
    "FeedPoint",
    "RollerBand",
    "RollerInterval",
    "departed_roller",
    "fit_band",
    "relative_forces",
]

BAND_TERMS = ("constant", "fill_ratio", "belt_speed")
TOLERANCE_Z = 2.3263
"""The standard normal's 99 % quantile: the band holds its share of readings with 99 %
confidence."""
MAX_LAG = 50
"""The most lags of the residuals' autocorrelation summed (25 s at a 0.5 s period)."""
RANGE_MARGIN = 0.05
"""Share of a learned feed range's bounds by which the live feed may lie beyond them."""
VARIED = 1e-3
"""Relative spread (over the mean) below which a feed term did not vary in the learning."""


class BandError(ValueError):
    """A band that cannot be fitted or read (the reason)."""


@dataclasses.dataclass(frozen=True)
class FeedPoint:
    """The feed a relative force was read at: fill ratio (1) and belt speed (m/s; None:
    not heard).
    """

    fill_ratio: float
    belt_speed: float | None = None


@dataclasses.dataclass(frozen=True)
class RollerInterval:
    """A roller's expected relative force (1) and its prediction interval's half-width."""

    centre: float
    half_width: float

    def departure(self, relative: float) -> float:
        """How far ``relative`` lies from the centre in half-widths (1: on the band's edge)."""
        return abs(relative - self.centre) / self.half_width


@dataclasses.dataclass(frozen=True, kw_only=True)
class BandSettings:
    """A station's learned band as parameters (``calibrate --mcap --stations`` writes them)."""

    terms: tuple[str, ...] = setting(
        (),
        "the feed terms the band depends on (empty: no band learned, roller_out_of_band off)",
        choices=BAND_TERMS,
        min_items=0,
        distinct=True,
        read_only=True,
    )
    coefficients: tuple[float, ...] = setting(
        (),
        "each roller's coefficients of its relative force, one per term, roller by roller",
        "1",
        -1.0e6,
        1.0e6,
        min_items=0,
        read_only=True,
    )
    scatter: tuple[float, ...] = setting(
        (),
        "each roller's scatter about the fit as a share of the ring's force (a_k)",
        "1",
        0.0,
        1.0e6,
        min_items=0,
        read_only=True,
    )
    scatter_force: tuple[float, ...] = setting(
        (),
        "each roller's scatter about the fit as a constant force (b_k)",
        "N",
        0.0,
        1.0e6,
        min_items=0,
        read_only=True,
    )
    design: tuple[float, ...] = setting(
        (),
        "the inverse of the learning data's X^T X times n / n', row by row (terms x terms)",
        "1",
        -1.0e12,
        1.0e12,
        min_items=0,
        read_only=True,
    )
    quantiles: tuple[float, ...] = setting(
        (),
        "each roller's band half-width in its scatters (q_k)",
        "1",
        0.0,
        1.0e6,
        min_items=0,
        read_only=True,
    )
    independent_samples: int = setting(
        0,
        "the learning's samples worth of independent ones (n')",
        "1",
        0,
        10**9,
        read_only=True,
    )
    fill_ratio_range: tuple[float, ...] = setting(
        (),
        "the fill ratios learned on (low, high)",
        "1",
        0.0,
        5.0,
        min_items=0,
        read_only=True,
    )
    belt_speed_range: tuple[float, ...] = setting(
        (),
        "the belt speeds learned on (low, high; empty: not heard)",
        "m/s",
        0.0,
        20.0,
        min_items=0,
        read_only=True,
    )
    confidence: float = setting(
        0.95,
        "the share of a roller's normal readings its band holds",
        "1",
        0.5,
        0.999999,
        read_only=True,
    )


@dataclasses.dataclass(frozen=True)
class RollerBand:
    """Each roller's fit: the terms, its coefficients and scatter (a share, 1, and a
    force, N), the shared inverse design matrix (scaled by n / n'), each roller's q_k, the
    independent samples n', the feed ranges learned on and the share of readings the band
    holds.
    """

    terms: tuple[str, ...]
    coefficients: tuple[tuple[float, ...], ...]
    scatter: tuple[float, ...]
    scatter_force: tuple[float, ...]
    design: tuple[tuple[float, ...], ...]
    quantiles: tuple[float, ...]
    independent_samples: int
    fill_ratio_range: tuple[float, float]
    belt_speed_range: tuple[float, float] | None
    confidence: float = 0.95

    def __post_init__(self) -> None:
        p = len(self.terms)
        if p == 0 or self.terms[0] != "constant" or not set(self.terms) <= set(BAND_TERMS):
            raise BandError(f"terms {list(self.terms)}: constant first, then of {BAND_TERMS}")
        rollers = len(self.coefficients)
        if any(len(c) != p for c in self.coefficients) or not (
            len(self.scatter) == len(self.scatter_force) == len(self.quantiles) == rollers
        ):
            raise BandError(f"{p} coefficients, two scatters and a quantile per roller")
        if len(self.design) != p or any(len(row) != p for row in self.design):
            raise BandError(f"design: {p} x {p} numbers")
        scatters = zip(self.scatter, self.scatter_force, strict=True)
        if not all(a >= 0.0 and b >= 0.0 and a + b > 0.0 for a, b in scatters):
            raise BandError("a band needs a scatter above 0 per roller")
        if not all(q > 0.0 for q in self.quantiles):
            raise BandError("a band needs a quantile above 0 per roller")
        if "belt_speed" in self.terms and self.belt_speed_range is None:
            raise BandError("a band on the belt speed needs the speeds it was learned on")

    @property
    def rollers(self) -> int:
        return len(self.coefficients)

    def outside(self, feed: FeedPoint) -> str:
        """Why the band does not hold at ``feed`` (empty: it does)."""
        low, high = self.fill_ratio_range
        if not _within(feed.fill_ratio, low, high):
            return f"fill ratio {feed.fill_ratio:.3g} outside the {low:.3g} to {high:.3g} learned"
        if feed.belt_speed is None:
            return "no belt speed heard" if "belt_speed" in self.terms else ""
        if self.belt_speed_range is None:
            return ""
        low, high = self.belt_speed_range
        if not _within(feed.belt_speed, low, high):
            return (
                f"belt speed {feed.belt_speed:.3g} m/s outside the {low:.3g} to {high:.3g} learned"
            )
        return ""

    def intervals(self, feed: FeedPoint, median_force: float) -> list[RollerInterval]:
        """Each roller's band at ``feed`` with the ring's median at ``median_force`` (N,
        above 0; see the module's equation).
        """
        x = np.array(self._regressors(feed))
        spread = math.sqrt(1.0 + float(x @ np.array(self.design) @ x))
        return [
            RollerInterval(float(x @ np.array(beta)), q * math.hypot(a, b / median_force) * spread)
            for beta, a, b, q in zip(
                self.coefficients, self.scatter, self.scatter_force, self.quantiles, strict=True
            )
        ]

    def _regressors(self, feed: FeedPoint) -> list[float]:
        values = {"constant": 1.0, "fill_ratio": feed.fill_ratio, "belt_speed": feed.belt_speed}
        return [float(values[term] or 0.0) for term in self.terms]

    def settings(self) -> BandSettings:
        """As the supervisor's ``station.band.*`` parameters."""
        return BandSettings(
            terms=self.terms,
            coefficients=tuple(c for row in self.coefficients for c in row),
            scatter=self.scatter,
            scatter_force=self.scatter_force,
            design=tuple(v for row in self.design for v in row),
            quantiles=self.quantiles,
            independent_samples=self.independent_samples,
            fill_ratio_range=self.fill_ratio_range,
            belt_speed_range=self.belt_speed_range or (),
            confidence=self.confidence,
        )

    @classmethod
    def from_settings(cls, settings: BandSettings, rollers: int) -> RollerBand | None:
        """The band the parameters hold for ``rollers`` rollers (None: no band learned).

        Raises:
            BandError: the parameters are no band for that station (the reason).
        """
        p = len(settings.terms)
        if p == 0:
            return None
        if len(settings.coefficients) != p * rollers or len(settings.design) != p * p:
            raise BandError(
                f"{len(settings.coefficients)} coefficients and {len(settings.design)} design "
                f"numbers for {rollers} rollers on {p} terms ({p * rollers} and {p * p})"
            )
        if len(settings.fill_ratio_range) != 2 or len(settings.belt_speed_range) not in (0, 2):
            raise BandError("a range is two numbers, low and high")
        speeds = settings.belt_speed_range
        return cls(
            terms=settings.terms,
            coefficients=_rows(settings.coefficients, p),
            scatter=settings.scatter,
            scatter_force=settings.scatter_force,
            design=_rows(settings.design, p),
            quantiles=settings.quantiles,
            independent_samples=settings.independent_samples,
            fill_ratio_range=(settings.fill_ratio_range[0], settings.fill_ratio_range[1]),
            belt_speed_range=(speeds[0], speeds[1]) if speeds else None,
            confidence=settings.confidence,
        )


def _within(value: float, low: float, high: float) -> bool:
    return low * (1.0 - RANGE_MARGIN) <= value <= high * (1.0 + RANGE_MARGIN)


def _rows(values: Sequence[float], width: int) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(values[i : i + width]) for i in range(0, len(values), width))


def relative_forces(forces: Sequence[float]) -> list[float] | None:
    """Each roller's force over the ring's median (1, equation 1 on forces over their
    baselines); None when the median is not above 0 N.
    """
    median = statistics.median(forces)
    if not median > 0.0:
        return None
    return [f / median for f in forces]


def fit_band(
    relative: np.ndarray,
    feeds: Sequence[FeedPoint],
    median_forces: Sequence[float],
    confidence: float = 0.95,
) -> RollerBand:
    """The band of ``relative`` forces (samples x rollers, in time order) read at
    ``feeds`` with the ring's median at ``median_forces`` (N), one of each per sample, on
    the feed terms that varied among them (see the module's equations).

    Raises:
        BandError: too few samples for the terms, or not one feed and median per sample.
    """
    n = len(feeds)
    if relative.ndim != 2 or relative.shape[0] != n or len(median_forces) != n:
        raise BandError("one feed and one median force per sample of the relative forces")
    fill = np.array([f.fill_ratio for f in feeds])
    speeds = [f.belt_speed for f in feeds]
    columns = {"constant": np.ones(n), "fill_ratio": fill}
    heard = bool(speeds) and all(s is not None for s in speeds)
    speed = np.array([s or 0.0 for s in speeds])
    if heard:
        columns["belt_speed"] = speed
    terms = ["constant"] + [
        name for name in ("fill_ratio", "belt_speed") if name in columns and _varied(columns[name])
    ]
    x = np.column_stack([columns[name] for name in terms])
    p = x.shape[1]
    if n <= p + MIN_DOF:
        raise BandError(f"{n} samples for {p} terms: a band needs more")
    design = np.linalg.inv(x.T @ x)
    beta = design @ x.T @ relative
    residual = relative - x @ beta
    inverse_square = 1.0 / np.square(np.asarray(median_forces, dtype=np.float64))
    a2, b2 = _variance_parts(residual, inverse_square)
    standardised = residual / np.sqrt(a2 + np.outer(inverse_square, b2))
    independent = max(p + MIN_DOF, _independent(standardised))
    share = confidence + TOLERANCE_Z * math.sqrt(confidence * (1.0 - confidence) / independent)
    quantiles = np.quantile(np.abs(standardised), min(share, 1.0), axis=0, method="higher")
    return RollerBand(
        terms=tuple(terms),
        coefficients=tuple(tuple(float(v) for v in beta[:, k]) for k in range(relative.shape[1])),
        scatter=tuple(float(v) for v in np.sqrt(a2)),
        scatter_force=tuple(float(v) for v in np.sqrt(b2)),
        design=tuple(tuple(float(v) * n / independent for v in row) for row in design),
        quantiles=tuple(float(q) for q in quantiles),
        independent_samples=int(independent),
        fill_ratio_range=(float(fill.min()), float(fill.max())),
        belt_speed_range=(float(speed.min()), float(speed.max())) if heard else None,
        confidence=confidence,
    )


MIN_DOF = 2


def _independent(standardised: np.ndarray) -> float:
    """The independent samples n' the residuals are worth (module docstring; in time
    order, samples x rollers).
    """
    n = len(standardised)
    variance = float(np.mean(standardised**2))
    correlated = 0.0
    for lag in range(1, min(MAX_LAG, n // 4) + 1):
        rho = float(np.mean(standardised[lag:] * standardised[:-lag])) / variance
        if rho <= 0.0:
            break
        correlated += rho
    return n / (1.0 + 2.0 * correlated)


def _variance_parts(
    residual: np.ndarray, inverse_square: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each roller's a^2 (1) and b^2 (N^2): least squares of its squared residuals on
    (1, 1 / m^2), neither below 0 (a part the data do not show is 0; the whole, the plain
    variance).
    """
    squared = residual**2
    z = np.column_stack([np.ones(len(inverse_square)), inverse_square])
    parts, *_ = np.linalg.lstsq(z, squared, rcond=None)
    a2, b2 = parts
    plain = squared.mean(axis=0)
    only_share = b2 < 0.0
    only_force = a2 < 0.0
    a2 = np.where(only_share, plain, np.where(only_force, 0.0, a2))
    b2 = np.where(only_share, 0.0, np.where(only_force, plain / inverse_square.mean(), b2))
    return a2, b2


def _varied(values: np.ndarray) -> bool:
    mean = float(np.mean(np.abs(values)))
    return mean > 0.0 and float(np.ptp(values)) > VARIED * mean


@dataclasses.dataclass(frozen=True)
class BandReading:
    """The rollers against their band at one moment: each one's relative force (1), its
    interval there, and the ring's median force (N), which turns either into newtons.
    """

    relative: tuple[float, ...]
    intervals: tuple[RollerInterval, ...]
    median_force: float

    def excess(self, roller: int) -> float:
        """The roller's force beyond its band's centre (N)."""
        return (self.relative[roller] - self.intervals[roller].centre) * self.median_force

    def edge(self, roller: int) -> float:
        """The band's half-width there (N)."""
        return self.intervals[roller].half_width * self.median_force

    def departure(self, roller: int) -> float:
        """How far the roller lies from its band's centre, in half-widths (1)."""
        return self.intervals[roller].departure(self.relative[roller])

    @classmethod
    def of(cls, band: RollerBand, feed: FeedPoint, forces: Sequence[float]) -> BandReading | None:
        """The rollers' ``forces`` (N, over their baselines) against ``band`` at ``feed``;
        None when the ring's median is not above 0 N.
        """
        relative = relative_forces(forces)
        if relative is None:
            return None
        median = statistics.median(forces)
        return cls(tuple(relative), tuple(band.intervals(feed, median)), median)


ALONE = 0.5
"""A neighbour out of its band the other way at least this share as far (in half-widths)
makes two rollers that moved together: the overlap moving, not a roller."""


def departed_roller(reading: BandReading) -> tuple[int, int | None] | None:
    """The roller out of its band on its own (index; of several, one pressing more before
    one pressing less, then the furthest out), with the opposite roller when that one is
    out the other way (a misset roller presses the belt off it: the pair's evidence).
    None when no roller is out, or when each one out has a neighbour out the other way about
    as far: the overlap moving between them, which is the belt's rules' to judge.
    """
    n = len(reading.relative)
    departures = [reading.departure(k) for k in range(n)]
    excess = [reading.excess(k) for k in range(n)]
    out = {k for k in range(n) if departures[k] > 1.0}

    def against(k: int, j: int) -> bool:
        return j in out and excess[j] * excess[k] < 0.0

    def with_neighbour(k: int) -> bool:
        return any(
            against(k, j) and departures[j] >= ALONE * departures[k]
            for j in ((k - 1) % n, (k + 1) % n)
        )

    alone = [k for k in out if not with_neighbour(k)]
    if not alone:
        return None
    roller = max(alone, key=lambda k: (excess[k] > 0.0, departures[k]))
    opposite = (roller + n // 2) % n if n % 2 == 0 else None
    return roller, opposite if opposite is not None and against(roller, opposite) else None


SUDDEN = 0.5
"""Share of a departure that, arrived within the last span, makes it sudden (the load's)."""


class DepartureOnset:
    """How each roller's departure from its band arrived: a belt or roller fault moves a
    roller's force within seconds (a step with the load); a strain gauge's zero drifts a
    few mN a second whatever the load. Over the last two ``span`` s (s) of each roller's
    excess (N, :meth:`BandReading.excess`), a departure of which at least ``SUDDEN`` arrived
    within the last span is sudden; less is slow, a drift.
    """

    def __init__(self, span: float) -> None:
        self.span = span
        self._excess: dict[str, collections.deque[tuple[float, float]]] = {}

    def take(self, gauge: str, excess: float, now: float) -> None:
        """The roller's excess (N) at ``now`` (s)."""
        history = self._excess.setdefault(gauge, collections.deque())
        if history and now < history[-1][0]:
            history.clear()
        history.append((now, excess))
        while history[0][0] < now - 2.0 * self.span:
            history.popleft()

    def sudden(self, gauge: str, now: float) -> tuple[bool, str]:
        """Whether the roller's departure at ``now`` is sudden, and the evidence in words.
        Without two spans of history it is taken for sudden: too soon to call it a drift.
        """
        history = self._excess.get(gauge, collections.deque())
        recent = [e for t, e in history if t > now - self.span]
        before = [e for t, e in history if t <= now - self.span]
        if not recent or not before or history[0][0] > now - 1.9 * self.span:
            return True, (
                f"out of its band within {2.0 * self.span:g} s of the band holding: too "
                "soon to tell a drift"
            )
        now_excess, then = statistics.fmean(recent), statistics.fmean(before)
        arrived = now_excess - then
        if abs(arrived) >= SUDDEN * abs(now_excess):
            return True, (
                f"{now_excess:+.2f} N off its band, {arrived:+.2f} N of it within "
                f"{self.span:g} s: a change with the load, not a gauge's drift"
            )
        return False, (
            f"{now_excess:+.2f} N off its band under load, only {arrived:+.2f} N of it in "
            f"the last {self.span:g} s: slow, as a gauge's zero drifts, not the belt"
        )
