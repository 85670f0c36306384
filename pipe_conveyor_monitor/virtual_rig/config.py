"""The virtual rig's configuration: one YAML file, every value in SI units (m, kg/m^3, Pa,
s, rad), read strictly against its JSON Schema (``rig_config.schema.json``): an unknown key,
a missing one, a value out of range or not finite is one :class:`RigConfigError` naming the
key; then the rules across keys the schema does not state.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, cast

from jsonschema import Draft202012Validator, ValidationError
from jsonschema.exceptions import best_match

from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml
from pipe_conveyor_monitor.virtual_rig.errors import RigConfigError
from pipe_conveyor_monitor.virtual_rig.wall_force import BATCHES

SCHEMA = "rig_config.schema.json"
"""The file's keys, their units and ranges, as a JSON Schema beside this module (an editor
that reads JSON Schema checks a rig file as it is written)."""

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
    """The configuration of a parsed YAML document (see :func:`load_rig_config`): each key
    as the rig's schema (``rig_config.schema.json``) describes it, then the rules across
    keys.
    """
    _refuse_non_finite(document, "")
    problem = best_match(_validator().iter_errors(document))
    if problem is not None:
        raise RigConfigError(_said(problem))
    top = cast(dict[str, Any], document)  # a mapping: the schema says so
    tube, material, column = top["tube"], top["material"], top["column"]
    amount = _column(column)
    scaling = top.get("stiffness_scaling")
    reference = top.get("reference")
    full_tube = (
        math.pi * tube["inner_diameter"] ** 2 / 4.0 * material["density"] * top["belt_speed"]
    )
    config = RigConfig(
        name=top["name"],
        inner_diameter=float(tube["inner_diameter"]),
        belt_thickness=float(tube["belt_thickness"]),
        density=float(material["density"]),
        material=_contact(material),
        belt=_contact(top["belt"]),
        belt_speed=float(top["belt_speed"]),
        column=amount,
        mass_flow=_mass_flow(top, amount, full_tube),
        cases=_cases(top["sizes"]),
        patch=Patch(**_floats(top["patch"])),
        timing=Timing(**_floats(top["time"])),
        softened_shear_modulus=None if scaling is None else float(scaling["shear_modulus"]),
        seed=top["seed"],
        reference=None
        if reference is None
        else Reference(
            label=reference["label"],
            diameters=tuple(float(d) for d in reference["diameters"]),
            forces=tuple(float(f) for f in reference["forces"]),
        ),
    )
    _check_consistency(config)
    return config


@functools.cache
def _validator() -> Draft202012Validator:
    schema = json.loads(resources.files(__package__).joinpath(SCHEMA).read_text("utf-8"))
    return Draft202012Validator(schema)


def _floats(section: Mapping[str, Any]) -> dict[str, float]:
    return {key: float(value) for key, value in section.items()}


def _contact(section: Mapping[str, Any]) -> Contact:
    fields = [f.name for f in dataclasses.fields(Contact)]
    return Contact(**{name: float(section[name]) for name in fields})


def _column(section: Mapping[str, Any]) -> Column:
    given = [key for key in ("height", "fill_ratio") if key in section]
    if len(given) != 1:
        raise RigConfigError("column: give exactly one of height (m) or fill_ratio")
    return Column(
        height=section.get("height"),
        fill_ratio=section.get("fill_ratio"),
        section_length=section.get("section_length"),
        packing_fraction=float(section["packing_fraction"]),
    )


def _mass_flow(top: Mapping[str, Any], column: Column, full_tube: float) -> float:
    """The feed the cases stand for, kg/s: given with a column height; with a fill ratio it
    follows from it, m_dot = fill ratio x ``full_tube`` (pi D1^2 / 4 x rho x v, kg/s), and
    may not be given.
    """
    if column.fill_ratio is None:
        if "mass_flow" not in top:
            raise RigConfigError("mass_flow: missing (with column.height)")
        return float(top["mass_flow"])
    if "mass_flow" in top:
        raise RigConfigError(
            "mass_flow: follows from column.fill_ratio (fill ratio x tube area x density x "
            "belt speed); give one of them"
        )
    return column.fill_ratio * full_tube


def _cases(section: Mapping[str, Any]) -> tuple[SizeCase, ...]:
    cases = [
        SizeCase(name=f"d{diameter * 1e3:g}mm", diameter=diameter, spread=section["spread"])
        for diameter in section.get("diameters", ())
    ]
    for index, item in enumerate(section.get("fractal", ())):
        sizes = FractalSizes(**_floats(item))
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


def _refuse_non_finite(value: object, where: str) -> None:
    """A NaN or an infinity anywhere in the document is refused by its key: no range the
    schema states refuses it everywhere.
    """
    if isinstance(value, float) and not math.isfinite(value):
        raise RigConfigError(f"{where} = {value}: expected a finite number")
    if isinstance(value, Mapping):
        for key, item in value.items():
            _refuse_non_finite(item, f"{where}.{key}" if where else str(key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            _refuse_non_finite(item, f"{where}[{index}]")


def _key(path: Sequence[object]) -> str:
    """A document path as the file's keys: ``sizes.fractal[0].q``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


