"""wmr_control.waypoints: plans, switching, the goal, the corner governor, run-time law changes.

The closed-loop tests drive the batch simulator (wmr_sim.batch) and check geometry: the
distance of the driven path from the planned polyline and from the goal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_control.evaluation import run_goal, run_plan
from wmr_control.gains import THESIS_GAINS
from wmr_control.laws import LAW_NAMES, ControlLaw, UnknownLawError
from wmr_control.pid import PidGains
from wmr_control.waypoints import FollowerConfig, WaypointFollower, heading_error, wrap_angle

pytestmark = pytest.mark.unit

# an 8-connected grid path through 1 m cell centres, 45 and 90 degree corners
GRID_PATH = [(1.5, 1.5), (2.5, 2.5), (3.5, 3.5), (4.5, 3.5), (5.5, 3.5), (6.5, 4.5),
             (6.5, 5.5), (6.5, 6.5), (5.5, 7.5), (5.5, 8.5), (6.5, 9.5), (7.5, 9.5),
             (8.5, 9.5), (9.5, 10.5), (10.5, 11.5), (11.5, 11.5), (12.5, 12.5),
             (12.5, 13.5), (12.5, 14.5), (13.5, 15.5), (14.5, 15.5), (15.5, 16.5),
             (16.5, 17.5), (17.5, 18.5), (18.5, 18.5), (19.5, 19.5)]


def _distance_to_polyline(x: np.ndarray, y: np.ndarray, points) -> np.ndarray:
    best = np.full(x.shape, np.inf)
    for (ax, ay), (bx, by) in zip(points[:-1], points[1:]):
        dx, dy = bx - ax, by - ay
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        best = np.minimum(best, np.hypot(x - ax - t * dx, y - ay - t * dy))
    return best


@pytest.mark.parametrize('angle,wrapped', [(0.0, 0.0), (math.pi / 2, math.pi / 2),
                                           (3 * math.pi / 2, -math.pi / 2),
                                           (-3 * math.pi, -math.pi), (7.0, 7.0 - 2 * math.pi)])
def test_wrap_angle(angle: float, wrapped: float) -> None:
    assert wrap_angle(angle) == pytest.approx(wrapped)


def test_heading_error_sign_convention() -> None:
    assert heading_error((0.0, 0.0, 0.0), (10.0, 10.0)) == pytest.approx(math.pi / 4)
    assert heading_error((0.0, 0.0, math.pi / 2), (10.0, 0.0)) == pytest.approx(-math.pi / 2)
    assert heading_error((0.0, 0.0, 3.0), (-1.0, -0.1)) == pytest.approx(
        math.atan2(-0.1, -1.0) - 3.0 + 2 * math.pi)


def test_each_leg_is_a_go_to_goal_with_its_own_universe_and_gains() -> None:
    follower = WaypointFollower('f3mpi')
    follower.set_plan([(3.0, 0.0), (3.0, 40.0)], (0.0, 0.0, 0.0))
    step = follower.step((0.0, 0.0, 0.0), 0.01)
    assert step.distance_error == pytest.approx(3.0)  # to the current waypoint
    assert (step.waypoint_index, step.waypoint_count) == (0, 2)
    # the leg's initial distance is the universe; its gains the nearest target's (3 m: 10x10y)
    assert follower.law.config.distance_universe == pytest.approx(3.0)
    assert follower.law.gains == THESIS_GAINS['f3mpi']['10x10y']
    step = follower.step((2.9, 0.0, 1.5), 0.01)  # inside the switching radius: next leg
    assert step.waypoint_index == 1 and step.distance_error == pytest.approx(math.hypot(0.1, 40))
    assert follower.law.config.distance_universe == pytest.approx(math.hypot(0.1, 40))
    assert follower.law.gains == THESIS_GAINS['f3mpi']['30x10y']  # 40 m: nearest 31.6 m


def test_path_following_steers_for_a_carrot_on_the_segment() -> None:
    config = FollowerConfig(lookahead=1.0)
    follower = WaypointFollower('p', config)
    follower.set_plan([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)], (0.0, 0.0, 0.0))
    # 0.5 m left of the segment at x = 4: the carrot is (5, 0), 1 m further along it
    assert follower.carrot((4.0, 0.5, 0.0)) == pytest.approx((5.0, 0.0))
    step = follower.step((4.0, 0.5, 0.0), 0.01)
    assert step.heading_error == pytest.approx(math.atan2(-0.5, 1.0))
    assert follower.carrot((9.6, 0.2, 0.0)) == pytest.approx((10.0, 0.0))  # not past the waypoint
    goal = WaypointFollower('p', config)  # go to goal: the heading error is to the goal itself
    goal.set_goal((10.0, 0.0), (0.0, 0.5, 0.0))
    assert goal.step((4.0, 0.5, 0.0), 0.01).heading_error == pytest.approx(
        math.atan2(-0.5, 6.0))


def test_switching_by_radius_and_by_passing() -> None:
    follower = WaypointFollower('p', FollowerConfig(switching_radius=0.25))
    follower.set_plan([(3.0, 0.0), (3.0, 4.0), (6.0, 8.0)], (0.0, 0.0, 0.0))
    assert follower.step((2.8, 0.0, 0.0), 0.01).waypoint_index == 1  # inside the radius
    follower.set_plan([(3.0, 0.0), (3.0, 4.0), (6.0, 8.0)], (0.0, 0.0, 0.0))
    assert follower.step((3.1, 0.6, 0.0), 0.01).waypoint_index == 1  # passed, 0.6 m wide
    assert follower.step((3.0, 3.0, 1.57), 0.01).waypoint_index == 1
    assert follower.step((2.0, 4.5, 1.57), 0.01).waypoint_index == 2  # passed wp 1


def test_start_waypoints_already_reached_are_skipped() -> None:
    follower = WaypointFollower('f3mpi')
    follower.set_plan([(0.05, 0.0), (5.0, 0.0)], (0.0, 0.0, 0.0))
    assert follower.index == 1
    assert follower.law.config.distance_universe == pytest.approx(5.0)


def test_goal_reached_stops_and_latches() -> None:
    follower = WaypointFollower('f3mpi', FollowerConfig(goal_tolerance=0.1))
    follower.set_goal((1.0, 0.0), (0.0, 0.0, 0.0))
    assert not follower.step((0.5, 0.0, 0.0), 0.01).goal_reached
    step = follower.step((0.95, 0.0, 0.0), 0.01)
    assert step.goal_reached and (step.command.left, step.command.right) == (0.0, 0.0)
    later = follower.step((1.3, 0.2, 0.0), 0.01)  # pushed away afterwards: still done
    assert later.goal_reached and (later.command.left, later.command.right) == (0.0, 0.0)


def test_no_plan_and_empty_plan_command_zero() -> None:
    follower = WaypointFollower('f3mpi')
    step = follower.step((0.0, 0.0, 0.0), 0.01)
    assert not step.active and (step.command.left, step.command.right) == (0.0, 0.0)
    follower.set_goal((5.0, 5.0), (0.0, 0.0, 0.0))
    assert follower.step((0.0, 0.0, 0.0), 0.01).command.right > 0.0
    follower.set_plan([], (0.0, 0.0, 0.0))
    step = follower.step((0.0, 0.0, 0.0), 0.01)
    assert not step.active and (step.command.left, step.command.right) == (0.0, 0.0)


def test_governor_thresholds_differ_between_path_following_and_go_to_goal() -> None:
    config = FollowerConfig(corner_slowdown_heading=0.2, corner_stop_heading=0.8,
                            goal_slowdown_heading=1.0, goal_stop_heading=1.5)
    heading = 0.9  # [rad] between the two modes' thresholds
    goal = (10.0 * math.cos(heading), 10.0 * math.sin(heading))
    path = WaypointFollower('f3mpi', config)
    path.set_plan([goal, (goal[0], goal[1] + 5.0)], (0.0, 0.0, 0.0))
    command = path.step((0.0, 0.0, 0.0), 0.01).command
    assert command.left == pytest.approx(-command.right) and command.right > 0.0  # turn in place
    alone = WaypointFollower('f3mpi', config)
    alone.set_goal(goal, (0.0, 0.0, 0.0))  # the thesis's go-to-goal: the law alone
    law = ControlLaw(alone.law.spec, alone.law.config)  # a fresh copy of the same law
    assert alone.step((0.0, 0.0, 0.0), 0.01).command == law.compute(10.0, heading, 0.01)
    behind = WaypointFollower('f3mpi', config)
    behind.set_goal((-1.0, 2.0), (0.0, 0.0, 0.0))  # 2.03 rad to the left: turn first
    command = behind.step((0.0, 0.0, 0.0), 0.01).command
    assert command.left == pytest.approx(-command.right) and command.right > 0.0


@pytest.mark.parametrize('goal', [(0.0, 1.0), (0.3, -0.3), (-3.0, 0.2), (2.0, -5.0)])
def test_goals_beside_and_behind_are_reached_by_every_law(goal) -> None:
    """Without the go-to-goal governor the pure fuzzy laws orbit a goal inside their
    turning circle (their wheel speeds are never below the Sw/Vs centroid)."""
    for law in LAW_NAMES:
        run = run_goal(law, goal, duration=30.0)
        assert run.metrics.reached, law


def test_law_change_at_run_time_keeps_the_plan() -> None:
    follower = WaypointFollower('f3mpi')
    follower.set_plan([(10.0, 0.0), (10.0, 10.0)], (0.0, 0.0, 0.0))
    follower.step((0.0, 0.0, 0.0), 0.01)
    follower.set_law('f5mpid')
    assert follower.law.name == 'f5mpid' and follower.waypoints == [(10.0, 0.0), (10.0, 10.0)]
    follower.set_law('p', gains=PidGains(kp=3.0))
    assert follower.law.gains == PidGains(kp=3.0)
    with pytest.raises(UnknownLawError, match='valid laws are'):
        follower.set_law('fuzzy')
    assert follower.law.name == 'p'


@pytest.mark.parametrize('bad', [[(math.nan, 0.0)], [(1.0, math.inf)], [(1.0,)], ['ab']])
def test_bad_waypoints_are_rejected_and_the_plan_kept(bad) -> None:
    follower = WaypointFollower('f3mpi')
    follower.set_goal((5.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='waypoint 0'):
        follower.set_plan(bad, (0.0, 0.0, 0.0))
    assert follower.waypoints == [(5.0, 0.0)]


def test_bad_pose_is_rejected() -> None:
    follower = WaypointFollower('f3mpi')
    with pytest.raises(ValueError, match='pose must be finite'):
        follower.step((math.nan, 0.0, 0.0), 0.01)


def test_bad_config_is_rejected() -> None:
    with pytest.raises(ValueError, match='corner_stop_heading'):
        FollowerConfig(corner_slowdown_heading=0.9, corner_stop_heading=0.5)
    with pytest.raises(ValueError, match='goal_stop_heading'):
        FollowerConfig(goal_slowdown_heading=1.5, goal_stop_heading=1.0)
    with pytest.raises(ValueError, match='goal_tolerance'):
        FollowerConfig(goal_tolerance=-0.1)


# plans as the planner sends them (line-of-sight smoothed: long legs, sharp corners)
SMOOTHED_PATHS = [[(1.0, 1.0), (17.0, 11.0), (20.0, 14.0), (20.0, 20.0)],
                  [(1.0, 1.0), (5.0, 12.0), (3.0, 18.0), (19.0, 19.0)],
                  [(2.0, 18.0), (18.0, 2.0), (18.0, 18.0), (2.0, 2.0)]]


@pytest.mark.parametrize('law', ['f3mpi', 'p', 'f5mp', 'f7mpi'])
@pytest.mark.parametrize('path', [GRID_PATH] + SMOOTHED_PATHS,
                         ids=['grid', 'smoothed-1', 'smoothed-2', 'smoothed-3'])
def test_paths_are_tracked_closely_in_the_simulator(law: str, path) -> None:
    for theta in (0.0, math.pi):
        run = run_plan(law, path, initial_pose=(*path[0], theta), duration=60.0)
        result = run.result
        deviation = _distance_to_polyline(result.x, result.y, path)
        assert run.metrics.reached
        assert np.max(deviation) < 0.2  # [m] the planner keeps 0.4 m from obstacle cells
        assert run.metrics.final_distance < 0.1


def test_goal_behind_the_robot_is_reached() -> None:
    run = run_goal('f3mpi', (-5.0, 1.0), duration=30.0)
    assert run.metrics.reached
