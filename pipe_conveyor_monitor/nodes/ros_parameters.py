"""Declaring a node's parameters from its table, so that a bad value is a clear error.

Every parameter gets a descriptor (unit in the description, the closed range, the choices).
What a hand-edited parameters file, ``-p`` or ``ros2 param set`` may send is checked here,
and a value the node cannot use is a :class:`ParameterError` naming the node, parameter,
value and reason (the node's process prints it as one line):

- a whole number where a double is declared is taken as that double (``absolute_limit:
  100``, ``ros2 param set ... publish_rate 7``), in lists too;
- a value of the wrong type, outside its range or not among its choices is refused;
- a setting that is a number or a word (``prediction_tolerance``: a share, or ``auto``) is
  declared dynamically typed, and takes a number in its range or one of its words only;
- an empty list (``gauges: []`` in a file, ``-p 'gauges:=[]'``, which rcl passes without a
  type) is taken as an empty list of the declared type, and refused where the list needs
  entries (every list but those that say what empty means); a list of names (``gauges``)
  may not repeat an entry, and each name must be printable text, not empty;
- a parameter given no value (``absolute_limit:`` with nothing after it) is refused by name;
- a parameter the node does not have is an error naming it, with the closest known name.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.core.settings import (
    NUMBER_OR_WORD,
    DeclaredSetting,
    ParameterSpec,
    declared_settings,
    number_or_word_problem,
)

__all__ = [
    "NodeParameter",
    "ParameterError",
    "check_parameters",
    "declare_node_parameters",
    "descriptor",
    "node_parameters",
    "parameter_table",
    "reject_unknown_parameters",
]

ROS_OWN_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


class ParameterError(ValueError):
    """A parameter value ``node`` cannot start with; the message names the parameter, the
    value and the reason.
    """

    def __init__(self, node: str, message: str) -> None:
        super().__init__(message)
        self.node = node


@dataclasses.dataclass(frozen=True)
class NodeParameter:
    """A declared setting as a ROS parameter: the value it is declared with and how rclpy
    types it.
    """

    setting: DeclaredSetting

    @property
    def spec(self) -> ParameterSpec:
        """What it means."""
        return self.setting.spec

    @property
    def default(self) -> Any:  # noqa: ANN401 (any parameter value)
        """The value it is declared with; an empty list of names as ``['']``, since rclpy
        cannot type an empty list.
        """
        if self.setting.default == [] and typing.get_args(self.setting.kind) == (str, ...):
            return [""]
        return self.setting.default

    @property
    def item_kind(self) -> Any:  # noqa: ANN401 (a type)
        """Its type, or its entries' for a list."""
        kind = self.setting.kind
        return typing.get_args(kind)[0] if typing.get_origin(kind) is tuple else kind

    @property
    def is_list(self) -> bool:
        """Declared as a list."""
        return typing.get_origin(self.setting.kind) is tuple

    @property
    def is_double(self) -> bool:
        """Declared as a double (or a list of doubles)."""
        return self.item_kind is float

    @property
    def is_number_or_word(self) -> bool:
        """Declared as a number or one of its choices (dynamically typed)."""
        return bool(self.setting.kind == NUMBER_OR_WORD)

    @property
    def is_integer(self) -> bool:
        """Declared as an integer (or a list of them)."""
        return self.item_kind is int

    @property
    def min_items(self) -> int:
        """The fewest entries the list needs: as declared, else one if its default has any."""
        if self.spec.min_items is not None:
            return self.spec.min_items
        return 1 if self.is_list and self.setting.default else 0


def node_parameters(settings: object) -> dict[str, NodeParameter]:
    """The ROS parameters ``settings`` (a settings dataclass instance, its values the
    defaults) declares, by name.
    """
    declared = declared_settings(settings)
    names = [d.name for d in declared]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"{type(settings).__name__} declares {', '.join(repeated)} twice")
    return {d.name: NodeParameter(d) for d in declared}


def descriptor(parameter: NodeParameter) -> ParameterDescriptor:
    """ParameterDescriptor with the unit in the description and the closed range, if any
    (an integer range for an integer parameter).
    """
    spec = parameter.spec
    unit = f" [{spec.unit}]" if spec.unit else ""
    result = ParameterDescriptor(description=f"{spec.description}{unit}", read_only=spec.read_only)
    if spec.choices:
        result.additional_constraints = f"one of: {', '.join(spec.choices)}"
    if math.isfinite(spec.low) and math.isfinite(spec.high) and parameter.is_integer:
        result.integer_range = [
            IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)
        ]
    elif math.isfinite(spec.low) and math.isfinite(spec.high):
        result.floating_point_range = [
            FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)
        ]
    return result