EXPECTED = {
    "object": "expected a mapping",
    "number": "expected a finite number",
    "integer": "expected an integer",
    "string": "expected a non-empty text",
    "array": "expected a list",
}
NAME_RULE = (
    "a plain name of letters, digits, '.', '_' and '-' (it names the output directory; not a path)"
)


@dataclasses.dataclass(frozen=True)
class _Failure:
    """One failed schema rule: where (``key``; ``within``, the prefix of a key in it), the
    value there, the rule's own value and the schema that holds the rule.
    """

    key: str
    value: Any
    rule_value: Any
    schema: Any

    @property
    def within(self) -> str:
        return f"{self.key}." if self.key else ""


def _missing(failure: _Failure) -> str:
    missing = next(k for k in failure.rule_value if k not in failure.value)
    return f"{failure.within}{missing}: missing"


def _missing_with(failure: _Failure) -> str:
    for given, needs in failure.rule_value.items():
        missing = [k for k in needs if given in failure.value and k not in failure.value]
        if missing:
            return f"{failure.within}{missing[0]}: missing (with {given})"
    return f"{failure.key}: a key needs another"


def _unknown(failure: _Failure) -> str:
    known = failure.schema.get("properties", {})
    unknown = sorted(str(k) for k in failure.value if k not in known)
    return f"unknown key(s) {', '.join(failure.within + k for k in unknown)}"


def _outside(failure: _Failure) -> str:
    return f"{failure.key} = {failure.value:g}: outside {_interval(failure.schema)}"


def _wrong_type(failure: _Failure) -> str:
    kinds = failure.rule_value if isinstance(failure.rule_value, list) else [failure.rule_value]
    if "object" in kinds:
        return (
            f"{failure.key or 'the file'}: expected a mapping, got {type(failure.value).__name__}"
        )
    return f"{failure.key} = {_shown(failure.value)}: {EXPECTED[kinds[0]]}"


def _not_text(failure: _Failure) -> str:
    reason = NAME_RULE if failure.key == "name" else EXPECTED["string"]
    return f"{failure.key} = {_shown(failure.value)}: {reason}"


def _empty_list(failure: _Failure) -> str:
    return f"{failure.key}: expected a non-empty list"


SAID = {
    "required": _missing,
    "dependentRequired": _missing_with,
    "additionalProperties": _unknown,
    "minimum": _outside,
    "exclusiveMinimum": _outside,
    "maximum": _outside,
    "exclusiveMaximum": _outside,
    "type": _wrong_type,
    "pattern": _not_text,
    "minItems": _empty_list,
}
"""What each schema rule the rig's schema uses says when it fails, by key."""


def _said(error: ValidationError) -> str:
    """What is wrong, by key, in the file's own words (a bound as an interval)."""
    failure = _Failure(
        _key(error.absolute_path), error.instance, error.validator_value, error.schema
    )
    said = SAID.get(str(error.validator))
    return said(failure) if said else f"{failure.key or 'the file'}: {error.message}"


def _interval(schema: Mapping[str, Any]) -> str:
    """The closed or open interval a number's schema allows: ``(0, 20)``, ``[0, inf)``."""
    low, high = schema.get("exclusiveMinimum"), schema.get("exclusiveMaximum")
    opening = "(" if low is not None or "minimum" not in schema else "["
    closing = ")" if high is not None or "maximum" not in schema else "]"
    low = schema.get("minimum", -math.inf) if low is None else low
    high = schema.get("maximum", math.inf) if high is None else high
    return f"{opening}{low:g}, {high:g}{closing}"


def _shown(value: object) -> str:
    """``value`` for a message, bounded whatever it is (a scalar's repr, else its type)."""
    if isinstance(value, bool | int | float | str):
        try:
            text = repr(value)
        except ValueError:  # an integer of more digits than Python prints
            return "a very large integer"
        return text if len(text) <= 40 else text[:37] + "..."
    return f"a {type(value).__name__}"
