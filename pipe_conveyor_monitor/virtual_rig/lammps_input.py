"""The LAMMPS input of one case: a data file of the loose spheres and a script that settles
them on a fixed floor inside the tube (their fall capped by a drag if the timing asks for
it), then slides the tube wall (the belt) upward past
them at belt speed, writing the radial force on the patch over time.

Contact model: Hertz (``hertz/material``) normal, Mindlin tangential with Coulomb
friction, restitution-coefficient damping, spring-dashpot-slider rolling resistance. The
wall is the belt: LAMMPS mixes a wall's modulus as if both bodies were of the wall's
material (E / (2 (1 - nu^2))), so the wall gets the modulus that gives the true material-
belt mix 1 / ((1 - nu_m^2) / E_m + (1 - nu_b^2) / E_b). The floor stands for the material
below the section and takes the material's own contact.

Force on the patch: the wall fix's ``contacts`` array holds each sphere's wall force
(on the sphere) and contact point; the wall's outward radial force is
-(f_x x_c + f_y y_c) / R summed over contacts with the point on the patch.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from pipe_conveyor_monitor.physics.janssen import STANDARD_GRAVITY
from pipe_conveyor_monitor.virtual_rig.config import Contact, PatchSpan, RigCase, RigConfig
from pipe_conveyor_monitor.virtual_rig.packing import Bed

__all__ = [
    "CaseFiles",
    "CaseInput",
    "RollingSpring",
    "StepPlan",
    "case_input",
    "fall_time",
    "holds",
    "rolling_spring",
    "step_plan",
    "write_case",
]

REFERENCE_OVERLAP = 0.01
"""Overlap (share of the radius) at which the rolling spring matches the normal stiffness."""


@dataclasses.dataclass(frozen=True)
class StepPlan:
    """Steps of settling and of the belt run, steps per force sample and per progress line."""

    settle_steps: int
    belt_steps: int
    sample_every: int
    progress_every: int

    @property
    def total_steps(self) -> int:
        """All steps of the run."""
        return self.settle_steps + self.belt_steps


@dataclasses.dataclass(frozen=True)
class CaseFiles:
    """The files of one case's run, all in its directory."""

    directory: Path

    @property
    def script(self) -> Path:
        """The LAMMPS input script."""
        return self.directory / "in.virtual_rig"

    @property
    def data(self) -> Path:
        """The loose spheres, a LAMMPS data file."""
        return self.directory / "spheres.data"

    @property
    def force(self) -> Path:
        """The patch force samples written by LAMMPS (step, force N)."""
        return self.directory / "patch_force.txt"

    @property
    def bed(self) -> Path:
        """The settled bed: id x y z diameter mass of every sphere when the belt starts."""
        return self.directory / "settled_bed.txt"

    @property
    def log(self) -> Path:
        """LAMMPS's log."""
        return self.directory / "log.lammps"


@dataclasses.dataclass(frozen=True)
class RollingSpring:
    """Rolling resistance: spring (N/m), damper (N s/m)."""

    stiffness: float
    damping: float


def fall_time(config: RigConfig, bed: Bed, column_height: float) -> float:
    """The fall's time (s) a capped fall adds to settling: the loose arrangement's height
    above the column's (m) over ``time.fall_speed`` (m/s); 0 without a cap.
    """
    speed = config.timing.fall_speed
    return 0.0 if speed is None else max(0.0, bed.height - column_height) / speed


