"""The robot node's pacing and wheel odometry as plain classes (no rclpy, no clock read here).

- :class:`Pacer`: when sim time may reach t on the wall clock, at ``real_time_factor``; a graph
  that falls more than ``max_lag`` behind restarts the pacing instead of bursting to catch up.
- :class:`WheelOdometry`: the wheels' reported angles per tick and the pose integrated from
  them, one exact arc per tick from the angle increments (eq. 3.9, as diff_drive_controller's
  odometry does from encoders); a wheel that rolls further in one tick than twice the speed
  limit allows is a restarted motor: its new angle is taken up without motion.

``wmr_sim.robot_node`` feeds them its callbacks and the monotonic wall clock (seconds).
"""

from __future__ import annotations

from wmr_common.stamps import NS
from wmr_sim.kinematics import Pose, integrate_arc

__all__ = ['MAX_LAG', 'Pacer', 'SIDES', 'WheelOdometry']

MAX_LAG = 0.2  # [s] wall time behind schedule after which pacing restarts instead of catching up
SIDES = ('left', 'right')


class Pacer:
    """Maps sim time [ns] to the wall time [s, monotonic] at which it is due."""

    def __init__(self, real_time_factor: float, max_lag: float = MAX_LAG) -> None:
        self.real_time_factor = real_time_factor  # sim s per wall s; 0 = as fast as possible
        self.max_lag = max_lag
        self.wall_origin = 0.0
        self.sim_origin_ns = 0

    def restart(self, wall: float, sim_ns: int) -> None:
        """Pace from here: ``sim_ns`` is due at ``wall``."""
        self.wall_origin, self.sim_origin_ns = wall, sim_ns

    def deadline(self, sim_ns: int, wall: float) -> float:
        """Wall time at which sim time may reach ``sim_ns`` (0.0 when unpaced), given that it
        is ``wall`` now; restarts the pacing when that is more than ``max_lag`` ago."""
        if self.real_time_factor <= 0.0:
            return 0.0
        due = self.wall_origin + (sim_ns - self.sim_origin_ns) / NS / self.real_time_factor
        if wall - due > self.max_lag:  # cannot keep up: do not burst to catch up
            self.restart(wall, sim_ns)
            return self.wall_origin
        return due


class WheelOdometry:
    """The pose of the robot from its two wheels' reports, tick by tick.

    Reports are (stamp [ns], angle [rad], angular speed [rad/s]) per side; ``advance`` moves
    the pose from the last tick to the one both wheels reported.
    """

    def __init__(self, pose: Pose, wheel_separation: float, wheel_radius: float,
                 max_wheel_speed: float) -> None:
        self.pose = pose  # (x [m], y [m], theta [rad]) at time_ns
        self.time_ns = 0
        self.wheel_separation = wheel_separation  # [m]
        self.wheel_radius = wheel_radius  # [m]
        self.max_wheel_speed = max_wheel_speed  # [m/s] the jump check's limit
        self.angles = {side: 0.0 for side in SIDES}  # [rad] at time_ns
        self.omegas = {side: 0.0 for side in SIDES}  # [rad/s] at time_ns
        self.reports: dict[str, tuple[int, float, float]] = {}  # side -> (stamp, angle, omega)

    def report(self, side: str, stamp_ns: int, angle: float, omega: float) -> None:
        self.reports[side] = (stamp_ns, angle, omega)

    def reported(self, stamp_ns: int) -> bool:
        """Whether both wheels reported ``stamp_ns``."""
        return all(self.reports.get(side, (None,))[0] == stamp_ns for side in SIDES)

    def missing(self, stamp_ns: int) -> list[str]:
        """The wheels that have not reported ``stamp_ns``, with their last stamp [s]."""
        return [f'{side} (last stamp '
                f'{self.reports[side][0] / NS if side in self.reports else "none"})'
                for side in SIDES if self.reports.get(side, (None,))[0] != stamp_ns]

    def advance(self, target_ns: int) -> list[tuple[str, float]]:
        """Integrate the arc to ``target_ns`` from both wheels' reports of it.

        Returns the (side, angle increment [rad]) of wheels taken as restarted (no motion).
        """
        dt = (target_ns - self.time_ns) / NS
        jumps: list[tuple[str, float]] = []
        left = self._travel('left', dt, jumps)
        right = self._travel('right', dt, jumps)
        self.pose = integrate_arc(self.pose, left, right, self.wheel_separation)
        self.time_ns = target_ns
        return jumps

    def _travel(self, side: str, dt: float, jumps: list[tuple[str, float]]) -> float:
        """Distance [m] the wheel rolled since the last tick, from its angle increment."""
        _, angle, omega = self.reports[side]
        increment = angle - self.angles[side]
        limit = 2.0 * self.max_wheel_speed / self.wheel_radius * dt + 1e-9
        if abs(increment) > limit:  # a motor restarted: take up its new angle, no motion
            jumps.append((side, increment))
            increment = 0.0
        self.angles[side], self.omegas[side] = angle, omega
        return self.wheel_radius * increment

    def wheel_speeds(self) -> tuple[float, float]:
        """Measured (left, right) rim speeds [m/s] at time_ns."""
        return (self.wheel_radius * self.omegas['left'],
                self.wheel_radius * self.omegas['right'])
