"""Collision monitor: slow down or stop a wheel-speed command for what the laser sees ahead.

After Nav2's collision_monitor (the polygon STOP and SLOWDOWN models, ``min_points``,
``slowdown_ratio``, stopping when the sensor data is stale), on the thesis robot's wheel
speeds instead of a cmd_vel twist. The controller node keeps one :class:`CollisionMonitor`,
hands it each LaserScan's points (robot frame, ``base_link``, from
``wmr_common.geometry.scan_points``) with :meth:`scan_received` and passes every wheel command
it computes through :meth:`CollisionMonitor.filter`.

Zones are boxes in ``base_link`` on the side the robot is driving to: the sign of the
commanded forward speed V = (V_L + V_R) / 2 (eq. 3.5). Each starts at the robot's centre and
reaches ``robot_radius + distance + |V| * speed_horizon`` ahead (behind when reversing), with a
half-width of ``robot_radius + zone_margin``: the region the robot's disc sweeps when it drives
that far straight on, plus a margin. The stop zone uses ``stop_distance``, the slowdown zone
the longer ``slowdown_distance``; the horizon term keeps a fast robot's zones longer than the
ground it covers between two scans (0.6 m at 6 m/s and 10 Hz).

Actions, for the direction the command drives in:

* **STOP** (``min_points`` or more points in the stop zone): the forward part of the command
  is removed and its turning part kept, V_L, V_R -> -W, +W with W = (V_R - V_L) / 2: a disc
  turning on the spot sweeps nothing new, so the robot may turn away to get out;
* **SLOWDOWN** (``min_points`` or more in the slowdown zone): both wheels are scaled by
  ``slowdown_ratio``, which keeps the curvature the law asked for;
* **NONE**: the command passes unchanged. So does a pure turn on the spot (|V| below
  ``turn_in_place_speed``), in any state.

Hysteresis in time: an action, once triggered, holds until its zone has been clear for
``release_time`` (held separately for driving forward and backward, so a robot stopped by
something ahead may still back away). :meth:`release` drops what is held, as the controller
does when a new plan arrives. With no scan, or one older than ``scan_timeout``, the monitor
stops the robot (Nav2 stops on a stale source too). :attr:`CollisionMonitor.stops` counts the
stops the stop zone started (one per stop, however long it lasts; stale-scan stops are not
counted). Times are seconds of the node's clock,
passed in: this class reads no clock.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from wmr_control.wheels import WheelSpeeds

__all__ = ['Action', 'CollisionMonitor', 'CollisionMonitorParams', 'MonitorStep']


class Action(enum.IntEnum):
    """What the monitor does to the command (values as nav2_msgs/CollisionMonitorState)."""

    NONE = 0
    STOP = 1
    SLOWDOWN = 2


@dataclass(frozen=True)
class CollisionMonitorParams:
    """Zones and timing (controller parameters ``collision_monitor.<name>``)."""

    robot_radius: float = 0.3  # [m] the robot's disc
    stop_distance: float = 0.3  # [m] stop zone length beyond the footprint's front
    slowdown_distance: float = 1.0  # [m] slowdown zone length beyond the footprint's front
    zone_margin: float = 0.05  # [m] zones are this much wider than the robot on each side
    speed_horizon: float = 0.2  # [s] zones grow by |V| times this
    slowdown_ratio: float = 0.3  # wheel speed factor in the slowdown zone (0, 1]
    min_points: int = 4  # points in a zone that trigger its action (Nav2's default)
    release_time: float = 0.5  # [s] a zone must stay clear this long to end its action
    scan_timeout: float = 1.0  # [s] an older scan stops the robot
    turn_in_place_speed: float = 1e-3  # [m/s] a smaller |V| is a turn on the spot

    def __post_init__(self) -> None:
        for name in ('robot_radius', 'stop_distance', 'slowdown_distance', 'zone_margin',
                     'speed_horizon', 'release_time', 'scan_timeout', 'turn_in_place_speed'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
        if self.robot_radius <= 0.0:
            raise ValueError(f'robot_radius must be > 0 m, got {self.robot_radius}')
        if self.scan_timeout <= 0.0:
            raise ValueError(f'scan_timeout must be > 0 s, got {self.scan_timeout}')
        if self.slowdown_distance < self.stop_distance:
            raise ValueError(f'slowdown_distance ({self.slowdown_distance}) is shorter than '
                             f'stop_distance ({self.stop_distance})')
        if not (isinstance(self.slowdown_ratio, (int, float))
                and 0.0 < self.slowdown_ratio <= 1.0):
            raise ValueError(f'slowdown_ratio must be in (0, 1], got {self.slowdown_ratio!r}')
        if isinstance(self.min_points, bool) or not isinstance(self.min_points, int) \
                or self.min_points < 1:
            raise ValueError(f'min_points must be an integer >= 1, got {self.min_points!r}')


@dataclass(frozen=True)
class MonitorStep:
    """One filtered command.

    Attributes:
        command: the wheel speeds to send [m/s].
        action: what was done to the command.
        reason: a short word for the state topic/log ('clear', 'stop zone', 'slowdown zone',
            'held', 'no scan', 'turning in place').
        stop_points, slowdown_points: points in each zone for this command's direction.
    """

    command: WheelSpeeds
    action: Action
    reason: str
    stop_points: int
    slowdown_points: int


class CollisionMonitor:
    """The monitor's state between commands: the latest scan, the held actions, the stops.

    Args:
        params: zones and timing.
    """

    def __init__(self, params: CollisionMonitorParams = CollisionMonitorParams()) -> None:
        self.params = params
        self._points = np.zeros((0, 2))
        self._scan_stamp = -math.inf  # [s]
        # the last time [s] each zone held min_points, per driving direction (+1, -1)
        self._seen: dict[tuple[Action, int], float] = {}
        self.stops = 0  # times the stop zone stopped the robot
        self._zone_stopping = False

    def scan_received(self, points: np.ndarray, stamp: float) -> None:
        """The latest scan: (n, 2) [m] points in base_link, stamped ``stamp`` [s]."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if not math.isfinite(stamp):
            raise ValueError(f'stamp must be finite seconds, got {stamp}')
        self._points = points[np.all(np.isfinite(points), axis=1)]
        self._scan_stamp = float(stamp)

    def release(self) -> None:
        """Forget the held actions (a new plan arrived); the next command is judged afresh."""
        self._seen.clear()

    def zone_length(self, distance: float, speed: float) -> float:
        """[m] how far ahead of the centre a zone of ``distance`` reaches at |V| = speed."""
        return self.params.robot_radius + distance + abs(speed) * self.params.speed_horizon

    def points_in_zone(self, distance: float, speed: float) -> int:
        """Points of the latest scan in the zone of ``distance`` for forward speed ``speed``
        [m/s] (its sign gives the side)."""
        length = self.zone_length(distance, speed)
        half_width = self.params.robot_radius + self.params.zone_margin
        ahead = self._points[:, 0] * (1.0 if speed >= 0.0 else -1.0)
        inside = (ahead >= 0.0) & (ahead <= length) & (np.abs(self._points[:, 1]) <= half_width)
        return int(np.count_nonzero(inside))

    def filter(self, command: WheelSpeeds, now: float) -> MonitorStep:
        """The command to send at ``now`` [s] instead of ``command`` (left, right) [m/s]."""
        left, right = float(command[0]), float(command[1])
        if not (math.isfinite(left) and math.isfinite(right) and math.isfinite(now)):
            raise ValueError(f'command and time must be finite, got {command} at {now}')
        params = self.params
        forward = 0.5 * (left + right)  # eq. 3.5
        turning = 0.5 * (right - left)
        if abs(forward) < params.turn_in_place_speed:
            return self._step(WheelSpeeds(left, right), Action.NONE, 'turning in place', 0, 0)
        stopped = WheelSpeeds(-turning, turning)
        if now - self._scan_stamp > params.scan_timeout:
            return self._step(stopped, Action.STOP, 'no scan', 0, 0)
        side = 1 if forward > 0.0 else -1
        stop_points = self.points_in_zone(params.stop_distance, forward)
        slowdown_points = self.points_in_zone(params.slowdown_distance, forward)
        if stop_points >= params.min_points:
            self._seen[(Action.STOP, side)] = now
        if slowdown_points >= params.min_points:
            self._seen[(Action.SLOWDOWN, side)] = now

        def held(action: Action) -> bool:
            return now - self._seen.get((action, side), -math.inf) < params.release_time

        if held(Action.STOP):
            reason = 'stop zone' if stop_points >= params.min_points else 'held'
            return self._step(stopped, Action.STOP, reason, stop_points, slowdown_points)
        if held(Action.SLOWDOWN):
            reason = 'slowdown zone' if slowdown_points >= params.min_points else 'held'
            ratio = params.slowdown_ratio
            return self._step(WheelSpeeds(left * ratio, right * ratio), Action.SLOWDOWN, reason,
                              stop_points, slowdown_points)
        return self._step(WheelSpeeds(left, right), Action.NONE, 'clear', stop_points,
                          slowdown_points)

    def _step(self, command: WheelSpeeds, action: Action, reason: str, stop_points: int,
              slowdown_points: int) -> MonitorStep:
        # a stop is counted when the stop zone starts one; turning on the spot while stopped
        # (the law steering away) does not end it, and a stale scan's stop is not counted
        if reason != 'turning in place':
            zone_stop = action is Action.STOP and reason in ('stop zone', 'held')
            if zone_stop and not self._zone_stopping:
                self.stops += 1
            self._zone_stopping = zone_stop
        return MonitorStep(command, action, reason, stop_points, slowdown_points)
