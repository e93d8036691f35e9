"""cmd_vel to wheel rim speeds, as ros2_controllers' diff_drive_controller does it (no rclpy).

:class:`CmdVelDrive` is the command half of diff_drive_controller for the simulated robot:
a geometry_msgs/TwistStamped's linear.x [m/s] and angular.z [rad/s]

1. count only while fresh (``wmr_sim.command_timeout``; a zero stamp counts from receipt):
   a twist more than ``cmd_vel_timeout`` old on arrival is ignored, and once the twist in
   force is that old the base brakes to rest;
2. are limited channel by channel (``wmr_sim.speed_limiter``: velocity, acceleration, jerk),
   each against the commands limited before it, ``dt`` apart by their stamps;
3. become wheel rim speeds V_L = V - omega L / 2, V_R = V + omega L / 2 (eq. 3.3, 3.5);
4. are scaled down together so that neither wheel exceeds ``max_wheel_speed`` (the driver's
   limit, fig. 3.14): one factor keeps the turning radius, as the control laws' limiter does.

The wheel command keeps the twist's stamp, so a controller answering the clock tick t with a
twist stamped t drives the motors exactly as it would with wheel speeds stamped t
(docs/architecture.md, "Timing"). Times are seconds on the robot's sim clock, passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wmr_sim.command_timeout import CommandTimeout
from wmr_sim.kinematics import wheel_speeds
from wmr_sim.speed_limiter import SpeedLimiter

__all__ = ['ChannelLimits', 'CmdVelDrive', 'WheelCommand', 'limit_wheels']

STOP = (0.0, 0.0)  # (linear [m/s], angular [rad/s])


@dataclass(frozen=True)
class ChannelLimits:
    """Symmetric limits of one cmd_vel channel; ``math.inf`` is no limit (diff_drive_controller
    writes NaN; a minimum it leaves unset is the negated maximum, as here)."""

    max_velocity: float = math.inf  # [m/s] or [rad/s]
    max_acceleration: float = math.inf  # [m/s^2] or [rad/s^2]
    max_jerk: float = math.inf  # [m/s^3] or [rad/s^3]

    def limiter(self) -> SpeedLimiter:
        def bound(value: float) -> float | None:
            return None if math.isinf(value) else value
        return SpeedLimiter(max_velocity=bound(self.max_velocity),
                            max_acceleration=bound(self.max_acceleration),
                            max_jerk=bound(self.max_jerk))


@dataclass(frozen=True)
class WheelCommand:
    """Wheel rim speeds [m/s] for the motors, stamped [ns] (0: now)."""

    left: float
    right: float
    stamp_ns: int


def limit_wheels(left: float, right: float, max_wheel_speed: float) -> tuple[float, float]:
    """Both wheels scaled by one factor so that neither exceeds ``max_wheel_speed`` [m/s]."""
    fastest = max(abs(left), abs(right))
    if fastest <= max_wheel_speed:
        return left, right
    scale = max_wheel_speed / fastest
    return left * scale, right * scale


class CmdVelDrive:
    """Turns twists into wheel commands with diff_drive_controller's timeout and limits.

    Args:
        wheel_separation: [m] L of eq. 3.3.
        max_wheel_speed: [m/s] neither wheel is commanded faster.
        cmd_vel_timeout: [s] a twist older than this (by its stamp) is a stop.
        period: [s] the spacing assumed where two stamps do not give one (the first twist
            after rest, a twist stamped like the one before): the robot's clock tick.
        linear, angular: limits of linear.x and angular.z.

    Raises:
        ValueError: a non-positive separation, speed or timeout, or an invalid limit.
    """

    def __init__(self, wheel_separation: float, max_wheel_speed: float,
                 cmd_vel_timeout: float, period: float,
                 linear: ChannelLimits = ChannelLimits(),
                 angular: ChannelLimits = ChannelLimits()) -> None:
        for name, value in (('wheel_separation', wheel_separation),
                            ('max_wheel_speed', max_wheel_speed), ('period', period)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a positive number, got {value}')
        self.wheel_separation = wheel_separation
        self.max_wheel_speed = max_wheel_speed
        self.period = period
        self.timeout: CommandTimeout[tuple[float, float]] = CommandTimeout(cmd_vel_timeout, STOP)
        self.linear = linear.limiter()
        self.angular = angular.limiter()
        self._last_stamp: float | None = None  # [s] of the last twist limited
        self._moving = False  # the last wheel command sent was not a stop

    def received(self, linear: float, angular: float, stamp: float, now: float
                 ) -> WheelCommand | None:
        """The wheel command for a twist stamped ``stamp`` [s] (0: unstamped) that arrived at
        ``now`` [s]; None if it is older than the timeout already (diff_drive_controller
        ignores it: the command in force stays).

        Raises:
            ValueError: a value is not finite.
        """
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise ValueError(f'cmd_vel must be finite, got linear.x={linear}, '
                             f'angular.z={angular}')
        if stamp != 0.0 and now - stamp > self.timeout.timeout:
            return None
        self.timeout.received((linear, angular), stamp, now)
        effective = now if stamp == 0.0 else stamp
        dt = effective - self._last_stamp if self._last_stamp is not None else 0.0
        self._last_stamp = effective
        return self._command(linear, angular, dt if dt > 0.0 else self.period,
                             round(stamp * 1e9))

    def expired(self, now: float) -> WheelCommand | None:
        """Once the twist in force is older than the timeout: the brake, one command per call
        (the robot calls this every tick, ``period`` apart) until the base is at rest, each
        limited like a twist of zero (diff_drive_controller brakes through its limiters);
        None while the twist is fresh or the base is at rest."""
        if not self._moving or not self.timeout.expired(now):
            return None
        self._last_stamp = now
        return self._command(0.0, 0.0, self.period, round(now * 1e9))

    def _command(self, linear: float, angular: float, dt: float, stamp_ns: int) -> WheelCommand:
        linear = self.linear.step(linear, dt)
        angular = self.angular.step(angular, dt)
        left, right = wheel_speeds(linear, angular, self.wheel_separation)  # eq. 3.3, 3.5
        left, right = limit_wheels(left, right, self.max_wheel_speed)
        self._moving = (left, right) != (0.0, 0.0)
        return WheelCommand(left, right, stamp_ns)
