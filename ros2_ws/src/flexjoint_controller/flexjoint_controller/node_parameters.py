"""Declare a node's parameters from a flexjoint_core.parameters table, once each, and validate them.

Every ParamSpec becomes one read-only ROS parameter with a ParameterDescriptor: its description (with the
unit), what is accepted (`additional_constraints`), and a FloatingPointRange / IntegerRange for a scalar
number with bounds (rclpy checks ranges only for scalars). The declared values then go through
`parameters.validate`, the one authority, into the core's {name: value} config.

A value refused by rclpy (wrong type, out of range) or by `validate` raises the core's one-line
`ConfigError` naming the parameter and what is accepted; `exit_on_config_error` turns that into one line
on stderr and exit status 2.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from flexjoint_core import parameters
from flexjoint_core.exceptions import ConfigError

CONFIG_ERROR_EXIT_STATUS = 2
_INT64_MAX = 2**63 - 1


def descriptor(spec: parameters.ParamSpec) -> ParameterDescriptor:
    """ParameterDescriptor of one ParamSpec (type inferred by rclpy from the default)."""
    d = ParameterDescriptor(
        name=spec.name,
        description=spec.description,
        additional_constraints=f"accepted: {spec.accepted}",
        read_only=spec.read_only,
    )
    has_bounds = spec.lo is not None or spec.hi is not None
    if isinstance(spec.default, bool) or not has_bounds:
        return d
    if isinstance(spec.default, int):
        d.integer_range = [
            IntegerRange(
                from_value=int(spec.lo) if spec.lo is not None else -_INT64_MAX,
                to_value=int(spec.hi) if spec.hi is not None else _INT64_MAX,
                step=1,
            )
        ]
    elif isinstance(spec.default, float) and not spec.allow_nan:  # NaN is outside every range
        d.floating_point_range = [
            FloatingPointRange(
                from_value=float(spec.lo) if spec.lo is not None else -math.inf,
                to_value=float(spec.hi) if spec.hi is not None else math.inf,
                step=0.0,
            )
        ]
    return d


def _python_value(value: Any) -> Any:
    """A declared parameter's value as validate() takes it (arrays as lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


def declare_and_validate(node: Node, table: tuple[parameters.ParamSpec, ...]) -> dict[str, Any]:
    """Declare every parameter of `table` on `node` (each once) and return the validated values.

    Raises:
        ConfigError: one line naming the parameter and what is accepted.
    """
    values: dict[str, Any] = {}
    for spec in table:
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor(spec))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            # rclpy refused the override (type or range); report it in the core's terms
            given = _override_value(node, spec.name)
            accepted = spec.accepted
            if isinstance(exc, InvalidParameterTypeException) or type(given) is not type(spec.default):
                accepted += f" (a {_ros_type_name(spec.default)} parameter"
                if isinstance(spec.default, float) and isinstance(given, int):
                    accepted += f": write {given}.0, not {given}"
                accepted += ")"
            raise ConfigError(spec.name, given, accepted) from None
        values[spec.name] = _python_value(param.value)
    return parameters.validate(table, values)


def _override_value(node: Node, name: str) -> Any:
    # rclpy keeps the overrides (params file, -p, parameter_overrides) in this attribute since Foxy
    override = getattr(node, "_parameter_overrides", {}).get(name)
    return _python_value(override.value) if override is not None else "<refused>"


def _ros_type_name(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "integer"
    if isinstance(default, float):
        return "double"
    if isinstance(default, str):
        return "string"
    if isinstance(default, list) and default and isinstance(default[0], str):
        return "string array"
    return "double array"


def exit_on_config_error(node_name: str, exc: ConfigError) -> None:
    """Print `<node>: <error>` (one line) to stderr and exit with status 2."""
    print(f"{node_name}: {exc}", file=sys.stderr, flush=True)
    raise SystemExit(CONFIG_ERROR_EXIT_STATUS)
