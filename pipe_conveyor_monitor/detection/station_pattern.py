"""The force pattern of an idler station's rollers around the pipe, read as one. Pure.

In the vertical section the material's lateral pressure is axisymmetric (Janssen), so the
rollers' forces differ only by each roller's own belt-forming force (its baseline, seen at
tare with the belt running empty) and by the overlap, whose double belt is stiffer and
presses harder on the roller it sits on. Roller k sits at angle theta_k (rad, about the pipe
axis, counter-clockwise seen along the belt's travel) and carries F_k (N).

- mean force: F_mean = (1/n) sum F_k
- net radial force: N = sum F_k (cos theta_k, sin theta_k) (N); zero for equal forces on
  evenly spaced rollers, an eccentric load or a misset roller shows in it
- harmonic m: c_m = (2/n) sum F_k exp(-i m theta_k) (N); the second's amplitude |c_2| is the
  ovalisation, resolved only by 5 rollers or more (with fewer it aliases onto the first)
- overlap angle: with the baselines taken off, each roller's excess over the ring's median,
  d_k = (F_k - B_k) - median_j (F_j - B_j) (the median is the material's share while the
  overlap presses on one or two rollers). The overlap's force spans two neighbouring
  rollers at most, so it is sought on the neighbours (k, k + 1) with the largest
  max(d_k, 0) + max(d_k+1, 0), at their circular centroid
  phi = atan2(sum w_j sin theta_j, sum w_j cos theta_j) with w_j = sqrt(max(d_j, 0)) over
  the two: a roller's angle when the overlap sits on it alone, between two when it sits
  between them, and None when no roller stands out. The square root suits an overlap whose
  force two rollers share as cos^2 of their distance from it: the estimate is then within 2
  degrees of the true angle on a hexagonal station, and exact on a roller and midway. A
  roller that stands out elsewhere on the ring (a misset roller, a drifting gauge) moves it
  only once it stands out more than the overlap does.
"""

from __future__ import annotations

import cmath
import dataclasses
import math
import statistics
from collections.abc import Sequence

__all__ = [
    "StationGeometry",
    "StationGeometryError",
    "StationPattern",
    "angle_difference",
    "station_pattern",
]

TWO_PI = 2.0 * math.pi
MIN_ROLLERS = 3
SECOND_HARMONIC_ROLLERS = 5
"""Rollers needed to resolve the second harmonic (more than twice its order)."""
STANDS_OUT = 1e-6
"""A roller's weight (sqrt N) below which it does not stand out."""


class StationGeometryError(ValueError):
    """A station that cannot be read as a ring (the reason, naming the station)."""


def angle_difference(a: float, b: float) -> float:
    """``a - b`` wrapped into (-pi, pi] (rad)."""
    difference = math.remainder(a - b, TWO_PI)
    return math.pi if difference == -math.pi else difference


@dataclasses.dataclass(frozen=True)
class StationGeometry:
    """A station: its name, its rollers' gauges in order around the ring, each roller's
    angle (rad), and the overlap's angle when the belt runs right (rad).
    """

    name: str
    gauges: tuple[str, ...]
    angles: tuple[float, ...]
    overlap_angle: float

    def __post_init__(self) -> None:
        where = f"station {self.name!r}"
        if len(self.gauges) < MIN_ROLLERS:
            raise StationGeometryError(f"{where}: at least {MIN_ROLLERS} rollers make a ring")
        if len(set(self.gauges)) != len(self.gauges):
            raise StationGeometryError(f"{where}: a gauge is named twice")
        if len(self.angles) != len(self.gauges):
            raise StationGeometryError(
                f"{where}: {len(self.angles)} angles for {len(self.gauges)} rollers"
            )
        values = [*self.angles, self.overlap_angle]
        if not all(math.isfinite(a) and 0.0 <= a < TWO_PI for a in values):
            raise StationGeometryError(f"{where}: angles lie in [0, 2 pi) rad")
        steps = [(b - a) % TWO_PI for a, b in zip(self.angles, self.angles[1:], strict=False)]
        if not all(0.0 < step < math.pi for step in steps) or sum(steps) >= TWO_PI:
            raise StationGeometryError(
                f"{where}: the rollers go once around the ring, in order, counter-clockwise"
            )

    @classmethod
    def evenly_spaced(
        cls, name: str, gauges: Sequence[str], overlap_angle: float = 0.0
    ) -> StationGeometry:
        """Rollers 2 pi / n apart from angle 0 (a hexagonal station: 60 degrees)."""
        n = len(gauges)
        return cls(name, tuple(gauges), tuple(TWO_PI * k / n for k in range(n)), overlap_angle)

    @property
    def resolves_ovalisation(self) -> bool:
        """Whether the rollers resolve the second harmonic."""
        return len(self.gauges) >= SECOND_HARMONIC_ROLLERS