def _as_double(parameter: Parameter[Any]) -> Parameter[Any]:
    """A whole number (or list of them) as the double (list) it stands for."""
    if parameter.type_ is Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    if parameter.type_ is Parameter.Type.INTEGER_ARRAY:
        values = [float(v) for v in parameter.value]
        return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY, values)
    return parameter


def _shown(value: Any) -> str:  # noqa: ANN401 (any parameter value)
    if value is None:  # what an empty list in a parameters file leaves
        value = []
    elif not isinstance(value, str | bytes) and hasattr(value, "__len__"):
        value = list(value)
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _number(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


ENTRY_TYPES: dict[Any, type | tuple[type, ...]] = {
    float: (int, float),
    int: int,
    str: str,
    bool: bool,
}
ENTRY_WORDS = {float: "a number", int: "a whole number", str: "text", bool: "true or false"}


def _problem(name: str, value: Any, parameter: NodeParameter) -> str | None:  # noqa: ANN401
    """Why ``value`` cannot be ``name``'s (None: it can), beyond what rclpy checks."""
    if parameter.is_list:
        return _list_problem([] if value is None else list(value), parameter)
    choices = parameter.spec.choices
    if parameter.is_number_or_word:
        return number_or_word_problem(value, choices)
    if choices and value not in choices:
        return f"must be one of {', '.join(choices)}"
    return None


def _list_problem(items: list[Any], parameter: NodeParameter) -> str | None:
    """Why a list parameter cannot hold ``items`` (None: it can)."""
    spec = parameter.spec
    named = [] if items == [""] == parameter.default else items  # an empty list of names
    outside = [v for v in named if spec.choices and v not in spec.choices]
    if outside:
        return f"holds {_shown(outside[0])}: each entry must be one of {', '.join(spec.choices)}"
    if len(items) < parameter.min_items:
        return f"must name at least {parameter.min_items} entry"
    kind = parameter.item_kind
    wrong = [v for v in items if isinstance(v, bool) or not isinstance(v, ENTRY_TYPES[kind])]
    if wrong:  # possible where the declaration takes any type (an empty list default)
        return f"holds {_shown(wrong[0])}: each entry must be {ENTRY_WORDS[kind]}"
    unusable = [v for v in named if isinstance(v, str) and (not v.strip() or not v.isprintable())]
    if spec.distinct and unusable:
        return f"holds {_shown(unusable[0])}: each entry must be printable text, not empty"
    repeated = sorted({str(v) for v in items if items.count(v) > 1})
    if spec.distinct and repeated:
        return f"repeats {', '.join(repeated)}: each entry must be distinct"
    return None


def given_overrides(node: Node) -> dict[str, Parameter[Any]]:
    """The parameters given to ``node`` (its parameters files, ``-p``, the constructor's
    overrides), declared or not.

    rclpy 9.1 has no public way to see them: a value given for an undeclared name is dropped
    silently, and one given as ``[]`` reaches ``declare_parameter`` untyped. This reads the
    node's private ``_parameter_overrides``; if rclpy renames it, this returns nothing, and
    the unknown-name cases of test/nodes/test_startup.py and the empty-list cases of
    test/core/test_config_files.py fail.
    """
    overrides: dict[str, Parameter[Any]] = getattr(node, "_parameter_overrides", {})
    return overrides


def declare_node_parameters(node: Node, parameters: dict[str, NodeParameter]) -> None:
    """Declare each of ``parameters`` on ``node``, taking whole numbers for doubles.

    Raises:
        ParameterError: a value from a parameters file or ``-p`` the node cannot use.
    """
    overrides = given_overrides(node)
    emptied = set()
    for name in set(parameters) & set(overrides):
        if overrides[name].type_ is Parameter.Type.NOT_SET:
            if not parameters[name].is_list:
                raise ParameterError(node.get_name(), f"{name}: given no value")
            if parameters[name].min_items > 0:
                raise ParameterError(
                    node.get_name(),
                    f"{name} = []: must name at least {parameters[name].min_items} entry",
                )
            # rclpy types an empty list as bytes: only a dynamically typed declaration takes it
            overrides[name] = Parameter(name, value=[])
            emptied.add(name)
    doubles = {name for name, p in parameters.items() if p.is_double or p.is_number_or_word}
    for name in doubles & set(overrides):
        overrides[name] = _as_double(overrides[name])
    for name, parameter in parameters.items():
        value = parameter.default
        describe = descriptor(parameter)
        # an empty list default has no type rclpy can see: its declaration takes any, and
        # _problem checks the entries
        describe.dynamic_typing = name in emptied or value == [] or parameter.is_number_or_word
        try:
            declared = node.declare_parameter(name, value, describe)
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            given = overrides[name].value if name in overrides else value
            raise ParameterError(
                node.get_name(), f"{name} = {_shown(given)}: {_reason(error, parameter)}"
            ) from None
        problem = _problem(name, declared.value, parameter)
        if problem:
            raise ParameterError(node.get_name(), f"{name} = {_shown(declared.value)}: {problem}")

    def take_whole_numbers_as_doubles(changed: list[Parameter[Any]]) -> list[Parameter[Any]]:
        return [_as_double(p) if p.name in doubles else p for p in changed]

    node.add_pre_set_parameters_callback(take_whole_numbers_as_doubles)


def _reason(error: Exception, parameter: NodeParameter) -> str:
    spec = parameter.spec
    if isinstance(error, InvalidParameterTypeException):
        if parameter.is_list:
            return "expects a list"
        expected = {float: "a number", int: "a whole number", bool: "true or false"}
        return f"expects {expected.get(parameter.item_kind, 'text')}"
    if math.isfinite(spec.low) and math.isfinite(spec.high):
        unit = f" {spec.unit}" if spec.unit and spec.unit != "1" else ""
        return f"must lie in [{_number(spec.low)}, {_number(spec.high)}]{unit}"
    return str(error)


def check_parameters(
    parameters: dict[str, NodeParameter], changed: list[Parameter[Any]]
) -> SetParametersResult:
    """An on-set-parameters result for ``changed``: what :func:`declare_node_parameters`
    would refuse at start-up (choices, list entries), with the reason.
    """
    for parameter in changed:
        declared = parameters.get(parameter.name)
        problem = None if declared is None else _problem(parameter.name, parameter.value, declared)
        if problem:
            return SetParametersResult(successful=False, reason=f"{parameter.name}: {problem}")
    return SetParametersResult(successful=True)


def reject_unknown_parameters(node: Node) -> None:
    """Raise ParameterError for a parameter given to ``node`` that it does not declare.

    Raises:
        ParameterError: naming the parameter and the closest declared name.
    """
    overrides = given_overrides(node)
    declared = [n for n in node.get_parameters_by_prefix("") if n not in ROS_OWN_PARAMETERS]
    for name in overrides:
        if node.has_parameter(name):
            continue
        closest = difflib.get_close_matches(name, declared, n=1)
        hint = f" (did you mean {closest[0]!r}?)" if closest else ""
        raise ParameterError(node.get_name(), f"unknown parameter {name!r}{hint}")


def _type_name(parameter: NodeParameter) -> str:
    if parameter.is_number_or_word:
        return "double|string"
    names = {bool: "bool", int: "integer", float: "double"}
    name = names.get(parameter.item_kind, "string")
    return f"{name}[]" if parameter.is_list else name


def _default_text(value: Any) -> str:  # noqa: ANN401 (any parameter value)
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, list):
        return "[" + ", ".join(_default_text(v) for v in value) + "]"
    return str(value) if value != "" else '""'


def allowed_values(parameter: NodeParameter) -> str:
    """What a parameter may be set to, in words: its choices, its range, or both."""
    spec = parameter.spec
    words = "|".join(spec.choices)
    span = (
        f"[{_number(spec.low)}, {_number(spec.high)}]"
        if math.isfinite(spec.low) and math.isfinite(spec.high)
        else ""
    )
    if parameter.is_number_or_word:
        return f"{span}|{words}"
    return words or span


def parameter_table(parameters: dict[str, NodeParameter]) -> str:
    """The declared parameters as aligned text: name, type, default, unit, range or
    choices, meaning (read-only marked), one line each.
    """
    rows = [("name", "type", "default", "unit", "range", "meaning")]
    for name, parameter in parameters.items():
        meaning = parameter.spec.description + (" (read-only)" if parameter.spec.read_only else "")
        rows.append(
            (
                name,
                _type_name(parameter),
                _default_text(parameter.default),
                parameter.spec.unit,
                allowed_values(parameter),
                meaning,
            )
        )
    widths = [max(len(row[k]) for row in rows) for k in range(5)]
    return "\n".join(
        "  ".join(cell.ljust(width) for cell, width in zip(row[:5], widths, strict=True))
        + "  "
        + row[5]
        for row in rows
    )
