"""Bind a :class:`~wmr_common.parameters.ParameterTable` to an rclpy node (imports rclpy).

:class:`ParameterBinder` declares every parameter of the table with its descriptor (type,
description with the unit, range or choices, read-only), checks the start-up values against
the specs and the table as a whole (raising :class:`~wmr_common.errors.StartupError` with one
sentence), and then validates every change in the node's set-parameters callback: rclpy checks
the type, read-only and the range (with a relative tolerance of 1e-6), the binder the exact
range, the choices and the combination, and refuses with the reason. ``values`` holds the
validated values in force, so a node reads them without a service round trip; ``on_change`` is
told which ones changed. A node whose change needs work that can fail (the planner loads and
prepares a new map) passes ``admit``: it is called with the complete new set of values and the
changes once they passed every check, and may refuse with a reason (the work it did is the
node's to keep until ``on_change``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from wmr_common.errors import StartupError
from wmr_common.parameters import ParameterSpec, ParameterTable

__all__ = ['ParameterBinder', 'descriptor']

_TYPES = {
    'bool': (ParameterType.PARAMETER_BOOL, Parameter.Type.BOOL),
    'integer': (ParameterType.PARAMETER_INTEGER, Parameter.Type.INTEGER),
    'double': (ParameterType.PARAMETER_DOUBLE, Parameter.Type.DOUBLE),
    'string': (ParameterType.PARAMETER_STRING, Parameter.Type.STRING),
    'string_array': (ParameterType.PARAMETER_STRING_ARRAY, Parameter.Type.STRING_ARRAY),
}


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of a spec (what ``ros2 param describe`` shows)."""
    text = f'{spec.description} [{spec.unit}]' if spec.unit else spec.description
    result = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind][0], description=text,
                                 read_only=spec.read_only)
    if spec.kind == 'double':
        result.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'integer' and spec.low is not None:
        result.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                             step=0)]
    if spec.choices:
        result.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    elif spec.open_low or spec.open_high:
        result.additional_constraints = f'in {spec.range_text()}'
    return result


def _value(spec: ParameterSpec, parameter: Parameter) -> Any:
    """A parameter's value as the spec types it (string arrays as tuples, unset as ())."""
    value = parameter.value
    if spec.kind == 'string_array':
        return tuple(value) if value is not None else ()
    return value


class ParameterBinder:
    """Declares ``table`` on ``node`` and keeps ``values``: the validated parameters in force.

    Raises:
        StartupError: a start-up value (``-p``, ``--params-file``, ``parameter_overrides``) is
            invalid, alone or in combination; the message is the reason.
    """

    def __init__(self, node: Node, table: ParameterTable,
                 on_change: Callable[[dict[str, Any]], None] | None = None,
                 admit: Callable[[dict[str, Any], dict[str, Any]], str | None] | None = None
                 ) -> None:
        self.node = node
        self.table = table
        self.on_change = on_change
        self.admit = admit
        self.values: dict[str, Any] = self._declare()
        reason = table.check(self.values)
        if reason is not None:
            raise StartupError(reason)
        node.add_on_set_parameters_callback(self.parameters_callback)
        node.add_post_set_parameters_callback(self.parameters_applied_callback)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def _declare(self) -> dict[str, Any]:
        # rclpy keeps the start-up values (-p, --params-file, parameter_overrides) in
        # Node._parameter_overrides; checking them against the spec first gives the spec's
        # reason (exact bounds, the unit) instead of rclpy's exception text.
        overrides = getattr(self.node, '_parameter_overrides', {})
        values = {}
        for spec in self.table:
            override = overrides.get(spec.name)
            if override is not None and override.type_ != Parameter.Type.NOT_SET:
                reason = spec.check(override.value)
                if reason is not None:
                    raise StartupError(reason)
            default = _TYPES[spec.kind][1] if spec.unset else _rclpy_value(spec.default)
            try:
                parameter = self.node.declare_parameter(spec.name, default, descriptor(spec))
            except ParameterException as error:
                raise StartupError(f'{spec.name}: {error}') from None
            values[spec.name] = _value(spec, parameter)
        return values

    def parameters_callback(self, parameters: list[Parameter]) -> SetParametersResult:
        """Refuse a change, with the reason, unless every value and the whole set are valid."""
        changes = {p.name: _value(self.table[p.name], p) for p in parameters
                   if p.name in self.table}
        reason = self.table.check_changes(self.values, changes) if changes else None
        if reason is None and changes and self.admit is not None:
            reason = self.admit({**self.values, **changes}, changes)
        return SetParametersResult(successful=reason is None, reason=reason or '')

    def parameters_applied_callback(self, parameters: list[Parameter]) -> None:
        changes = {p.name: _value(self.table[p.name], p) for p in parameters
                   if p.name in self.table}
        if not changes:
            return
        self.values.update(changes)
        if self.on_change is not None:
            self.on_change(changes)


def _rclpy_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value
