"""Geometry, motor and timing parameters of the simulated robot: the one place they live.

The thesis robot (section 3.1, appendix A) is ``THESIS_ROBOT``. Every other module, node,
script and the param file ``config/thesis_robot.yaml`` take their defaults from here (a test
checks the YAML against this dataclass).

Units are SI throughout: wheel rim speeds in [m/s], wheel angular speeds in [rad/s].

The thesis gives no wheel radius and no wheel separation; ``wheel_separation`` and
``wheel_radius`` are calibrated by wmr_control against the thesis's reported turning behaviour
(see docs/thesis-notes.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

__all__ = [
    'MOTOR_MODELS',
    'PHYSICS_STEP',
    'CLOCK_PERIOD',
    'RobotParams',
    'THESIS_ROBOT',
]

MOTOR_MODELS = ('first_order', 'second_order')

PHYSICS_STEP = 1e-3  # [s] fixed integration step of motors and kinematics
CLOCK_PERIOD = 0.01  # [s] sim-time tick of the node graph (robot publishes /clock per tick)


@dataclass(frozen=True)
class RobotParams:
    """A differential-drive robot with two identical DC-motor wheels (eq. 3.9, 3.25-3.28)."""

    # geometry (no value in the thesis; calibrated by wmr_control)
    wheel_separation: float = 0.5  # [m] L, distance between the two wheels (eq. 3.3)
    wheel_radius: float = 0.1  # [m] r, nominal radius of each wheel

    # driver (speed saturation, fig. 3.14; voltage saturation, off by default)
    max_wheel_speed: float = 6.0  # [m/s] wheel rim speed limit, fig. 3.14
    max_voltage: float = math.inf  # [V] armature voltage limit of the driver; inf = no limit

    # motor model: 'first_order' is eq. 3.28, 'second_order' is eq. 3.25
    motor_model: str = 'first_order'
    motor_gain: float = 0.05  # [rad/s per V] K_m of eq. 3.27/3.28
    motor_time_constant: float = 0.00125  # [s] tau of eq. 3.27/3.28

    # armature model of eq. 3.25, parameters stated on thesis line 459
    armature_resistance: float = 11.2  # [ohm] R_a
    armature_inductance: float = 0.1215  # [H] L_a
    rotor_inertia: float = 0.02215  # [kg m^2] J
    viscous_friction: float = 0.002953  # [N m s/rad] c
    torque_constant: float = 1.28  # [N m/A] K_ma
    back_emf_constant: float = 1.28  # [V s/rad] K_b

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name == 'motor_model':
                if value not in MOTOR_MODELS:
                    raise ValueError(f"motor_model must be one of {MOTOR_MODELS}, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{item.name} must be a number, got {value!r}')
            if math.isnan(value) or value <= 0.0:
                raise ValueError(f'{item.name} must be > 0, got {value!r}')
            if math.isinf(value) and item.name != 'max_voltage':
                raise ValueError(f'{item.name} must be finite, got {value!r}')

    @property
    def dc_gain(self) -> float:
        """Steady-state wheel angular speed per armature volt [rad/s per V] of the motor model."""
        if self.motor_model == 'first_order':
            return self.motor_gain  # eq. 3.27
        # eq. 3.25 at s = 0: K_ma / (R_a c + K_b K_ma)
        return self.torque_constant / (self.armature_resistance * self.viscous_friction
                                       + self.back_emf_constant * self.torque_constant)

    def to_dict(self) -> dict[str, Any]:
        """Field name -> value, e.g. for ROS parameters or YAML."""
        return asdict(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: RobotParams | None = None
                     ) -> RobotParams:
        """``base`` (default: the thesis robot) with the known keys of ``values`` replaced.

        Unknown keys are ignored, so a node's whole parameter dictionary can be passed.
        Raises ValueError (with the field name) for a bad value.
        """
        names = {item.name for item in fields(cls)}
        changes = {key: value for key, value in values.items() if key in names}
        for key, value in changes.items():
            if key != 'motor_model' and isinstance(value, int) and not isinstance(value, bool):
                changes[key] = float(value)
        return replace(base if base is not None else cls(), **changes)


THESIS_ROBOT = RobotParams()


if __name__ == '__main__':
    for name, value in THESIS_ROBOT.to_dict().items():
        print(f'{name:22s} {value}')
    print(f'{"dc_gain":22s} {THESIS_ROBOT.dc_gain} rad/s per V')
