"""Navigate to a pose: the navigator's decisions as plain code (no rclpy).

The ``navigator`` node (``wmr_control.navigator_node``) serves wmr_msgs/action/NavigateToPose;
this module decides everything that is not messages:

- :func:`check_goal` refuses a goal before anything moves (non-finite or huge position,
  another frame, an unknown law), one :class:`NavigationError` subclass per result code, as
  nav2_core's planner exceptions map one-to-one to ComputePathToPose codes;
- :func:`planner_failure` maps a PlanPath error code to the navigator's code, keeping the
  planner's code name and sentence in the message;
- :class:`GoalProgress` follows one goal through the controller's states: which plan the
  controller follows (``ControllerState.plan_stamp``), how many plans it took after the first
  (``number_of_replans``: the navigator's own plan, then any replan published on waypoints,
  e.g. issue 12's), the feedback (distance remaining along that plan, time remaining at the
  current speed) and the outcome (reached, timed out, controller silent).

Times are passed in: sim nanoseconds for the goal's own clock (navigation time, time limit),
wall seconds for the liveness checks, so tests drive it without a clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from wmr_common.geometry import position_problem
from wmr_control.laws import LAW_NAMES

__all__ = [
    'ACCEPTED_FRAMES',
    'CONTROLLER_FAILED',
    'INVALID_GOAL',
    'INVALID_LAW',
    'INVALID_PLANNER',
    'NONE',
    'NO_VALID_PATH',
    'PLANNER_UNAVAILABLE',
    'PREEMPTED',
    'TF_ERROR',
    'TIMEOUT',
    'UNKNOWN',
    'ControllerFailed',
    'Feedback',
    'GoalFrameError',
    'GoalProgress',
    'InvalidGoal',
    'InvalidLaw',
    'InvalidPlanner',
    'NavigationError',
    'NavigationTimeout',
    'NoValidPath',
    'PlannerUnavailable',
    'Preempted',
    'StateView',
    'check_goal',
    'distance_remaining',
    'footprint_points',
    'planner_failure',
    'time_remaining',
]

# wmr_msgs/action/NavigateToPose result codes (test_navigation.py checks they are the action's)
NONE = 0
UNKNOWN = 9000
TF_ERROR = 9002
TIMEOUT = 9003
INVALID_GOAL = 9010
INVALID_LAW = 9011
INVALID_PLANNER = 9012
NO_VALID_PATH = 9013
PLANNER_UNAVAILABLE = 9014
CONTROLLER_FAILED = 9015
PREEMPTED = 9016

# map and odom coincide in the simulator (no localization, no TF lookups here); "" is map
ACCEPTED_FRAMES = ('map', 'odom', '')
STANDING_SPEED = 0.01  # [m/s] below this the time remaining is unknown (0), as in Nav2


class NavigationError(Exception):
    """A goal that ends aborted: ``code`` for the result, the message for ``error_msg``."""

    code = UNKNOWN


class InvalidGoal(NavigationError):
    code = INVALID_GOAL


class GoalFrameError(NavigationError):
    code = TF_ERROR


class InvalidLaw(NavigationError):
    code = INVALID_LAW


class InvalidPlanner(NavigationError):
    code = INVALID_PLANNER


class NoValidPath(NavigationError):
    code = NO_VALID_PATH


class PlannerUnavailable(NavigationError):
    code = PLANNER_UNAVAILABLE


class ControllerFailed(NavigationError):
    code = CONTROLLER_FAILED


class NavigationTimeout(NavigationError):
    code = TIMEOUT


class Preempted(NavigationError):
    code = PREEMPTED


def check_goal(x: float, y: float, frame_id: str, law: str) -> None:
    """Refuse a goal that cannot be driven, with the reason.

    Raises:
        InvalidGoal: a coordinate is not finite or beyond ``MAX_COORDINATE``.
        GoalFrameError: ``frame_id`` is not map (or odom, which coincides with it here).
        InvalidLaw: ``law`` is neither empty (the controller's current law) nor one of the 15.
    """
    problem = position_problem(x, y)
    if problem is not None:
        raise InvalidGoal(f'goal ({x}, {y}) cannot be driven: {problem}')
    if frame_id not in ACCEPTED_FRAMES:
        raise GoalFrameError(f"goal frame '{frame_id}' is not map (or odom, which coincides "
                             'with it): wmr has no TF lookup to transform it')
    if law and law not in LAW_NAMES:
        raise InvalidLaw(f"law '{law}' is not one of: {', '.join(LAW_NAMES)}")


# PlanPath codes (wmr_msgs/srv/PlanPath) and what they mean for the goal
_PLANNER_CODES = {201: InvalidPlanner, 203: NoValidPath, 204: InvalidGoal}


def planner_failure(code: int, name: str, message: str) -> NavigationError:
    """The navigator's error for a PlanPath response with error ``code`` (its ``name``).

    INVALID_PLANNER stays INVALID_PLANNER; a goal outside the map (GOAL_OUTSIDE_MAP) is an
    INVALID_GOAL; every other failure (occupied start or goal, no path, the planner's own
    timeout, a bad map) is NO_VALID_PATH. The message keeps the planner's words.
    """
    return _PLANNER_CODES.get(code, NoValidPath)(f'the planner: {name} ({code}): {message}')


def distance_remaining(position: Sequence[float], waypoints: Sequence[Sequence[float]],
                       index: int) -> float:
    """[m] from ``position`` to waypoint ``index``, then along the waypoints to the last."""
    if not waypoints:
        return 0.0
    index = min(max(index, 0), len(waypoints) - 1)
    total = math.dist(position[:2], waypoints[index][:2])
    for a, b in zip(waypoints[index:], waypoints[index + 1:]):
        total += math.dist(a[:2], b[:2])
    return total


def time_remaining(distance: float, speed: float) -> float:
    """[s] ``distance`` [m] at ``speed`` [m/s]; 0 (unknown) while the robot stands, as Nav2."""
    speed = abs(speed)
    return distance / speed if speed > STANDING_SPEED else 0.0


def footprint_points(radius: float, segments: int = 32) -> list[tuple[float, float]]:
    """A closed polygon (first point repeated) approximating the robot's disc of ``radius``
    [m] about base_link, for a marker."""
    if not (math.isfinite(radius) and radius > 0.0) or segments < 3:
        raise ValueError(f'a footprint needs a positive radius and 3+ segments, got {radius}, '
                         f'{segments}')
    ring = [(radius * math.cos(2.0 * math.pi * k / segments),
             radius * math.sin(2.0 * math.pi * k / segments)) for k in range(segments)]
    return [*ring, ring[0]]


@dataclass(frozen=True)
class StateView:
    """What the navigator reads from a wmr_msgs/ControllerState."""

    plan_stamp_ns: int
    waypoint_index: int
    waypoint_count: int
    goal_reached: bool
    stamp_ns: int = 0  # the state's own stamp: the control step, whose odometry it used


@dataclass(frozen=True)
class Feedback:
    """The action's feedback values."""

    distance_remaining: float  # [m]
    navigation_time: float  # [s] (sim) since the goal was accepted
    estimated_time_remaining: float  # [s]; 0 while the robot stands
    number_of_replans: int


@dataclass
class GoalProgress:
    """One goal from the moment its plan is sent to its outcome.

    Args:
        goal: (x, y) [m] of the goal.
        accepted_ns: sim time [ns] the goal was accepted (navigation time counts from it).
        plan_stamp_ns: stamp [ns] of the plan the navigator sent for it.
        plan: its waypoints (x, y) [m].
        sent_wall: wall time [s] the plan was sent.
    """

    goal: tuple[float, float]
    accepted_ns: int
    plan_stamp_ns: int
    plan: list[tuple[float, float]]
    sent_wall: float
    plans: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    followed: int | None = None  # plan stamp the controller follows (None: not ours yet)
    taken: set[int] = field(default_factory=set)  # plan stamps the controller has followed
    index: int = 0  # the controller's active waypoint on the followed plan
    reached: bool = False
    reached_ns: int = 0  # stamp of the first state that said reached
    reached_wall: float | None = None
    cleared: bool = False  # the controller follows an empty plan someone else sent
    last_state_wall: float | None = None

    def __post_init__(self) -> None:
        self.plans[self.plan_stamp_ns] = list(self.plan)

    @property
    def number_of_replans(self) -> int:
        """Plans the controller took for this goal after the first."""
        return max(0, len(self.taken) - 1)

    def waypoints_received(self, stamp_ns: int, points: Sequence[tuple[float, float]]) -> None:
        """A plan on the controller's waypoints topic (ours or a replan) during this goal."""
        self.plans.setdefault(stamp_ns, list(points))

    def state(self, view: StateView, wall: float) -> None:
        """A controller state arrived at wall time ``wall`` [s]."""
        self.last_state_wall = wall
        if view.plan_stamp_ns not in self.plans:
            return  # a plan from before this goal: the controller has not taken ours yet
        self.followed = view.plan_stamp_ns
        self.taken.add(view.plan_stamp_ns)
        self.index = view.waypoint_index
        reached = view.goal_reached and view.waypoint_count > 0
        if reached and not self.reached:
            self.reached_ns, self.reached_wall = view.stamp_ns, wall
        self.reached = reached
        self.cleared = view.waypoint_count == 0

    def feedback(self, position: Sequence[float] | None, speed: float, now_ns: int) -> Feedback:
        """Feedback at sim time ``now_ns`` with the robot at ``position`` moving at ``speed``."""
        waypoints = self.plans[self.followed if self.followed is not None
                               else self.plan_stamp_ns]
        index = self.index if self.followed is not None else 0
        remaining = (distance_remaining(position, waypoints, index) if position is not None
                     else distance_remaining(waypoints[0], waypoints, 0))
        return Feedback(remaining, max(0, now_ns - self.accepted_ns) * 1e-9,
                        time_remaining(remaining, speed), self.number_of_replans)

    def outcome(self, position: Sequence[float] | None, now_ns: int, wall: float, *,
                goal_tolerance: float, time_limit: float, controller_timeout: float,
                position_ns: int | None = None) -> bool:
        """True once the goal is reached; raises when it cannot be any more.

        ``position_ns`` is the stamp of ``position`` (the odometry's; None: not known). The
        distance to the goal is judged once the position is at least as recent as the state
        that said the plan's end was reached (the two come on different topics, and the state
        can arrive first), or ``controller_timeout`` after that state if no such odometry came.

        Raises:
            NavigationTimeout: more than ``time_limit`` [s] of sim time since acceptance
                (0: no limit).
            ControllerFailed: no controller state for ``controller_timeout`` [s] of wall
                time, the controller did not take the plan within it, or it was given an
                empty plan (someone else stopped it).
            NavigationError: the controller finished a plan that does not end at the goal.
        """
        if self.cleared:
            raise ControllerFailed('the controller was given an empty plan on waypoints (not '
                                   'by the navigator) and stopped')
        if self.reached:
            waiting = position_ns is not None and position_ns < self.reached_ns
            if waiting and wall - self.reached_wall <= controller_timeout:
                return False  # the odometry of the step that reached the end is on its way
            distance = math.dist(position[:2], self.goal) if position is not None else math.inf
            if distance <= goal_tolerance:
                return True
            raise NavigationError(f'the controller reached the end of its plan {distance:.2f} m '
                                  f'from the goal (goal_tolerance {goal_tolerance:g} m)')
        if time_limit > 0.0 and (now_ns - self.accepted_ns) * 1e-9 > time_limit:
            raise NavigationTimeout(f'goal not reached within time_limit ({time_limit:g} s of '
                                    'sim time)')
        since = self.sent_wall if self.last_state_wall is None else self.last_state_wall
        if wall - since > controller_timeout:
            raise ControllerFailed(f'no state from the controller for {wall - since:.1f} s '
                                   f'(controller_timeout {controller_timeout:g} s)')
        if self.followed is None and wall - self.sent_wall > controller_timeout:
            raise ControllerFailed(f'the controller did not take the plan within '
                                   f'{controller_timeout:g} s')
        return False