def step_plan(config: RigConfig, fall: float = 0.0) -> StepPlan:
    """Whole steps for the timing's durations, settling lengthened by ``fall`` (s), each
    rounded to the nearest step.
    """
    step = config.timing.step
    settle = max(1, round((config.timing.settle + fall) / step))
    belt = max(1, round(config.timing.belt / step))
    return StepPlan(
        settle_steps=settle,
        belt_steps=belt,
        sample_every=max(1, round(config.timing.sample_period / step)),
        progress_every=max(1, (settle + belt) // 200),
    )


def rolling_spring(material: Contact, density: float, diameter: float) -> RollingSpring:
    """The rolling spring of two spheres of ``diameter`` (m): the Hertz normal stiffness
    2 E* sqrt(R* delta) at ``REFERENCE_OVERLAP`` of the radius, E* = E / (2 (1 - nu^2)),
    R* = d / 4; damper at half the critical 2 sqrt(k m) of a sphere's mass m (kg).
    """
    effective = material.youngs_modulus / (2.0 * (1.0 - material.poisson_ratio**2))
    overlap = REFERENCE_OVERLAP * diameter / 2.0
    stiffness = 2.0 * effective * math.sqrt(diameter / 4.0 * overlap)
    mass = density * math.pi / 6.0 * diameter**3
    return RollingSpring(stiffness=stiffness, damping=math.sqrt(stiffness * mass))


def belt_wall_modulus(material: Contact, belt: Contact) -> float:
    """E (Pa) to give LAMMPS for the wall so that its wall mixing, E / (2 (1 - nu_b^2)),
    equals the material-belt mix 1 / ((1 - nu_m^2) / E_m + (1 - nu_b^2) / E_b).
    """
    mixed = 1.0 / (
        (1.0 - material.poisson_ratio**2) / material.youngs_modulus
        + (1.0 - belt.poisson_ratio**2) / belt.youngs_modulus
    )
    return 2.0 * (1.0 - belt.poisson_ratio**2) * mixed


@dataclasses.dataclass(frozen=True)
class CaseInput:
    """A case's steps, its patch, LAMMPS script and data file (text), and its sphere count."""

    plan: StepPlan
    patch: PatchSpan
    script: str
    data: str
    spheres: int


def case_input(
    config: RigConfig, case: RigCase, bed: Bed, files: CaseFiles, *, column_height: float
) -> CaseInput:
    """The input of ``case`` with the spheres of ``bed``, its column ``column_height`` (m)
    tall once settled.
    """
    plan = step_plan(config, fall_time(config, bed, column_height))
    patch = config.patch.span(column_height)
    script = _script(config, case, bed, files, plan=plan, patch=patch)
    return CaseInput(plan, patch, script, _data_file(config, bed), bed.count)


def write_case(files: CaseFiles, given: CaseInput) -> None:
    """Write the script and the data file into ``files.directory``, removing what an
    earlier run there left, so that nothing of it can pass for this run's output.
    """
    files.directory.mkdir(parents=True, exist_ok=True)
    for output in (files.force, files.bed, files.log):
        output.unlink(missing_ok=True)
    files.data.write_text(given.data, encoding="utf-8")
    files.script.write_text(given.script, encoding="utf-8")


def holds(files: CaseFiles, given: CaseInput) -> bool:
    """Whether ``files.directory`` holds exactly this input (script and data file)."""
    try:
        return (
            files.script.read_text(encoding="utf-8") == given.script
            and files.data.read_text(encoding="utf-8") == given.data
        )
    except (OSError, UnicodeDecodeError):
        return False


def _box(config: RigConfig, bed: Bed) -> tuple[float, float, float]:
    largest = float(bed.diameters.max())
    half_width = config.tube_radius + largest
    return half_width, -largest, bed.height * 1.25 + 4.0 * largest


def _data_file(config: RigConfig, bed: Bed) -> str:
    half_width, bottom, top = _box(config, bed)
    mass_density = config.density
    lines = [
        f"virtual rig {config.name}: {bed.count} loose spheres",
        "",
        f"{bed.count} atoms",
        "1 atom types",
        "",
        f"{-half_width!r} {half_width!r} xlo xhi",
        f"{-half_width!r} {half_width!r} ylo yhi",
        f"{bottom!r} {top!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    lines.extend(
        f"{i + 1} 1 {d!r} {mass_density!r} {x!r} {y!r} {z!r}"
        for i, (d, (x, y, z)) in enumerate(
            zip(bed.diameters.tolist(), bed.positions.tolist(), strict=True)
        )
    )
    return "\n".join(lines) + "\n"


def _granular(contact: Contact, modulus: float, rolling: RollingSpring) -> str:
    """The arguments of one granular model (pair_coeff and the wall fixes take the same)."""
    return (
        f"hertz/material {modulus!r} {contact.restitution!r} {contact.poisson_ratio!r} "
        f"tangential mindlin NULL 1.0 {contact.friction!r} "
        f"damping coeff_restitution "
        f"rolling sds {rolling.stiffness!r} {rolling.damping!r} {contact.rolling_friction!r}"
    )


def _settle_drag(config: RigConfig, bed: Bed) -> tuple[str, str]:
    """The drag that caps the fall, gamma = m g / v for the lightest sphere's mass m (kg) and
    ``time.fall_speed`` v (m/s), as the lines that set it and remove it; none without a cap.
    The lightest sphere falls at v, the others faster by their mass over its (LAMMPS's
    drag is one gamma for all), so that the fall's time is an upper bound.
    """
    speed = config.timing.fall_speed
    if speed is None:
        return "", ""
    mass = config.density * math.pi / 6.0 * float(bed.diameters.min()) ** 3
    gamma = mass * STANDARD_GRAVITY / speed
    return (
        f"# the fall capped at about {speed!r} m/s while the bed settles (removed below)\n"
        f"fix settle_drag all viscous {gamma!r}\n",
        "unfix settle_drag\n",
    )


def _script(
    config: RigConfig,
    case: RigCase,
    bed: Bed,
    files: CaseFiles,
    *,
    plan: StepPlan,
    patch: PatchSpan,
) -> str:
    material = config.simulated_material
    rolling = rolling_spring(material, config.density, case.smallest_diameter)
    belt_contact = _granular(config.belt, belt_wall_modulus(material, config.belt), rolling)
    material_contact = _granular(material, material.youngs_modulus, rolling)
    radius = config.tube_radius
    drag, undrag = _settle_drag(config, bed)
    settle_time = plan.settle_steps * config.timing.step
    skin = 0.2 * case.smallest_diameter
    every = plan.sample_every
    in_patch = (
        f"f_belt[1]*(f_belt[7]>={patch.bottom!r})*(f_belt[7]<{patch.top!r})"
        f"*(abs(atan2(f_belt[6],f_belt[5]))<={config.patch.angle / 2.0!r})"
    )
    return f"""\
# virtual rig {config.name}, case {case.name}: {bed.count} spheres
# {config.scaling_note}
units si
atom_style sphere
boundary f f f
newton off
comm_modify vel yes
processors * 1 1
read_data {files.data.name}
pair_style granular
pair_coeff * * {material_contact}
neighbor {skin!r} bin
neigh_modify delay 0 every 1 check yes
timestep {config.timing.step!r}
fix integrate all nve/sphere
fix gravity all gravity {STANDARD_GRAVITY!r} vector 0 0 -1
{drag}# the belt: the tube wall, at rest while the bed settles, then moving up at belt speed
variable belt_z equal (time>{settle_time!r})*{case.belt_speed!r}*(time-{settle_time!r})
region tube cylinder z 0 0 {radius!r} INF INF side in move NULL NULL v_belt_z units box
fix belt all wall/gran/region granular {belt_contact} region tube contacts
fix floor all wall/gran granular {material_contact} zplane 0.0 NULL
variable in_patch atom {in_patch}
variable radial atom -v_in_patch*(f_belt[2]*f_belt[5]+f_belt[3]*f_belt[6])/{radius!r}
compute patch all reduce sum v_radial
fix patch_force all ave/time 1 {every} {every} c_patch file {files.force.name}
thermo {plan.progress_every}
thermo_style custom step time atoms c_patch
thermo_modify lost ignore norm no flush yes
run {plan.settle_steps}
write_dump all custom {files.bed.name} id x y z diameter mass modify sort id
{undrag}run {plan.belt_steps}
"""
