"""Settings declared once: a settings dataclass marks each field that a person sets with
:func:`setting` (its meaning, SI unit, closed range, choices), and nests other settings with
:func:`group`. From that one declaration come a node's ROS parameters and their descriptors
(:func:`declared_settings`), the parameter tables of the docs, and the settings built back
from the values given by name (:func:`settings_from`).

A field's parameter name is its own, after the group's prefix, unless the declaration names
it (``name=``: a field in seconds ``idle_timeout_s`` set as ``idle_timeout``). A field with
neither mark is not a parameter: the code that builds the settings gives it.

A setting declared ``float | str`` is a number or one of its ``choices``, a word that
says where the number comes from (``prediction_tolerance: auto``); as a ROS parameter it
is dynamically typed.

The texts of a declaration (meaning, unit, choices) may hold ``{label}`` fields, filled in
with the labels of the group that holds it: one declaration serves each quantity of a node
that reads three alike. A choice that fills in to ``a|b`` is the choices ``a`` and ``b``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

__all__ = [
    "NUMBER_OR_WORD",
    "DeclaredSetting",
    "ParameterSpec",
    "SettingValueError",
    "declared_settings",
    "group",
    "number_or_word_problem",
    "setting",
    "settings_from",
]

NUMBER_OR_WORD = float | str
"""The type of a setting that is a number or one of its choices."""
SPEC_KEY = "parameter_spec"
GROUP_KEY = "parameter_group"
T = TypeVar("T")


class SettingValueError(ValueError):
    """A value given for a setting that its type cannot take (a text for a number)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class ParameterSpec:
    """What a setting means: ``unit`` (SI, "1" when dimensionless, "" for a text or a
    switch) and the closed range [low, high] a plant may set (the code's own checks may be
    stricter); for a text, the ``choices`` it may take (empty: any); whether it is fixed at
    start-up; for a list, the fewest entries it needs (None: one, if its default has any)
    and whether they must differ.
    """

    description: str
    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    choices: tuple[str, ...] = ()
    name: str = ""
    """The parameter's name, where it is not the field's."""
    read_only: bool = False
    min_items: int | None = None
    distinct: bool = False

    def labelled(self, labels: Mapping[str, str]) -> ParameterSpec:
        """This spec with its texts' ``{label}`` fields filled in from ``labels``."""
        if not labels:
            return self
        choices = tuple(
            part for choice in self.choices for part in choice.format_map(labels).split("|")
        )
        return dataclasses.replace(
            self,
            description=self.description.format_map(labels),
            unit=self.unit.format_map(labels),
            choices=choices,
        )


@dataclasses.dataclass(frozen=True)
class DeclaredSetting:
    """One setting of a declaration: its parameter name (prefix included), its default
    (a tuple as a list, an enumeration as its value), what it means, and its Python type.
    """

    name: str
    default: Any
    spec: ParameterSpec
    kind: Any


@dataclasses.dataclass(frozen=True)
class _Group:
    prefix: str
    labels: Mapping[str, str]


def setting(
    default: Any,  # noqa: ANN401 (the field's own type)
    description: str,
    unit: str = "",
    low: float = -math.inf,
    high: float = math.inf,
    **spec: Any,  # noqa: ANN401 (the other ParameterSpec fields)
) -> Any:  # noqa: ANN401 (dataclasses.field's own overloads return Any where a default goes)
    """A dataclass field set by a person: its default, meaning, unit, closed range
    [low, high], and any other :class:`ParameterSpec` field (``choices``, ``name``,
    ``read_only``, ``min_items``, ``distinct``).
    """
    declared = ParameterSpec(description=description, unit=unit, low=low, high=high, **spec)
    return dataclasses.field(default=default, metadata={SPEC_KEY: declared})


def group(
    default: Callable[[], Any],
    prefix: str = "",
    **labels: str,
) -> Any:  # noqa: ANN401 (as for setting)
    """A dataclass field holding more settings, made by ``default`` (a settings class, or a
    function giving one with this group's defaults); their parameter names start with
    ``prefix`` and their texts' ``{label}`` fields are filled in from ``labels``.
    """
    return dataclasses.field(default_factory=default, metadata={GROUP_KEY: _Group(prefix, labels)})


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def declared_settings(settings: object, prefix: str = "") -> list[DeclaredSetting]:
    """Every setting ``settings`` (a settings dataclass instance) declares, its groups'
    included, in declaration order, with its value in ``settings`` as the default.
    """
    return _declared(settings, prefix, {})