@dataclasses.dataclass(frozen=True)
class StationPattern:
    """The pattern at one moment (forces in N, angles in rad, see the module's equations)."""

    forces: tuple[float, ...]
    """The rollers' forces it was read from (N)."""
    mean_force: float
    net_force: tuple[float, float]
    """The net radial force's x and y components (N)."""
    ovalisation: float | None
    """|c_2| (N); None when the rollers do not resolve it."""
    overlap_angle: float | None
    """Where the overlap presses, in [0, 2 pi); None when no roller stands out."""
    deviations: tuple[float, ...]
    """Each roller's d_k: its excess over its baseline less the ring's median (N)."""

    @property
    def imbalance(self) -> float | None:
        """|N| over the mean force (1); None without a mean force above 0."""
        return self.net_magnitude / self.mean_force if self.mean_force > 0.0 else None

    def overlap_offset(self, geometry: StationGeometry) -> float | None:
        """The overlap's angle from its set place, in (-pi, pi] (rad); None: not seen."""
        if self.overlap_angle is None:
            return None
        return angle_difference(self.overlap_angle, geometry.overlap_angle)

    @property
    def strongest(self) -> int:
        """The roller pressing most above the ring's median (its index)."""
        return max(range(len(self.deviations)), key=self.deviations.__getitem__)

    @property
    def net_magnitude(self) -> float:
        """|N| (N)."""
        return math.hypot(*self.net_force)

    @property
    def net_angle(self) -> float | None:
        """The net force's direction in [0, 2 pi) (rad); None when it is zero."""
        if self.net_magnitude == 0.0:
            return None
        return math.atan2(self.net_force[1], self.net_force[0]) % TWO_PI


def _harmonic(forces: Sequence[float], angles: Sequence[float], order: int) -> complex:
    n = len(forces)
    return (
        2.0 / n * sum(f * cmath.exp(-1j * order * a) for f, a in zip(forces, angles, strict=True))
    )


def _overlap_angle(deviations: Sequence[float], angles: Sequence[float]) -> float | None:
    """The overlap's angle from the rollers' deviations (see the module's docstring)."""
    n = len(deviations)
    above = [max(d, 0.0) for d in deviations]
    first = max(range(n), key=lambda k: above[k] + above[(k + 1) % n])
    pair = (first, (first + 1) % n)
    weights = [math.sqrt(above[k]) for k in pair]
    if max(weights) <= STANDS_OUT:
        return None
    x = sum(w * math.cos(angles[k]) for w, k in zip(weights, pair, strict=True))
    y = sum(w * math.sin(angles[k]) for w, k in zip(weights, pair, strict=True))
    return math.atan2(y, x) % TWO_PI


def station_pattern(
    geometry: StationGeometry, forces: Sequence[float], baselines: Sequence[float]
) -> StationPattern:
    """The pattern of ``forces`` (N, one per roller in the geometry's order) over the
    rollers' ``baselines`` (N, their forming forces).

    Raises:
        ValueError: not one finite force and baseline per roller.
    """
    n = len(geometry.gauges)
    if len(forces) != n or len(baselines) != n:
        raise ValueError(f"station {geometry.name!r}: {n} forces and baselines, one per roller")
    if not all(math.isfinite(v) for v in (*forces, *baselines)):
        raise ValueError(f"station {geometry.name!r}: forces and baselines must be finite")
    angles = geometry.angles
    net_x = sum(f * math.cos(a) for f, a in zip(forces, angles, strict=True))
    net_y = sum(f * math.sin(a) for f, a in zip(forces, angles, strict=True))
    excess = [f - b for f, b in zip(forces, baselines, strict=True)]
    ring = statistics.median(excess)
    deviations = tuple(e - ring for e in excess)
    overlap = _overlap_angle(deviations, angles)
    return StationPattern(
        forces=tuple(forces),
        mean_force=sum(forces) / n,
        net_force=(net_x, net_y),
        ovalisation=abs(_harmonic(forces, angles, 2)) if geometry.resolves_ovalisation else None,
        overlap_angle=overlap,
        deviations=deviations,
    )
