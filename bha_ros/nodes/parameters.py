"""Declaring node parameters from one table, each with a full ParameterDescriptor."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node

from bha_ros.errors import BhaError


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: its default, what it means (with unit), range, mutability."""

    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] | None = None


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.minimum is not None or spec.maximum is not None:
        lo = spec.minimum if spec.minimum is not None else -1e300
        hi = spec.maximum if spec.maximum is not None else 1e300
        if isinstance(spec.default, bool):
            raise ValueError(f"{spec.name}: a boolean has no range")
        if isinstance(spec.default, int):
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(min(hi, 2**62)), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if spec.choices:
        desc.additional_constraints = "one of: " + ", ".join(spec.choices)
    return desc


def declare_all(node: Node, specs: tuple[ParamSpec, ...]) -> dict[str, Any]:
    """Declare every parameter of `specs` on `node` and return their values by name.

    Raises:
        BhaError: a value (from a params file or --ros-args -p) is out of range, of the
            wrong type, or not one of the allowed choices; the message names the parameter.
    """
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except InvalidParameterValueException as exc:
            raise BhaError(f"parameter {spec.name}: {exc}") from None
        except Exception as exc:  # rclpy raises several types for a wrong parameter type
            raise BhaError(f"parameter {spec.name}: {exc}") from None
        value = param.value
        if spec.choices and value not in spec.choices:
            raise BhaError(f"parameter {spec.name}: {value!r} is not allowed; allowed: {', '.join(spec.choices)}")
        values[spec.name] = value
    return values

