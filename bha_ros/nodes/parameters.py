"""Node parameters from one table: declared with full descriptors, unknown overrides
refused, run-time changes checked as a whole batch before any of it is applied."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from bha_ros.errors import BhaError, closest_name
from bha_ros.nodes.ros_args import ParamSources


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


def use_sources(sources: ParamSources) -> None:
    """Tell `declare_all` where this process's parameters came from (run_node does), so an
    error names the params file or `-p` argument that holds the bad value."""
    global _SOURCES
    _SOURCES = sources


_SOURCES = ParamSources()


def declare_all(node: Node, specs: tuple[ParamSpec, ...], later: tuple[ParamSpec, ...] = ()) -> dict[str, Any]:
    """Declare every parameter of `specs` on `node` and return their values by name;
    `later` are parameters the node declares in a later call (not unknown, not declared).

    Raises:
        BhaError: a params file or `-p` names a parameter the node does not have (the
            message names the file or argument, the node, the key and the closest valid
            name), or a value is out of range, of the wrong type, or not an allowed choice.
    """
    fqn = node.get_fully_qualified_name()
    _refuse_unknown(node, fqn, specs + later)
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except InvalidParameterTypeException:
            given = _override(node, spec)
            raise BhaError(f"{_where(fqn, spec.name)}node {fqn}, parameter {spec.name}: must be "
                           f"{_kind(spec.default)}, got {given!r}") from None
        except InvalidParameterValueException:
            given = _override(node, spec)
            raise BhaError(f"{_where(fqn, spec.name)}node {fqn}, parameter {spec.name}: {given!r} is not "
                           f"allowed; allowed: {_range(spec)}") from None
        value = param.value
        if spec.choices and value not in spec.choices:
            raise BhaError(f"{_where(fqn, spec.name)}node {fqn}, parameter {spec.name}: {value!r} is not "
                           f"allowed; allowed: {', '.join(spec.choices)}")
        values[spec.name] = value
    return values


def on_change(node: Node, specs: tuple[ParamSpec, ...], values: dict[str, Any],
              apply: Callable[[dict[str, Any]], None],
              check: Callable[[dict[str, Any]], str | None] | None = None) -> None:
    """Let the writable parameters of `specs` change at run time, one whole batch at a time.

    A batch (what one `ros2 param set` or one set_parameters_atomically call carries) is
    checked in full before any of it is applied: rclpy checks ranges and read-only flags,
    this checks the choices and `check(proposed)` (all values as they would be; it returns
    why the batch is refused, or None). Only once rclpy has stored the batch are `values`
    updated and `apply(changed)` called, so a refused batch leaves the node as it was.
    """
    by_name = {s.name: s for s in specs}

    def validate(params: list[Parameter]) -> SetParametersResult:
        changed = {p.name: p.value for p in params if p.name in by_name}
        for name, value in changed.items():
            choices = by_name[name].choices
            if choices and value not in choices:
                return SetParametersResult(successful=False,
                                           reason=f"{name}: {value!r} is not allowed; allowed: {', '.join(choices)}")
        reason = check({**values, **changed}) if check is not None else None
        return SetParametersResult(successful=reason is None, reason=reason or "")

    def commit(params: list[Parameter]) -> None:
        changed = {p.name: p.value for p in params if p.name in by_name}
        if changed:
            values.update(changed)
            apply(changed)

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(commit)


def _refuse_unknown(node: Node, fqn: str, specs: tuple[ParamSpec, ...]) -> None:
    # rclpy keeps the overrides meant for this node (params files, -p, constructor) in
    # _parameter_overrides and silently ignores those never declared: refuse them instead.
    valid = {s.name for s in specs} | set(node._parameters)
    unknown = sorted(set(node._parameter_overrides) - valid)
    if not unknown:
        return
    name = unknown[0]
    guess = closest_name(name, valid)
    hint = f"did you mean {guess!r}?" if guess else f"valid: {', '.join(sorted(valid))}"
    raise BhaError(f"{_where(fqn, name)}node {fqn} has no parameter {name!r} ({hint})")


def _override(node: Node, spec: ParamSpec) -> Any:
    """The value given for `spec` from outside (what made its declaration fail)."""
    given = node._parameter_overrides.get(spec.name)
    return spec.default if given is None else given.value


def _where(fqn: str, name: str) -> str:
    origin = _SOURCES.origin(fqn, name)
    return f"{origin}: " if origin else ""


def _kind(default: Any) -> str:
    if isinstance(default, bool):
        return "true or false"
    if isinstance(default, int):
        return "an integer"
    if isinstance(default, float):
        return "a number with a decimal point (e.g. 1.0)"
    if isinstance(default, str):
        return "a string"
    return "a list of strings" if isinstance(default, list) else type(default).__name__


def _range(spec: ParamSpec) -> str:
    lo = "" if spec.minimum is None else f"{spec.minimum:g}"
    hi = "" if spec.maximum is None else f"{spec.maximum:g}"
    return f"{lo} .. {hi}"
