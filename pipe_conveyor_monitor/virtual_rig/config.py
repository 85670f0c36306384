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
    "PatchSpan",
    "Reference",
    "RigCase",
    "RigConfig",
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
    """How much material one case holds, exactly one of: a settled ``height`` (m) above the
    floor; a fixed number of ``spheres`` (the column's height then follows from them); or a
    ``fill_ratio`` (the solid cross-section m_dot / (rho v) over the tube's, as the model
    defines it) over a ``section_length`` (m) of tube. ``packing_fraction`` (solid share of
    the settled bed) sizes the count for a height and gives the height a count stands for.
    """

    height: float | None = None
    spheres: int | None = None
    fill_ratio: float | None = None
    section_length: float | None = None
    packing_fraction: float

    @property
    def label(self) -> str:
        """The amount in a case's name: ``h0.5m``, ``n12000``, ``fill0.4``."""
        if self.height is not None:
            return f"h{self.height:g}m"
        if self.spheres is not None:
            return f"n{self.spheres}"
        return f"fill{self.fill_ratio:g}"

    @property
    def description(self) -> str:
        """The amount in words: ``a 1 m column``, ``12,000 spheres``, ``fill ratio 0.4``."""
        if self.height is not None:
            return f"a {self.height:g} m column"
        if self.spheres is not None:
            return f"{self.spheres:,d} spheres"
        return f"fill ratio {self.fill_ratio:g}"


@dataclasses.dataclass(frozen=True, kw_only=True)
class FractalSizes:
    """A fractal size distribution: N(> d) ~ d^(-Q) between ``d_min`` and ``d_max`` (m)."""

    q: float
    d_min: float
    d_max: float


@dataclasses.dataclass(frozen=True, kw_only=True)
class RigCase:
    """One simulated case: one size (``diameter``, m, drawn within +-``spread`` of it) or a
    fractal distribution, with its ``column``, ``belt_speed`` (m/s) and the ``mass_flow``
    (kg/s) it stands for (given, or fill ratio x tube area x density x belt speed).
    ``particle_size`` (m) is the size written for calibration: the diameter, or the
    distribution's top size.
    """

    name: str
    diameter: float | None = None
    spread: float = 0.0
    fractal: FractalSizes | None = None
    column: Column
    belt_speed: float
    mass_flow: float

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


@dataclasses.dataclass(frozen=True)
class PatchSpan:
    """Where a case's patch lies: from ``bottom`` to ``top``, m above the floor."""

    bottom: float
    top: float

    @property
    def centre(self) -> float:
        """Mid-height of the patch, m above the floor."""
        return (self.bottom + self.top) / 2.0


@dataclasses.dataclass(frozen=True, kw_only=True)
class Patch:
    """The wall patch whose radial force is the "lateral force": ``angle`` (rad) around the
    tube, centred on +x; either between ``bottom`` and ``top`` (m above the floor), or
    ``length`` (m) tall centred on each case's column at mid-height.
    """

    angle: float
    bottom: float | None = None
    top: float | None = None
    length: float | None = None

    def span(self, column_height: float) -> PatchSpan:
        """The patch of a case whose column stands ``column_height`` (m) tall."""
        if self.length is None:
            assert self.bottom is not None
            assert self.top is not None
            return PatchSpan(self.bottom, self.top)
        bottom = max(0.0, column_height / 2.0 - self.length / 2.0)
        return PatchSpan(bottom, bottom + self.length)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Timing:
    """Time ``step`` (s); ``settle`` (s) of the bed under gravity with the wall at rest;
    ``belt`` (s) of the belt running; the steady window from ``steady_from`` (s after the
    belt starts) to the end; forces averaged over each ``sample_period`` (s).

    ``fall_speed`` (m/s), if given: while the bed settles a drag m g / v caps each sphere's
    fall at about this speed, so that a tall loose column does not land on its own bed at
    free-fall speed (a softened sphere hit so would pass through another); the fall's time,
    the loose arrangement's height above the column's over this speed, is added to
    ``settle``, and the drag is removed before the belt starts.
    """

    step: float
    settle: float
    belt: float
    steady_from: float
    sample_period: float
    fall_speed: float | None = None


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
    the cases (every size with every column and every belt speed), patch, timing, an
    optional softened shear modulus of the material (Pa), the random seed and the reference
    curves to plot beside the rig's (none or more).
    """

    name: str
    inner_diameter: float
    belt_thickness: float
    density: float
    material: Contact
    belt: Contact
    cases: tuple[RigCase, ...]
    patch: Patch
    timing: Timing
    softened_shear_modulus: float | None
    seed: int
    references: tuple[Reference, ...]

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
    tube, material = top["tube"], top["material"]
    scaling = top.get("stiffness_scaling")
    reference = top.get("reference")
    full_tube = math.pi * tube["inner_diameter"] ** 2 / 4.0 * material["density"]
    config = RigConfig(
        name=top["name"],
        inner_diameter=float(tube["inner_diameter"]),
        belt_thickness=float(tube["belt_thickness"]),
        density=float(material["density"]),
        material=_contact(material),
        belt=_contact(top["belt"]),
        cases=_cases(top, full_tube),
        patch=Patch(**_floats(top["patch"])),
        timing=Timing(**_floats(top["time"])),
        softened_shear_modulus=None if scaling is None else float(scaling["shear_modulus"]),
        seed=top["seed"],
        references=tuple(
            Reference(
                label=curve["label"],
                diameters=tuple(float(d) for d in curve["diameters"]),
                forces=tuple(float(f) for f in curve["forces"]),
            )
            for curve in ([] if reference is None else _listed_curves(reference))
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


def _listed_curves(value: dict[str, Any] | list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One reference curve or a list of them, as a list."""
    return value if isinstance(value, list) else [value]


