"""Declaring ROS parameters from ParameterSpecs, and reading them back typed."""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from pipe_conveyor_monitor.physics.parameters import (
    ModelParameters,
    ParameterSpec,
    parameter_spec,
)

__all__ = ["declare_model_parameters", "declare_spec", "descriptor"]


def descriptor(spec: ParameterSpec, *, read_only: bool = False) -> ParameterDescriptor:
    """ParameterDescriptor with the unit in the description and the closed range, if any."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    result = ParameterDescriptor(description=f"{spec.description}{unit}", read_only=read_only)
    if spec.choices:
        result.additional_constraints = f"one of: {', '.join(spec.choices)}"
    if math.isfinite(spec.low) and math.isfinite(spec.high):
        result.floating_point_range = [
            FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)
        ]
    return result


def declare_spec(
    node: Node,
    name: str,
    default: float | str | bool | enum.Enum,
    spec: ParameterSpec,
    *,
    read_only: bool = False,
) -> Parameter[Any]:
    """Declare one parameter; enum defaults are declared as their string value."""
    value = default.value if isinstance(default, enum.Enum) else default
    return node.declare_parameter(name, value, descriptor(spec, read_only=read_only))


def declare_model_parameters(node: Node, defaults: ModelParameters) -> None:
    """Declare one parameter per field of :class:`ModelParameters`, defaulting to ``defaults``."""
    for field in dataclasses.fields(defaults):
        declare_spec(node, field.name, getattr(defaults, field.name), parameter_spec(field))
