"""Declaring ROS parameters from ParameterSpecs, and reading them back typed."""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.physics.parameters import (
    ModelParameters,
    ParameterSpec,
    parameter_spec,
)

__all__ = [
    "NodeParameter",
    "ParameterValue",
    "declare_model_parameters",
    "declare_node_parameters",
    "declare_spec",
    "descriptor",
    "node_parameter",
]

ParameterValue = float | int | str | bool | enum.Enum | list[float] | list[int] | list[str]


@dataclasses.dataclass(frozen=True)
class NodeParameter:
    """A node's parameter: its default, what it means, and whether it is fixed at start-up."""

    default: ParameterValue
    spec: ParameterSpec
    read_only: bool = False


def descriptor(
    spec: ParameterSpec, *, read_only: bool = False, integer: bool = False
) -> ParameterDescriptor:
    """ParameterDescriptor with the unit in the description and the closed range, if any
    (an integer range for an ``integer`` parameter).
    """
    unit = f" [{spec.unit}]" if spec.unit else ""
    result = ParameterDescriptor(description=f"{spec.description}{unit}", read_only=read_only)
    if spec.choices:
        result.additional_constraints = f"one of: {', '.join(spec.choices)}"
    if math.isfinite(spec.low) and math.isfinite(spec.high) and integer:
        result.integer_range = [
            IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)
        ]
    elif math.isfinite(spec.low) and math.isfinite(spec.high):
        result.floating_point_range = [
            FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)
        ]
    return result


def declare_spec(
    node: Node,
    name: str,
    default: ParameterValue,
    spec: ParameterSpec,
    *,
    read_only: bool = False,
) -> Parameter[Any]:
    """Declare one parameter; enum defaults are declared as their string value."""
    value = default.value if isinstance(default, enum.Enum) else default
    integer = isinstance(value, int) and not isinstance(value, bool)
    return node.declare_parameter(
        name, value, descriptor(spec, read_only=read_only, integer=integer)
    )


def declare_model_parameters(node: Node, defaults: ModelParameters) -> None:
    """Declare one parameter per field of :class:`ModelParameters`, defaulting to ``defaults``."""
    for field in dataclasses.fields(defaults):
        declare_spec(node, field.name, getattr(defaults, field.name), parameter_spec(field))


def declare_node_parameters(node: Node, parameters: dict[str, NodeParameter]) -> None:
    """Declare each of ``parameters`` on ``node``."""
    for name, parameter in parameters.items():
        declare_spec(node, name, parameter.default, parameter.spec, read_only=parameter.read_only)


def node_parameter(
    default: ParameterValue,
    description: str,
    unit: str = "",
    low: float = -math.inf,
    high: float = math.inf,
    *,
    choices: tuple[str, ...] = (),
    read_only: bool = False,
) -> NodeParameter:
    """A :class:`NodeParameter` from its default, meaning, unit and closed range [low, high]."""
    spec = ParameterSpec(description=description, unit=unit, low=low, high=high, choices=choices)
    return NodeParameter(default, spec, read_only=read_only)