def _listed(value: float | list[float]) -> list[float]:
    """A number or a list of them, as a list (a list is one case each)."""
    return [float(v) for v in value] if isinstance(value, list) else [float(value)]


def _columns(section: Mapping[str, Any]) -> list[Column]:
    given = [key for key in ("height", "spheres", "fill_ratio") if key in section]
    if len(given) != 1:
        raise RigConfigError(
            "column: give exactly one of height (m), spheres (a count) or fill_ratio"
        )
    packing = float(section["packing_fraction"])
    if "spheres" in section:
        return [Column(spheres=int(section["spheres"]), packing_fraction=packing)]
    if "height" in section:
        return [Column(height=h, packing_fraction=packing) for h in _listed(section["height"])]
    return [
        Column(
            fill_ratio=f,
            section_length=float(section["section_length"]),  # the schema: with fill_ratio
            packing_fraction=packing,
        )
        for f in _listed(section["fill_ratio"])
    ]


def _mass_flow(top: Mapping[str, Any], column: Column, full_tube: float) -> float:
    """The feed a case stands for, kg/s: given with a column height or count; with a fill
    ratio it follows from it, m_dot = fill ratio x ``full_tube`` (pi D1^2 / 4 x rho x v,
    kg/s with the case's belt speed), and may not be given.
    """
    if column.fill_ratio is None:
        if "mass_flow" not in top:
            raise RigConfigError("mass_flow: missing (with column.height or column.spheres)")
        return float(top["mass_flow"])
    if "mass_flow" in top:
        raise RigConfigError(
            "mass_flow: follows from column.fill_ratio (fill ratio x tube area x density x "
            "belt speed); give one of them"
        )
    return column.fill_ratio * full_tube


def _sizes(section: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Each size's name and its fields of :class:`RigCase`."""
    sizes: list[tuple[str, dict[str, Any]]] = [
        (f"d{diameter * 1e3:g}mm", {"diameter": diameter, "spread": section["spread"]})
        for diameter in section.get("diameters", ())
    ]
    for index, item in enumerate(section.get("fractal", ())):
        fractal = FractalSizes(**_floats(item))
        if fractal.d_max <= fractal.d_min:
            raise RigConfigError(f"sizes.fractal[{index}]: d_max must exceed d_min")
        name = f"fractal_q{fractal.q:g}_{fractal.d_min * 1e3:g}-{fractal.d_max * 1e3:g}mm"
        sizes.append((name, {"fractal": fractal}))
    if not sizes:
        raise RigConfigError("sizes: give diameters (m) and/or fractal distributions")
    return sizes


def _cases(top: Mapping[str, Any], full_tube: float) -> tuple[RigCase, ...]:
    """Every size with every column and every belt speed; a case's name is its size's, with
    the column (``_h0.5m``) and the speed (``_v1m_s``) where the file lists several.
    """
    columns = _columns(top["column"])
    speeds = _listed(top["belt_speed"])
    cases = []
    for size_name, size in _sizes(top["sizes"]):
        for column in columns:
            for speed in speeds:
                name = size_name
                name += f"_{column.label}" if len(columns) > 1 else ""
                name += f"_v{speed:g}m_s" if len(speeds) > 1 else ""
                mass_flow = _mass_flow(top, column, full_tube * speed)
                cases.append(
                    RigCase(name=name, column=column, belt_speed=speed, mass_flow=mass_flow, **size)
                )
    names = [case.name for case in cases]
    if len(set(names)) != len(names):
        twice = list(dict.fromkeys(name for name in names if names.count(name) > 1))
        raise RigConfigError(
            f"two cases named {', '.join(twice)}: a size, column or belt speed listed twice"
        )
    return tuple(cases)


def _check_consistency(config: RigConfig) -> None:
    patch = config.patch
    if (patch.length is None) == (patch.bottom is None and patch.top is None):
        raise RigConfigError(
            "patch: give bottom and top (m above the floor), or length (m, at mid-column)"
        )
    if patch.length is None and (patch.bottom is None or patch.top is None):
        raise RigConfigError("patch: give both bottom and top")
    if patch.top is not None and patch.bottom is not None and patch.top <= patch.bottom:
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
    if kinds == ["number", "array"]:
        return f"{failure.key} = {_shown(failure.value)}: expected a number or a list of them"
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
