"""The spheres of a case: their diameters, how many the column needs, and a loose start
arrangement inside the tube from which they settle under gravity.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.virtual_rig.config import RigCase, RigConfig
from pipe_conveyor_monitor.virtual_rig.errors import RigConfigError

__all__ = ["Bed", "case_diameters", "column_height", "draw_diameters", "loose_bed", "solid_volume"]

FloatArray = npt.NDArray[np.float64]
GAP = 1.05
"""Grid cells are this many times the largest sphere of their layer: none touch at start."""
MAX_PARTICLES = 2_000_000


@dataclasses.dataclass(frozen=True)
class Bed:
    """Diameters (m) and centres (m; the tube's axis is z, the floor z = 0) of the spheres,
    and the height (m) of the loose arrangement.
    """

    diameters: FloatArray
    positions: FloatArray
    height: float

    @property
    def count(self) -> int:
        """Number of spheres."""
        return len(self.diameters)


def solid_volume(config: RigConfig, case: RigCase) -> float:
    """Volume of solid (m^3) the case's column holds: packing x tube area x height, or fill
    ratio x tube area x section length (a column of a fixed count holds what its spheres
    hold).
    """
    column = case.column
    if column.height is not None:
        return column.packing_fraction * config.tube_area * column.height
    assert column.fill_ratio is not None
    assert column.section_length is not None
    return column.fill_ratio * config.tube_area * column.section_length


def case_diameters(config: RigConfig, case: RigCase, rng: np.random.Generator) -> FloatArray:
    """The case's sphere diameters (m): its fixed count, or as many as its column holds."""
    if case.column.spheres is not None:
        if case.column.spheres > MAX_PARTICLES:
            raise RigConfigError(f"column: more than {MAX_PARTICLES:,d} spheres")
        return _draw(case, case.column.spheres, rng)
    return draw_diameters(case, solid_volume(config, case), rng)


def column_height(config: RigConfig, case: RigCase, diameters: FloatArray) -> float:
    """The settled column's height (m): the given height, else the spheres' solid volume
    over packing x tube area, h = sum(pi d^3 / 6) / (phi pi D1^2 / 4).
    """
    if case.column.height is not None:
        return case.column.height
    solid = float((math.pi / 6.0 * diameters**3).sum())
    return solid / (case.column.packing_fraction * config.tube_area)


def draw_diameters(case: RigCase, volume: float, rng: np.random.Generator) -> FloatArray:
    """Diameters (m), drawn until their spheres hold ``volume`` (m^3) of solid.

    One size: uniform within +-spread of it. Fractal: N(> d) ~ d^(-Q) on [d_min, d_max],
    drawn by inverting the truncated distribution.

    Raises:
        RigConfigError: the column would need more than ``MAX_PARTICLES`` spheres.
    """
    mean_volume = math.pi / 6.0 * case.particle_size**3
    batch = max(64, int(volume / mean_volume * 1.2))
    drawn: list[FloatArray] = []
    total = 0.0
    count = 0
    while total < volume:
        diameters = _draw(case, batch, rng)
        volumes = math.pi / 6.0 * diameters**3
        needed = int(np.searchsorted(np.cumsum(volumes), volume - total)) + 1
        drawn.append(diameters[:needed])
        total += float(volumes[:needed].sum())
        count += min(needed, batch)
        if count > MAX_PARTICLES:
            raise RigConfigError(
                f"column: {case.name} would need more than {MAX_PARTICLES:,d} spheres"
            )
    return np.concatenate(drawn)


def _draw(case: RigCase, count: int, rng: np.random.Generator) -> FloatArray:
    uniform = rng.random(count)
    if case.fractal is None:
        assert case.diameter is not None
        return np.asarray(case.diameter * (1.0 + case.spread * (2.0 * uniform - 1.0)))
    q, low, high = case.fractal.q, case.fractal.d_min, case.fractal.d_max
    # P(D > d) = (d^-q - high^-q) / (low^-q - high^-q): invert it
    return np.asarray((low**-q - uniform * (low**-q - high**-q)) ** (-1.0 / q))


def loose_bed(diameters: FloatArray, tube_radius: float, rng: np.random.Generator) -> Bed:
    """The spheres on square grids in horizontal layers inside the tube, largest first, each
    layer's cell ``GAP`` x its largest sphere, with a small random offset so that the fall
    breaks the grid's symmetry.
    """
    order = np.argsort(diameters)[::-1]
    sorted_diameters = diameters[order]
    positions = np.empty((len(diameters), 3))
    placed = 0
    z = 0.0
    while placed < len(diameters):
        cell = GAP * float(sorted_diameters[placed])
        points = _grid_in_circle(cell, tube_radius - cell / 2.0)
        take = min(len(points), len(diameters) - placed)
        jitter = (cell - float(sorted_diameters[placed])) / 2.0
        offsets = rng.uniform(-jitter, jitter, (take, 2)) * 0.9
        positions[placed : placed + take, :2] = points[:take] + offsets
        positions[placed : placed + take, 2] = z + cell / 2.0
        placed += take
        z += cell
    return Bed(diameters=sorted_diameters, positions=positions, height=z)


def _grid_in_circle(cell: float, radius: float) -> FloatArray:
    """Points of a square grid of spacing ``cell`` within ``radius`` of the axis."""
    steps = int(radius // cell)
    axis = np.arange(-steps, steps + 1) * cell
    x, y = np.meshgrid(axis, axis)
    inside = x**2 + y**2 <= radius**2
    points = np.column_stack([x[inside], y[inside]])
    assert len(points) > 0  # the axis itself: the configuration keeps spheres below R
    return points
