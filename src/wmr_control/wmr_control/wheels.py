"""Wheel speed pairs and the wheel speed limiter shared by every control law."""

from __future__ import annotations

import math

from wmr_control.fuzzy import WheelSpeeds
from wmr_sim.params import THESIS_ROBOT

__all__ = ['WheelSpeeds', 'WheelSpeedLimiter', 'STOP']

STOP = WheelSpeeds(0.0, 0.0)


class WheelSpeedLimiter:
    """Limit wheel rim speeds to ``[-max_wheel_speed, max_wheel_speed]`` [m/s].

    Both wheels are scaled by one factor so that the faster one sits at the limit:
    the ratio of the wheel speeds, hence the curvature of the path the law asked for
    (eq. 3.3-3.4: R = L (V_L + V_R) / (2 (V_R - V_L))), is kept. Clipping each wheel
    separately would instead straighten the path whenever both wheels ask for more
    than the limit. ``saturated`` tells whether the last call had to scale.
    """

    def __init__(self, max_wheel_speed: float = THESIS_ROBOT.max_wheel_speed) -> None:
        if not (math.isfinite(max_wheel_speed) and max_wheel_speed > 0.0):
            raise ValueError(f'max_wheel_speed must be finite and > 0, got {max_wheel_speed}')
        self.max_wheel_speed = max_wheel_speed  # [m/s] fig. 3.14
        self.saturated = False

    def limit(self, left: float, right: float) -> WheelSpeeds:
        """The limited (left, right) pair [m/s]."""
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(f'wheel speeds must be finite, got left={left}, right={right}')
        peak = max(abs(left), abs(right))
        self.saturated = peak > self.max_wheel_speed
        if self.saturated:
            scale = self.max_wheel_speed / peak
            return WheelSpeeds(left * scale, right * scale)
        return WheelSpeeds(left, right)

