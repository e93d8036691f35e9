"""Velocity, acceleration and jerk limits on one commanded speed (a cmd_vel channel).

The shape of ros2_controllers' diff_drive_controller ``SpeedLimiter``: one limiter per channel
(linear.x in [m/s], angular.z in [rad/s]), each limit optional, applied jerk first, then
acceleration, then velocity, each relative to the previous two commands sent. A limit given as
``None`` is off; a minimum left ``None`` beside a maximum is the negated maximum.

Jerk is bounded as its definition gives it for commands ``dt`` apart: the acceleration
(v - v0) / dt may differ from the previous one (v0 - v1) / dt by at most jerk * dt, so
|(v - v0) - (v0 - v1)| <= jerk * dt**2. (diff_drive_controller bounds it by 2 * jerk * dt**2,
which admits twice the stated jerk.)
"""

from __future__ import annotations

import math

__all__ = ['SpeedLimiter']


def _clamp(value: float, low: float, high: float) -> float:
    return min(max(value, low), high)


def _bounds(name: str, minimum: float | None,
            maximum: float | None) -> tuple[float, float] | None:
    if maximum is None:
        if minimum is not None:
            raise ValueError(f'min_{name} is given without max_{name}')
        return None
    low = -maximum if minimum is None else minimum
    for label, value in ((f'max_{name}', maximum), (f'min_{name}', low)):
        if not math.isfinite(value):
            raise ValueError(f'{label} must be finite, got {value}')
    if low > maximum:
        raise ValueError(f'min_{name} ({low}) is above max_{name} ({maximum})')
    return low, maximum


class SpeedLimiter:
    """Limits for one speed channel; every limit is optional (``None``: off).

    Args:
        max_velocity, min_velocity: [unit] bounds on the command (e.g. [m/s] for linear.x).
        max_acceleration, min_acceleration: [unit/s] bounds on its change per second.
        max_jerk, min_jerk: [unit/s^2] bounds on the change of that acceleration per second.

    Raises:
        ValueError: a bound is not finite, a minimum is above its maximum, or a minimum is
            given without its maximum.
    """

    def __init__(self, *, max_velocity: float | None = None, min_velocity: float | None = None,
                 max_acceleration: float | None = None, min_acceleration: float | None = None,
                 max_jerk: float | None = None, min_jerk: float | None = None) -> None:
        self.velocity = _bounds('velocity', min_velocity, max_velocity)
        self.acceleration = _bounds('acceleration', min_acceleration, max_acceleration)
        self.jerk = _bounds('jerk', min_jerk, max_jerk)
        self._previous = 0.0  # the last command returned by step()
        self._before_previous = 0.0  # the one before it

    def limit(self, velocity: float, previous: float, before_previous: float,
              dt: float) -> float:
        """``velocity`` limited, given the two commands sent before it, ``dt`` [s] apart.

        Raises:
            ValueError: a value is not finite, or ``dt`` is not positive while acceleration or
                jerk is limited.
        """
        for label, value in (('velocity', velocity), ('previous', previous),
                             ('before_previous', before_previous)):
            if not math.isfinite(value):
                raise ValueError(f'{label} command must be finite, got {value}')
        if (self.acceleration or self.jerk) and not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a positive number of seconds, got {dt}')
        if self.jerk is not None:
            change, previous_change = velocity - previous, previous - before_previous
            low, high = self.jerk
            velocity = previous + previous_change + _clamp(
                change - previous_change, low * dt * dt, high * dt * dt)
        if self.acceleration is not None:
            low, high = self.acceleration
            velocity = previous + _clamp(velocity - previous, low * dt, high * dt)
        if self.velocity is not None:
            velocity = _clamp(velocity, *self.velocity)
        return velocity

    def step(self, velocity: float, dt: float) -> float:
        """Limit ``velocity`` against the commands this limiter returned before, and keep it."""
        limited = self.limit(velocity, self._previous, self._before_previous, dt)
        self._before_previous, self._previous = self._previous, limited
        return limited

    def reset(self, velocity: float = 0.0) -> None:
        """Forget the history: the base is at ``velocity`` and not accelerating."""
        self._previous = self._before_previous = float(velocity)
