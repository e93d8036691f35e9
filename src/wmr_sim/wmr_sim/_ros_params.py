"""ROS parameter declaration shared by the motor and robot nodes (imports rclpy; not a core).

Each parameter is declared once with a description (units included), a range or a list of
choices, and read-only where a change at run time would make the simulation inconsistent.
The robot's physical parameters take their defaults from ``wmr_sim.params.THESIS_ROBOT``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from wmr_sim.params import CLOCK_PERIOD, MOTOR_MODELS, PHYSICS_STEP, THESIS_ROBOT, RobotParams

__all__ = ['ParameterSpec', 'ROBOT_SPECS', 'check_parameter', 'declare_parameters',
           'rejection', 'validate']


@dataclass(frozen=True)
class ParameterSpec:
    """How one parameter is declared: default, description, range or choices, read-only."""

    default: Any
    description: str
    low: float | None = None  # inclusive
    high: float | None = None  # inclusive
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.low is not None:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.low), to_value=float(self.high), step=0.0)]
        if self.choices:
            descriptor.additional_constraints = 'one of: ' + ', '.join(self.choices)
        return descriptor


def _robot_spec(name: str, description: str, low: float, high: float,
                read_only: bool = True) -> ParameterSpec:
    return ParameterSpec(getattr(THESIS_ROBOT, name), description, low, high, read_only=read_only)


ROBOT_SPECS: dict[str, ParameterSpec] = {
    'wheel_separation': _robot_spec(
        'wheel_separation', 'distance between the two wheels, L of eq. 3.3 [m]', 1e-3, 100.0),
    'wheel_radius': _robot_spec('wheel_radius', 'nominal wheel radius r [m]', 1e-4, 10.0),
    'max_wheel_speed': _robot_spec(
        'max_wheel_speed', 'wheel rim speed limit of the driver, fig. 3.14 [m/s]', 1e-3, 1e3,
        read_only=False),
    'max_voltage': _robot_spec(
        'max_voltage', 'armature voltage limit of the driver [V] (.inf: no limit)', 1e-3,
        math.inf, read_only=False),
    'motor_model': ParameterSpec(
        THESIS_ROBOT.motor_model,
        'first_order: eq. 3.28 (motor_gain, motor_time_constant); second_order: eq. 3.25 '
        '(armature_* and rotor parameters)', choices=MOTOR_MODELS, read_only=True),
    'motor_gain': _robot_spec('motor_gain', 'K_m of eq. 3.28 [rad/s per V]', 1e-9, 1e9),
    'motor_time_constant': _robot_spec(
        'motor_time_constant', 'tau of eq. 3.28 [s]', 1e-7, 1e3),
    'armature_resistance': _robot_spec(
        'armature_resistance', 'R_a of eq. 3.25 [ohm]', 1e-9, 1e9),
    'armature_inductance': _robot_spec(
        'armature_inductance', 'L_a of eq. 3.25 [H]', 1e-12, 1e6),
    'rotor_inertia': _robot_spec('rotor_inertia', 'J of eq. 3.25 [kg m^2]', 1e-12, 1e6),
    'viscous_friction': _robot_spec('viscous_friction', 'c of eq. 3.25 [N m s/rad]', 1e-12, 1e6),
    'torque_constant': _robot_spec('torque_constant', 'K_ma of eq. 3.25 [N m/A]', 1e-9, 1e6),
    'back_emf_constant': _robot_spec('back_emf_constant', 'K_b of eq. 3.25 [V s/rad]', 1e-9, 1e6),
    'physics_step': ParameterSpec(
        PHYSICS_STEP, 'integration step of the motor [s]; clock_period must be a multiple',
        1e-6, 1.0, read_only=True),
    'clock_period': ParameterSpec(
        CLOCK_PERIOD, 'sim-time tick of the graph: /clock advances by this much [s]',
        1e-4, 10.0, read_only=True),
}


def check_parameter(spec: ParameterSpec, name: str, value: Any) -> str | None:
    """The reason ``value`` is not acceptable for ``name``, or None if it is."""
    if spec.choices:
        if value not in spec.choices:
            return f"{name} must be one of {', '.join(spec.choices)}; got {value!r}"
        return None
    # rclpy has already rejected a wrong type, NaN and a value clearly out of range, but it
    # accepts values within a relative 1e-6 beyond either end (Node.PARAM_REL_TOL): not here
    if spec.low is not None and not spec.low <= value <= spec.high:
        return f'{name} must be in [{spec.low}, {spec.high}]; got {value!r}'
    return None


def declare_parameters(node: Node, specs: Mapping[str, ParameterSpec]) -> dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node`` and return their values."""
    node.declare_parameters('', [(name, spec.default, spec.descriptor())
                                 for name, spec in specs.items()])
    return {name: node.get_parameter(name).value for name in specs}


def rejection(specs: Mapping[str, ParameterSpec], current: Mapping[str, Any],
              parameters: Iterable[Parameter]) -> str | None:
    """Why a set of parameter changes must be rejected (None: accept).

    Checks each value against its spec, then the combination as a RobotParams.
    """
    merged = dict(current)
    for parameter in parameters:
        spec = specs.get(parameter.name)
        if spec is None:
            continue
        reason = check_parameter(spec, parameter.name, parameter.value)
        if reason:
            return reason
        merged[parameter.name] = parameter.value
    try:
        RobotParams.from_mapping(merged)
    except ValueError as error:
        return str(error)
    return None


def validate(node: Node, specs: Mapping[str, ParameterSpec],
             parameters: Iterable[Parameter]) -> SetParametersResult:
    """The on-set-parameters answer for ``node``: ``rejection`` against its current values."""
    current = {name: node.get_parameter(name).value for name in specs if node.has_parameter(name)}
    reason = rejection(specs, current, parameters)
    return SetParametersResult(successful=reason is None, reason=reason or '')
