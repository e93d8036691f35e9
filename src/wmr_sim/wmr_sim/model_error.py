"""How a real robot differs from the model its controller, driver and odometry assume.

The batch simulator (``wmr_sim.batch.simulate(..., model_error=...)``) keeps two robots apart:

- the *nominal* one, ``RobotParams``: what the driver inverts (rim speed setpoint -> armature
  voltage, ``wmr_sim.motor.armature_voltage``) and what odometry integrates the encoder
  increments with (nominal wheel radius and wheel separation);
- the *actual* one, ``ModelError.plant(params, wheel)`` and the actual radii and separation:
  what the motors and the ground really do.

The controller then sees the odometry pose (plus encoder noise), not the true pose, and the
run is judged on the true pose. Every factor is a ratio actual / nominal, so
``ModelError()`` is the nominal robot (and ``simulate`` gives the same result as without it,
up to the odometry being integrated separately).

Which model constant a factor scales:

- ``motor_gain``: K_m of eq. 3.28 (first order) or the torque constant K_ma of eq. 3.25
  (second order; the back-emf constant K_b is left alone);
- ``motor_time_constant``: tau of eq. 3.28, or the rotor inertia J of eq. 3.25 (the
  mechanical time constant is proportional to it);
- ``payload_inertia``: inertia a payload adds, as a fraction of the wheel's own; tau (first
  order, tau = R_a J / (R_a c + K_ma K_b) is proportional to J) or J is multiplied by
  (1 + payload_inertia);
- ``odometry_noise`` [m^0.5]: each wheel's encoder travel gets zero-mean Gaussian noise of
  variance ``odometry_noise**2 * |travel|`` (the error grows with the square root of the
  distance rolled and does not depend on the physics step), drawn from ``noise_seed``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

from wmr_sim.params import RobotParams

__all__ = ['ModelError', 'NOMINAL', 'WHEELS']

WHEELS = ('left', 'right')


def _pair(name: str, value: tuple[float, float]) -> tuple[float, float]:
    try:
        left, right = (float(v) for v in value)
    except (TypeError, ValueError) as error:
        raise ValueError(f'{name} must be a (left, right) pair of ratios, got {value!r}') from error
    for v in (left, right):
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f'{name} ratios must be finite and > 0, got {value!r}')
    return left, right


@dataclass(frozen=True)
class ModelError:
    """Actual / nominal ratios of the robot's constants, and the encoder noise."""

    motor_gain: tuple[float, float] = (1.0, 1.0)  # (left, right)
    motor_time_constant: tuple[float, float] = (1.0, 1.0)  # (left, right)
    wheel_radius: tuple[float, float] = (1.0, 1.0)  # (left, right)
    wheel_separation: float = 1.0
    payload_inertia: float = 0.0  # added inertia / the wheel's own
    odometry_noise: float = 0.0  # [m^0.5]
    noise_seed: int = 0

    def __post_init__(self) -> None:
        for name in ('motor_gain', 'motor_time_constant', 'wheel_radius'):
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        if not (math.isfinite(self.wheel_separation) and self.wheel_separation > 0.0):
            raise ValueError(f'wheel_separation ratio must be finite and > 0, '
                             f'got {self.wheel_separation!r}')
        for name in ('payload_inertia', 'odometry_noise'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be finite and >= 0, got {value!r}')
        if isinstance(self.noise_seed, bool) or not isinstance(self.noise_seed, int) \
                or self.noise_seed < 0:
            raise ValueError(f'noise_seed must be an integer >= 0, got {self.noise_seed!r}')

    def plant(self, params: RobotParams, wheel: int) -> RobotParams:
        """The actual motor of ``wheel`` (0 left, 1 right) as ``RobotParams``."""
        gain = self.motor_gain[wheel]
        lag = self.motor_time_constant[wheel] * (1.0 + self.payload_inertia)
        if params.motor_model == 'first_order':
            return replace(params, motor_gain=params.motor_gain * gain,
                           motor_time_constant=params.motor_time_constant * lag)
        return replace(params, torque_constant=params.torque_constant * gain,
                       rotor_inertia=params.rotor_inertia * lag)

    def wheel_radii(self, params: RobotParams) -> tuple[float, float]:
        """Actual (left, right) wheel radii [m]."""
        return (params.wheel_radius * self.wheel_radius[0],
                params.wheel_radius * self.wheel_radius[1])

    def separation(self, params: RobotParams) -> float:
        """Actual wheel separation [m]."""
        return params.wheel_separation * self.wheel_separation

    def to_dict(self) -> dict:
        return {key: list(value) if isinstance(value, tuple) else value
                for key, value in asdict(self).items()}


NOMINAL = ModelError()
