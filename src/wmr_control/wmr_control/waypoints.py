"""Waypoint following: a plan of (x, y) waypoints driven with one of the 15 laws.

Every leg of the plan (from where the robot is to the current waypoint) is one of the
thesis's go-to-goal experiments: it gets its own law instance whose fuzzy distance
universe is the leg's initial distance (the thesis: "0-14 because the target was set
to be at 14 m") and whose PID gains are those the thesis tuned for its target nearest
in distance (tables 4.1-4.5). Either can be overridden. The errors fed to the law,
from the pose (x, y, theta):

- distance error: distance from the robot to the current waypoint [m];
- heading error [rad], wrapped to [-pi, pi]: go to goal (a plan of one waypoint), to
  the goal itself, exactly as in the thesis; path following (two or more waypoints),
  to a carrot on the current segment, ``lookahead`` metres ahead of the robot's
  projection onto it (never past the waypoint), so a sideways offset from the
  polyline is steered out instead of only aimed past.

Switching: an intermediate waypoint is done when the robot is within
``switching_radius`` of it or has passed it (crossed the line through it
perpendicular to the segment leading to it); the next leg then starts. The last
waypoint is reached when the robot is within ``goal_tolerance``; from then on the
command is zero.

A governor caps the forward (common) speed by the heading error, before the wheel
limiter: ``max_wheel_speed`` while ``|e|`` is below a slowdown threshold, falling
linearly to 0 (turn in place) at a stop threshold. Two modes:

- go to goal: thresholds ``goal_slowdown_heading`` (1 rad, the edge of the thesis's
  heading universe, beyond which the fuzzy laws saturate anyway) and
  ``goal_stop_heading`` (1.5 rad). Within 1 rad the law acts alone, as in the thesis's
  experiments (initial heading errors 0.32 and 0.79 rad); a goal far to the side or
  behind is turned to first instead of circled (a goal inside the law's turning circle
  would otherwise be orbited for ever);
- path following: ``corner_slowdown_heading`` (0.1 rad) and ``corner_stop_heading``
  (0.5 rad): the robot turns on the spot at sharp corners and stays close to the
  polyline. Here the cap always applies, also at full speed: the forward speed is held
  to ``max_wheel_speed`` before the wheel limiter, so the law's turning term is not
  scaled away by a distance term far above the limit (Kp times a long leg) and the
  robot keeps steering onto the segment.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from wmr_control.laws import ControlLaw, law_spec, make_law
from wmr_control.membership import MembershipFunctions
from wmr_control.pid import PidGains
from wmr_control.rules import HEADING_LIMIT
from wmr_control.wheels import STOP, WheelSpeeds
from wmr_sim.params import THESIS_ROBOT

__all__ = [
    'FollowerConfig',
    'FollowerStep',
    'WaypointFollower',
    'wrap_angle',
    'heading_error',
]


def wrap_angle(angle: float) -> float:
    """``angle`` [rad] wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def heading_error(pose: Sequence[float], point: Sequence[float]) -> float:
    """Bearing of ``point`` from ``pose`` minus the pose's heading [rad], in [-pi, pi)."""
    x, y, theta = pose
    return wrap_angle(math.atan2(point[1] - y, point[0] - x) - theta)


@dataclass(frozen=True)
class FollowerConfig:
    """Tuning of the waypoint follower (node parameters of the same names)."""

    goal_tolerance: float = 0.1  # [m] the last waypoint is reached inside this radius
    switching_radius: float = 0.25  # [m] an intermediate waypoint is done inside this radius
    lookahead: float = 1.0  # [m] path following: carrot distance along the segment
    corner_slowdown_heading: float = 0.1  # [rad] path following: full speed up to this |e|
    corner_stop_heading: float = 0.5  # [rad] path following: turn in place beyond this |e|
    goal_slowdown_heading: float = 1.0  # [rad] go to goal: full speed up to this |e|
    goal_stop_heading: float = 1.5  # [rad] go to goal: turn in place beyond this |e|
    max_wheel_speed: float = THESIS_ROBOT.max_wheel_speed  # [m/s] fig. 3.14
    heading_universe: float = HEADING_LIMIT  # [rad] fuzzy heading universe +-this
    distance_universe: float = 0.0  # [m] fuzzy distance universe; 0 = each leg's distance
    min_distance_universe: float = 1.0  # [m] floor of the automatic distance universe

    def __post_init__(self) -> None:
        for name in ('goal_tolerance', 'switching_radius', 'lookahead', 'corner_slowdown_heading',
                     'corner_stop_heading', 'goal_slowdown_heading', 'goal_stop_heading',
                     'max_wheel_speed', 'heading_universe', 'min_distance_universe'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value}')
        if not (math.isfinite(self.distance_universe) and self.distance_universe >= 0.0):
            raise ValueError(f'distance_universe must be finite and >= 0 (0 = automatic), '
                             f'got {self.distance_universe}')
        for kind in ('corner', 'goal'):
            slow = getattr(self, f'{kind}_slowdown_heading')
            stop = getattr(self, f'{kind}_stop_heading')
            if stop <= slow:
                raise ValueError(f'{kind}_stop_heading ({stop} rad) must exceed '
                                 f'{kind}_slowdown_heading ({slow} rad)')