def _declared(settings: object, prefix: str, labels: Mapping[str, str]) -> list[DeclaredSetting]:
    hints = _hints(type(settings))
    result: list[DeclaredSetting] = []
    for field in dataclasses.fields(settings):  # type: ignore[arg-type]
        value = getattr(settings, field.name)
        if GROUP_KEY in field.metadata:
            inner: _Group = field.metadata[GROUP_KEY]
            result += _declared(value, prefix + inner.prefix, {**labels, **inner.labels})
        elif SPEC_KEY in field.metadata:
            spec: ParameterSpec = field.metadata[SPEC_KEY].labelled(labels)
            kind = hints[field.name]
            if isinstance(kind, type) and issubclass(kind, enum.Enum) and not spec.choices:
                spec = dataclasses.replace(spec, choices=tuple(str(m.value) for m in kind))
            result.append(
                DeclaredSetting(prefix + (spec.name or field.name), _plain(value), spec, kind)
            )
    return result


def _plain(value: Any) -> Any:  # noqa: ANN401 (any setting's value)
    """A setting's value as a parameter holds it."""
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def settings_from(
    kind: type[T],
    values: Mapping[str, Any],
    prefix: str = "",
    **given: Any,  # noqa: ANN401 (fields that are not settings)
) -> T:
    """The ``kind`` settings from parameter ``values`` by name; a setting not among
    ``values`` keeps its default, ``given`` sets fields that are not settings.

    Raises:
        SettingValueError: a value its setting's type cannot take, naming the parameter.
        What ``kind``'s own checks raise (a ValueError naming what is wrong).
    """
    return kind(**{**given, **_values_of(kind, values, prefix)})


def _values_of(kind: type, values: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """The fields of ``kind`` that ``values`` set, by field name; a group is its default
    with the fields ``values`` set replaced.
    """
    hints = _hints(kind)
    kwargs: dict[str, Any] = {}
    for field in dataclasses.fields(kind):
        if GROUP_KEY in field.metadata:
            inner: _Group = field.metadata[GROUP_KEY]
            make: Callable[[], Any] = field.default_factory  # type: ignore[assignment]
            defaults = make()
            changed = _values_of(type(defaults), values, prefix + inner.prefix)
            kwargs[field.name] = dataclasses.replace(defaults, **changed)
        elif SPEC_KEY in field.metadata:
            name = prefix + (field.metadata[SPEC_KEY].name or field.name)
            if name in values and hints[field.name] == NUMBER_OR_WORD:
                choices = field.metadata[SPEC_KEY].choices
                kwargs[field.name] = _number_or_word(values[name], name, choices)
            elif name in values:
                kwargs[field.name] = _typed(hints[field.name], values[name], name)
    return kwargs


def number_or_word_problem(value: object, choices: tuple[str, ...]) -> str | None:
    """Why ``value`` cannot be a number-or-word setting's (None: it can): a number, or one
    of ``choices``.
    """
    if isinstance(value, str) and value in choices:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"must be a number or {' or '.join(choices)}"
    return None


def _number_or_word(value: object, name: str, choices: tuple[str, ...]) -> float | str:
    """``value`` as a number-or-word setting takes it: a number as a float, or one of
    ``choices``.

    Raises:
        SettingValueError: anything else.
    """
    problem = number_or_word_problem(value, choices)
    if problem is not None:
        raise SettingValueError(f"{name} {problem}, got {value!r}")
    if isinstance(value, str):
        return value
    assert isinstance(value, int | float)  # as the problem check found
    return float(value)


def _typed(kind: Any, value: Any, name: str) -> Any:  # noqa: ANN401 (a setting's type and value)
    """``value`` as the ``kind`` the field declares: a whole number as a float, a name as
    its enumeration member, a text as a path, a list as a tuple (None, what an empty list
    in a parameters file leaves, as an empty one; empty names dropped, as ``['']`` is how
    a parameter spells an empty list of names).

    Raises:
        SettingValueError: ``value`` is not of that kind.
    """
    origin = typing.get_origin(kind)
    if origin is tuple:
        item = typing.get_args(kind)[0]
        if value is not None and (isinstance(value, str) or not hasattr(value, "__iter__")):
            raise SettingValueError(f"{name} must be a list, got {value!r}")
        items = [_typed(item, v, name) for v in value or ()]
        return tuple(v for v in items if v != "" or item is not str)
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        try:
            return kind(value)
        except ValueError:
            choices = ", ".join(str(m.value) for m in kind)
            raise SettingValueError(f"{name} must be one of {choices}, got {value!r}") from None
    if kind is bool:
        if not isinstance(value, bool):
            raise SettingValueError(f"{name} must be true or false, got {value!r}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SettingValueError(f"{name} must be a number, got {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SettingValueError(f"{name} must be a whole number, got {value!r}")
        return value
    if kind is str or kind is Path:
        if not isinstance(value, str):
            raise SettingValueError(f"{name} must be text, got {value!r}")
        return kind(value)
    raise TypeError(f"{name}: no reading of a setting of type {kind!r}")
