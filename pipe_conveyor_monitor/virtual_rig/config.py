"""The virtual rig's configuration: one YAML file, every value in SI units (m, kg/m^3, Pa,
s, rad), read strictly: an unknown key, a missing one or a value out of range is one
:class:`RigConfigError` naming the key.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml
from pipe_conveyor_monitor.core.feed import BELT_SPEED_RANGE
from pipe_conveyor_monitor.virtual_rig.errors import RigConfigError
from pipe_conveyor_monitor.virtual_rig.wall_force import BATCHES

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
"""A rig's name: a plain file name (it names the output directory), never a path."""

__all__ = [
    "Column",
    "Contact",
    "FractalSizes",
    "Patch",
    "Reference",
    "RigConfig",
    "SizeCase",
    "Timing",
    "load_rig_config",
    "read_rig_document",
    "rig_config_from",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class Contact:
    """A body's elastic constants and its contact with the bulk material.

    ``shear_modulus`` G in Pa, ``poisson_ratio`` nu, ``restitution`` e, ``friction`` (static,
    Coulomb) and ``rolling_friction`` (rolling resistance coefficient), all dimensionless.
    """

    shear_modulus: float
    poisson_ratio: float
    restitution: float
    friction: float
    rolling_friction: float

    @property
    def youngs_modulus(self) -> float:
        """E = 2 G (1 + nu), Pa."""
        return 2.0 * self.shear_modulus * (1.0 + self.poisson_ratio)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Column:
    """How much material: a settled ``height`` (m) above the floor, or a ``fill_ratio`` (the
    solid cross-section m_dot / (rho v) over the tube's, as the model defines it) over a
    ``section_length`` (m) of tube. ``packing_fraction`` (solid share of the settled bed)
    sizes the particle count for a height.
    """

    height: float | None
    fill_ratio: float | None
    section_length: float | None
    packing_fraction: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class FractalSizes:
    """A fractal size distribution: N(> d) ~ d^(-Q) between ``d_min`` and ``d_max`` (m)."""

    q: float
    d_min: float
    d_max: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class SizeCase:
    """One simulated case: one size (``diameter``, m, drawn within +-``spread`` of it) or a
    fractal distribution. ``particle_size`` (m) is the size written for calibration: the
    diameter, or the distribution's top size.
    """

    name: str
    diameter: float | None = None
    spread: float = 0.0
    fractal: FractalSizes | None = None

    @property
    def particle_size(self) -> float:
        """The feed's particle size this case stands for, m."""
        if self.fractal is not None:
            return self.fractal.d_max
        assert self.diameter is not None
        return self.diameter

    @property
    def smallest_diameter(self) -> float:
        """The smallest sphere the case can hold, m (it sets the critical time step)."""
        if self.fractal is not None:
            return self.fractal.d_min
        assert self.diameter is not None
        return self.diameter * (1.0 - self.spread)

    @property
    def largest_diameter(self) -> float:
        """The largest sphere the case can hold, m."""
        if self.fractal is not None:
            return self.fractal.d_max
        assert self.diameter is not None
        return self.diameter * (1.0 + self.spread)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Patch:
    """The wall patch whose radial force is the "lateral force": ``angle`` (rad) around the
    tube, centred on +x, between ``bottom`` and ``top`` (m above the floor).
    """

    angle: float
    bottom: float
    top: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class Timing:
    """Time ``step`` (s); ``settle`` (s) of the bed under gravity with the wall at rest;
    ``belt`` (s) of the belt running; the steady window from ``steady_from`` (s after the
    belt starts) to the end; forces averaged over each ``sample_period`` (s).
    """

    step: float
    settle: float
    belt: float
    steady_from: float
    sample_period: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class Reference:
    """Forces (N) at sizes (m) to plot beside the rig's, e.g. the study's DEM table."""

    label: str
    diameters: tuple[float, ...]
    forces: tuple[float, ...]


@dataclasses.dataclass(frozen=True, kw_only=True)
class RigConfig:
    """The whole rig: tube (inner diameter, belt thickness, m), bulk material (density
    kg/m^3 and its contact with itself), belt (the tube wall's contact with the material),
    belt speed (m/s), column, mass flow the cases stand for (kg/s, written for calibration;
    with a fill ratio it follows from it),
    cases, patch, timing, an optional softened shear modulus of the material (Pa), the random
    seed and an optional reference curve.
    """

    name: str
    inner_diameter: float
    belt_thickness: float
    density: float
    material: Contact
    belt: Contact
    belt_speed: float
    column: Column
    mass_flow: float
    cases: tuple[SizeCase, ...]
    patch: Patch
    timing: Timing
    softened_shear_modulus: float | None
    seed: int
    reference: Reference | None

    @property
    def tube_radius(self) -> float:
        """R = D1 / 2, m."""
        return self.inner_diameter / 2.0

    @property
    def tube_area(self) -> float:
        """Pi D1^2 / 4, m^2."""
        return math.pi * self.inner_diameter**2 / 4.0

    @property
    def simulated_material(self) -> Contact:
        """The material as simulated: with the softened shear modulus if one is chosen."""
        if self.softened_shear_modulus is None:
            return self.material
        return dataclasses.replace(self.material, shear_modulus=self.softened_shear_modulus)

    @property
    def scaling_note(self) -> str:
        """One line for every output: the stiffness as simulated."""
        if self.softened_shear_modulus is None:
            return f"not scaled: material shear modulus {self.material.shear_modulus:.4g} Pa"
        factor = self.softened_shear_modulus / self.material.shear_modulus
        return (
            f"stiffness scaled: material shear modulus {self.material.shear_modulus:.4g} Pa "
            f"simulated as {self.softened_shear_modulus:.4g} Pa (x {factor:.3g})"
        )


def read_rig_document(path: Path) -> object:
    """The YAML document in ``path``.

    Raises:
        RigConfigError: unreadable or not YAML.
    """
    try:
        return load_yaml(path)
    except ConfigFileError as error:
        raise RigConfigError(f"cannot read the rig configuration: {error}") from None


def load_rig_config(path: Path) -> RigConfig:
    """The configuration in ``path``.

    Raises:
        RigConfigError: unreadable, not YAML, or any key missing, unknown or out of range.
    """
    document = read_rig_document(path)
    try:
        return rig_config_from(document)
    except RigConfigError as error:
        raise RigConfigError(f"{path}: {error}") from None


def rig_config_from(document: object) -> RigConfig:
    """The configuration of a parsed YAML document (see :func:`load_rig_config`)."""
    top = _Section(document, "")
    tube = top.section("tube")
    material = top.section("material")
    belt = top.section("belt")
    column = top.section("column")
    sizes = top.section("sizes")
    patch = top.section("patch")
    timing = top.section("time")
    scaling = top.optional_section("stiffness_scaling")
    reference = top.optional_section("reference")
    inner_diameter = tube.number("inner_diameter", low=0.0)
    density = material.number("density", low=0.0)
    belt_speed = top.number("belt_speed", low=0.0, high=BELT_SPEED_RANGE[1])
    amount = _column(column)
    full_tube = math.pi * inner_diameter**2 / 4.0 * density * belt_speed  # kg/s
    config = RigConfig(
        name=_name(top.text("name")),
        inner_diameter=inner_diameter,
        belt_thickness=tube.number("belt_thickness", low=0.0),
        density=density,
        material=_contact(material),
        belt=_contact(belt),
        belt_speed=belt_speed,
        column=amount,
        mass_flow=_mass_flow(top, amount, full_tube),
        cases=_cases(sizes),
        patch=Patch(
            angle=patch.number("angle", low=0.0, high=2.0 * math.pi, high_inclusive=True),
            bottom=patch.number("bottom", low=0.0, low_inclusive=True),
            top=patch.number("top", low=0.0),
        ),
        timing=Timing(
            step=timing.number("step", low=0.0),
            settle=timing.number("settle", low=0.0),
            belt=timing.number("belt", low=0.0),
            steady_from=timing.number("steady_from", low=0.0, low_inclusive=True),
            sample_period=timing.number("sample_period", low=0.0),
        ),
        softened_shear_modulus=None
        if scaling is None
        else scaling.number("shear_modulus", low=0.0),
        seed=top.integer("seed", low=1),
        reference=None if reference is None else _reference(reference),
    )
    for section in (top, tube, material, belt, column, sizes, patch, timing, scaling, reference):
        if section is not None:
            section.refuse_unknown()
    _check_consistency(config)
    return config


def _contact(section: _Section) -> Contact:
    return Contact(
        shear_modulus=section.number("shear_modulus", low=0.0),
        poisson_ratio=section.number("poisson_ratio", low=-1.0, high=0.5),
        restitution=section.number("restitution", low=0.0, high=1.0, high_inclusive=True),
        friction=section.number("friction", low=0.0, low_inclusive=True, high=10.0),
        rolling_friction=section.number("rolling_friction", low=0.0, low_inclusive=True, high=1.0),
    )


def _column(section: _Section) -> Column:
    given = [key for key in ("height", "fill_ratio") if key in section.mapping]
    if len(given) != 1:
        raise RigConfigError("column: give exactly one of height (m) or fill_ratio")
    fill = "fill_ratio" in given
    return Column(
        height=None if fill else section.number("height", low=0.0),
        fill_ratio=section.number("fill_ratio", low=0.0) if fill else None,
        section_length=section.number("section_length", low=0.0) if fill else None,
        packing_fraction=section.number("packing_fraction", low=0.0, high=0.74048),
    )


def _mass_flow(top: _Section, column: Column, full_tube: float) -> float:
    """The feed the cases stand for, kg/s: given with a column height; with a fill ratio it
    follows from it, m_dot = fill ratio x ``full_tube`` (pi D1^2 / 4 x rho x v, kg/s), and
    may not be given.
    """
    if column.fill_ratio is None:
        return top.number("mass_flow", low=0.0)
    if "mass_flow" in top.mapping:
        raise RigConfigError(
            "mass_flow: follows from column.fill_ratio (fill ratio x tube area x density x "
            "belt speed); give one of them"
        )
    return column.fill_ratio * full_tube


def _cases(section: _Section) -> tuple[SizeCase, ...]:
    cases: list[SizeCase] = []
    if "diameters" in section.mapping:
        spread = section.number("spread", low=0.0, low_inclusive=True, high=0.5)
        for index, diameter in enumerate(section.numbers("diameters")):
            if diameter <= 0.0:
                raise RigConfigError(f"sizes.diameters[{index}] = {diameter} m: must be above 0")
            cases.append(SizeCase(name=f"d{diameter * 1e3:g}mm", diameter=diameter, spread=spread))
    for index, item in enumerate(section.list_of("fractal")):
        fractal = _Section(item, f"sizes.fractal[{index}].")
        sizes = FractalSizes(
            q=fractal.number("q", low=2.0, high=3.0),
            d_min=fractal.number("d_min", low=0.0),
            d_max=fractal.number("d_max", low=0.0),
        )
        fractal.refuse_unknown()
        if sizes.d_max <= sizes.d_min:
            raise RigConfigError(f"sizes.fractal[{index}]: d_max must exceed d_min")
        name = f"fractal_q{sizes.q:g}_{sizes.d_min * 1e3:g}-{sizes.d_max * 1e3:g}mm"
        cases.append(SizeCase(name=name, fractal=sizes))
    if not cases:
        raise RigConfigError("sizes: give diameters (m) and/or fractal distributions")
    names = [case.name for case in cases]
    if len(set(names)) != len(names):
        raise RigConfigError(f"sizes: two cases of the same size ({', '.join(names)})")
    return tuple(cases)


def _reference(section: _Section) -> Reference:
    diameters = section.numbers("diameters")
    forces = section.numbers("forces")
    if len(diameters) != len(forces):
        raise RigConfigError("reference: as many forces as diameters")
    return Reference(label=section.text("label"), diameters=diameters, forces=forces)


def _check_consistency(config: RigConfig) -> None:
    if config.patch.top <= config.patch.bottom:
        raise RigConfigError("patch: top must lie above bottom")
    if config.timing.steady_from >= config.timing.belt:
        raise RigConfigError("time: steady_from must end before the belt run does")
    if config.timing.sample_period < config.timing.step:
        raise RigConfigError("time: sample_period must be at least one step")
    window = config.timing.belt - config.timing.steady_from
    if round(window / config.timing.sample_period, 6) < 2 * BATCHES:  # 0.5 - 0.3 < 0.2
        raise RigConfigError(
            f"time: the steady window (belt - steady_from = {window:g} s) holds "
            f"{round(window / config.timing.sample_period)} samples of "
            f"{config.timing.sample_period:g} s; its mean and error need at least {2 * BATCHES}"
        )
    for case in config.cases:
        if case.largest_diameter >= config.inner_diameter / 2.0:
            raise RigConfigError(
                f"sizes: {case.name} holds spheres of {case.largest_diameter:g} m, "
                f"not below half the tube's inner diameter {config.inner_diameter:g} m"
            )


class _Section:
    """A mapping of the document, read key by key; ``prefix`` names it in messages."""

    def __init__(self, value: object, prefix: str) -> None:
        if not isinstance(value, Mapping):
            where = prefix.rstrip(".") or "the file"
            raise RigConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        self.mapping: Mapping[Any, Any] = value
        self.prefix = prefix
        self._read: set[str] = set()

    def _value(self, key: str) -> object:
        self._read.add(key)
        if key not in self.mapping:
            raise RigConfigError(f"{self.prefix}{key}: missing")
        return self.mapping[key]

    def section(self, key: str) -> _Section:
        return _Section(self._value(key), f"{self.prefix}{key}.")

    def optional_section(self, key: str) -> _Section | None:
        self._read.add(key)
        return self.section(key) if self.mapping.get(key) is not None else None

    def list_of(self, key: str) -> list[object]:
        self._read.add(key)
        value = self.mapping.get(key, [])
        if not isinstance(value, list):
            raise RigConfigError(f"{self.prefix}{key}: expected a list")
        return value

    def text(self, key: str) -> str:
        value = self._value(key)
        if not isinstance(value, str) or not value.strip():
            raise RigConfigError(f"{self.prefix}{key}: expected a non-empty text")
        return value

    def integer(self, key: str, *, low: int) -> int:
        value = self._value(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise RigConfigError(
                f"{self.prefix}{key} = {_shown(value)}: expected an integer >= {low}"
            )
        return value

    def number(
        self,
        key: str,
        *,
        low: float,
        high: float = math.inf,
        low_inclusive: bool = False,
        high_inclusive: bool = False,
    ) -> float:
        value = _finite(f"{self.prefix}{key}", self._value(key))
        above = value >= low if low_inclusive else value > low
        below = value <= high if high_inclusive else value < high
        if not (above and below):
            interval = (
                f"{'[' if low_inclusive else '('}{low:g}, {high:g}{']' if high_inclusive else ')'}"
            )
            raise RigConfigError(f"{self.prefix}{key} = {value:g}: outside {interval}")
        return value

    def numbers(self, key: str) -> tuple[float, ...]:
        values = self._value(key)
        if not isinstance(values, list) or not values:
            raise RigConfigError(f"{self.prefix}{key}: expected a non-empty list of numbers")
        return tuple(_finite(f"{self.prefix}{key}[{i}]", v) for i, v in enumerate(values))

    def refuse_unknown(self) -> None:
        unknown = sorted(str(key) for key in self.mapping if key not in self._read)
        if unknown:
            raise RigConfigError(f"unknown key(s) {', '.join(self.prefix + k for k in unknown)}")


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RigConfigError(f"{name} = {_shown(value)}: expected a finite number")
    return float(value)


def _name(text: str) -> str:
    if not NAME.match(text) or ".." in text:
        raise RigConfigError(
            f"name = {_shown(text)}: a plain name of letters, digits, '.', '_' and '-' "
            "(it names the output directory; not a path)"
        )
    return text


def _shown(value: object) -> str:
    """``value`` for a message, bounded whatever it is (a scalar's repr, else its type)."""
    if isinstance(value, bool | int | float | str):
        try:
            text = repr(value)
        except ValueError:  # an integer of more digits than Python prints
            return "a very large integer"
        return text if len(text) <= 40 else text[:37] + "..."
    return f"a {type(value).__name__}"
