"""The bed as it settled before the belt started, and the wall forces Janssen's analysis
expects of it: eq. 7 of the study at the patch, for a column at rest (mu = 1) of the bed's
own bulk density, with the simulated frictions; and, with the belt running, the stress at
which the belt's friction alone carries the column's weight.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from pipe_conveyor_monitor.physics import janssen
from pipe_conveyor_monitor.virtual_rig.config import PatchSpan, RigConfig
from pipe_conveyor_monitor.virtual_rig.errors import SimulationFailedError

__all__ = [
    "JanssenExpectation",
    "SettledBed",
    "StudyConstants",
    "janssen_expectation",
    "read_settled_bed",
    "study_constants",
]

SLAB = (0.15, 0.7)
"""Share of the bed's top height between which the bulk density is measured (clear of the
floor's and the surface's disturbed layers)."""


@dataclasses.dataclass(frozen=True)
class SettledBed:
    """Spheres (count), bulk density (kg/m^3) of the bed's interior, packing fraction (1)
    and the height (m) of a level column of that bulk density and the bed's mass.
    """

    spheres: int
    bulk_density: float
    packing_fraction: float
    height: float


@dataclasses.dataclass(frozen=True)
class JanssenExpectation:
    """Eq. 7's patch force (N) for the bed at rest (stress ratio n of eq. 2, Walker
    ordering); and the patch force (N) with the belt carrying the whole column by friction,
    sigma_c = rho_b g D1 / (4 f2): the weight of a slice, rho_b g pi D1^2 / 4 dz, over the
    friction f2 sigma_c pi D1 dz of its wall (Janssen's deep-column limit, with the wall's
    friction fully mobilised).
    """

    force: float
    carried_force: float


def read_settled_bed(path: Path, config: RigConfig) -> SettledBed:
    """The bed of a LAMMPS ``write_dump ... id x y z diameter mass`` file.

    Raises:
        SimulationFailedError: missing or unreadable, or no spheres in the bed's interior.
    """
    try:
        table = np.loadtxt(path, skiprows=9, ndmin=2)
    except (OSError, ValueError) as error:
        raise SimulationFailedError(f"{path}: no settled bed to read: {error}") from None
    z, diameter, mass = table[:, 3], table[:, 4], table[:, 5]
    top = float((z + diameter / 2.0).max())
    low, high = SLAB[0] * top, SLAB[1] * top
    inside = (z > low) & (z < high)
    if not inside.any():
        raise SimulationFailedError(f"{path}: no spheres between {low:g} and {high:g} m")
    bulk_density = float(mass[inside].sum()) / (config.tube_area * (high - low))
    total = float(mass.sum())
    return SettledBed(
        spheres=len(z),
        bulk_density=bulk_density,
        packing_fraction=bulk_density / config.density,
        height=total / (bulk_density * config.tube_area),
    )


@dataclasses.dataclass(frozen=True)
class StudyConstants:
    """The study's constants for the rig's frictions: the stress ratio n of eq. 2 (Walker
    ordering, the material's friction f1 above the belt's f2) and the Janssen coefficient
    a' = 4 (f2 L2 - f1 L1) n / (pi D1^2) of eq. 5-6, 1/m (negative where f2 L2 < f1 L1).
    """

    stress_ratio: float
    coefficient: float


def study_constants(config: RigConfig) -> StudyConstants:
    """N and a' (eq. 2, 5-6) of ``config``'s frictions and tube."""
    f1, f2 = config.material.friction, config.belt.friction
    n = float(janssen.stress_ratio(f1, f2, ordering=janssen.FrictionOrdering.WALKER))
    balance = janssen.wall_friction_balance(f1, f2, config.inner_diameter, config.belt_thickness)
    return StudyConstants(n, float(janssen.janssen_coefficient(balance, n, config.inner_diameter)))


def janssen_expectation(config: RigConfig, bed: SettledBed, patch: PatchSpan) -> JanssenExpectation:
    """sigma_c(h) of eq. 7 at depths h = H - z over the patch (z from bottom to top),
    integrated over its arc: F = angle R integral sigma_c dz. n from eq. 2 with the Walker
    ordering (the material's friction f1 above the belt's f2), mu = 1 (a column at rest),
    a' = 4 (f2 L2 - f1 L1) n / (pi D1^2).
    """
    constants = study_constants(config)
    f2 = config.belt.friction
    top = min(patch.top, bed.height)
    if top <= patch.bottom:
        return JanssenExpectation(force=0.0, carried_force=0.0)
    heights = np.linspace(patch.bottom, top, 101)
    depths = np.maximum(bed.height - heights, 1e-12)
    stress = janssen.lateral_stress(
        depths, bed.bulk_density, constants.stress_ratio, 1.0, constants.coefficient
    )
    arc = config.patch.angle * config.tube_radius
    weight = bed.bulk_density * janssen.STANDARD_GRAVITY
    carried = weight * config.inner_diameter / (4.0 * f2) if f2 > 0.0 else math.inf
    return JanssenExpectation(
        force=arc * float(np.trapezoid(stress, heights)),
        carried_force=arc * (top - patch.bottom) * carried,
    )