@dataclass(frozen=True)
class FollowerStep:
    """The outcome of one control step."""

    command: WheelSpeeds  # [m/s]
    distance_error: float  # [m] to the current waypoint (0 without a plan)
    heading_error: float  # [rad]
    waypoint_index: int  # index of the current waypoint in the plan
    waypoint_count: int
    goal_reached: bool
    active: bool  # a plan is being followed (False: no plan, command is zero)


def _checked_point(point: Sequence[float], what: str) -> tuple[float, float]:
    try:
        x, y = float(point[0]), float(point[1])
    except (TypeError, ValueError, IndexError) as error:
        raise ValueError(f'{what} must be an (x, y) pair, got {point!r}') from error
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f'{what} must be finite, got ({x}, {y})')
    return x, y


def _checked_pose(pose: Sequence[float]) -> tuple[float, float, float]:
    try:
        x, y, theta = (float(value) for value in pose)
    except (TypeError, ValueError) as error:
        raise ValueError(f'pose must be (x, y, theta), got {pose!r}') from error
    if not all(math.isfinite(value) for value in (x, y, theta)):
        raise ValueError(f'pose must be finite, got ({x}, {y}, {theta})')
    return x, y, theta


class WaypointFollower:
    """Drive a plan of waypoints with a named law; ``step(pose, dt)`` per control period."""

    def __init__(self, law: str = 'f3mpi', config: FollowerConfig = FollowerConfig(), *,
                 gains: PidGains | None = None,
                 membership: MembershipFunctions | None = None) -> None:
        law_spec(law)  # raises UnknownLawError with the valid names
        self.config = config
        self.law_name = law
        self.gains = gains  # None: the thesis's gains for the nearest target
        self.membership = membership  # None: evenly spaced fuzzy terms
        self.law: ControlLaw | None = None
        self.waypoints: list[tuple[float, float]] = []
        self.index = 0
        self.goal_reached = False
        self._segment_start: tuple[float, float] = (0.0, 0.0)
        self._leg_distance = 0.0  # [m] distance to the current waypoint when its leg began

    # ------------------------------------------------------------------ plan

    def set_plan(self, waypoints: Sequence[Sequence[float]], pose: Sequence[float]) -> None:
        """Replace the plan; an empty list clears it (the robot stops)."""
        points = [_checked_point(point, f'waypoint {k}') for k, point in enumerate(waypoints)]
        pose = _checked_pose(pose)
        self.waypoints = points
        self.index = 0
        self.goal_reached = False
        self.law = None
        if not points:
            return
        self._segment_start = (pose[0], pose[1])
        self._skip_reached(pose)
        self._start_leg(pose)

    def set_goal(self, goal: Sequence[float], pose: Sequence[float]) -> None:
        """A plan of one waypoint (go to goal)."""
        self.set_plan([goal], pose)

    def clear(self) -> None:
        self.set_plan([], (0.0, 0.0, 0.0))

    def set_law(self, law: str, gains: PidGains | None = None) -> None:
        """Switch law (and gains) at run time; the current plan continues with a fresh law."""
        law_spec(law)
        self.law_name = law
        self.gains = gains
        if self.waypoints and not self.goal_reached:
            self.law = self._make_law()

    def _start_leg(self, pose: Sequence[float]) -> None:
        """A fresh law for the leg from ``pose`` to the current waypoint."""
        self._leg_distance = math.dist(pose[:2], self.waypoints[self.index])
        self.law = self._make_law()

    def _make_law(self) -> ControlLaw:
        config = self.config
        universe = config.distance_universe or max(self._leg_distance,
                                                   config.min_distance_universe)
        overrides = {'heading_universe': config.heading_universe,
                     'max_wheel_speed': config.max_wheel_speed,
                     'distance_universe': universe}
        if self.gains is not None:
            overrides['gains'] = self.gains
        if self.membership is not None:
            overrides['membership'] = self.membership
        return make_law(self.law_name, distance=max(self._leg_distance, 1e-6), **overrides)

    @property
    def path_following(self) -> bool:
        return len(self.waypoints) > 1

    # ------------------------------------------------------------------ geometry

    def _passed(self, pose: Sequence[float]) -> bool:
        """Whether the pose is beyond the current waypoint along the segment leading to it."""
        wx, wy = self.waypoints[self.index]
        sx, sy = self._segment_start
        ux, uy = wx - sx, wy - sy
        if ux == 0.0 and uy == 0.0:
            return False
        return (pose[0] - wx) * ux + (pose[1] - wy) * uy > 0.0

    def _skip_reached(self, pose: Sequence[float]) -> bool:
        """Advance past every waypoint already done; whether any was."""
        last = len(self.waypoints) - 1
        switched = False
        while self.index < last and (
                math.dist(pose[:2], self.waypoints[self.index]) < self.config.switching_radius
                or self._passed(pose)):
            self._segment_start = self.waypoints[self.index]
            self.index += 1
            switched = True
        return switched

    def carrot(self, pose: Sequence[float]) -> tuple[float, float]:
        """The point ``lookahead`` ahead of the pose's projection on the current segment."""
        wx, wy = self.waypoints[self.index]
        sx, sy = self._segment_start
        length = math.hypot(wx - sx, wy - sy)
        if length == 0.0:
            return wx, wy
        ux, uy = (wx - sx) / length, (wy - sy) / length
        along = (pose[0] - sx) * ux + (pose[1] - sy) * uy
        along = min(max(along, 0.0) + self.config.lookahead, length)
        return sx + along * ux, sy + along * uy

    def _speed_cap(self, error: float) -> float:
        config = self.config
        if self.path_following:
            slow, stop = config.corner_slowdown_heading, config.corner_stop_heading
        else:
            slow, stop = config.goal_slowdown_heading, config.goal_stop_heading
        fraction = min(max((stop - abs(error)) / (stop - slow), 0.0), 1.0)
        return config.max_wheel_speed * fraction

    # ------------------------------------------------------------------ control

    def step(self, pose: Sequence[float], dt: float) -> FollowerStep:
        """One control step at ``pose`` (x [m], y [m], theta [rad]) after ``dt`` [s]."""
        pose = _checked_pose(pose)
        count = len(self.waypoints)
        if not count:
            return FollowerStep(STOP, 0.0, 0.0, 0, 0, False, False)
        if self._skip_reached(pose) and self.law is not None:
            self._start_leg(pose)
        target = self.waypoints[self.index]
        distance = math.dist(pose[:2], target)
        error = heading_error(pose, self.carrot(pose) if self.path_following else target)
        last = self.index == count - 1
        if not self.goal_reached and last and distance < self.config.goal_tolerance:
            self.goal_reached = True
        if self.goal_reached or self.law is None:
            return FollowerStep(STOP, distance, error, self.index, count, True, True)
        cap = self._speed_cap(error)
        if cap >= self.config.max_wheel_speed and not self.path_following:
            cap = None  # go to goal: the law alone, as the thesis ran it
        command = self.law.compute(distance, error, dt, speed_cap=cap)
        return FollowerStep(command, distance, error, self.index, count, False, True)


if __name__ == '__main__':
    follower = WaypointFollower('f3mpi')
    follower.set_plan([(1.0, 0.0), (1.0, 1.0), (2.0, 1.0)], pose=(0.0, 0.0, 0.0))
    for pose in ((0.0, 0.0, 0.0), (0.9, 0.0, 0.0), (1.0, 0.8, 1.57), (1.95, 1.0, 0.0)):
        out = follower.step(pose, 0.01)
        print(f'pose {pose}: waypoint {out.waypoint_index}/{out.waypoint_count}, '
              f'd={out.distance_error:.2f} m, e={out.heading_error:+.2f} rad, '
              f'cmd L {out.command.left:.2f} R {out.command.right:.2f} m/s, '
              f'reached={out.goal_reached}')
