"""wmr_control.navigation: the navigator's checks, error mapping, progress and outcome.

Distances are worked out by hand (3-4-5 triangles) in the comments; codes are checked against
the installed wmr_msgs/action/NavigateToPose, the contract the core mirrors.
"""

from __future__ import annotations

import math

import pytest

from wmr_control import navigation
from wmr_control.navigation import (
    ControllerFailed,
    GoalFrameError,
    GoalProgress,
    InvalidGoal,
    InvalidLaw,
    InvalidPlanner,
    NavigationError,
    NavigationTimeout,
    NoValidPath,
    StateView,
    check_goal,
    distance_remaining,
    footprint_points,
    planner_failure,
    time_remaining,
)

pytestmark = pytest.mark.unit

S = 1_000_000_000  # [ns] per s
PLAN = [(0.0, 0.0), (3.0, 4.0), (3.0, 10.0)]  # 5 m then 6 m
OURS = 7 * S  # the navigator's plan stamp


def test_codes_are_the_actions() -> None:
    from wmr_msgs.action import NavigateToPose

    names = [name for name in dir(NavigateToPose.Result) if name.isupper()
             and isinstance(getattr(NavigateToPose.Result, name), int)]
    assert names and {name: getattr(navigation, name) for name in names} == \
        {name: getattr(NavigateToPose.Result, name) for name in names}
    for error in (InvalidGoal, GoalFrameError, InvalidLaw, InvalidPlanner, NoValidPath,
                  ControllerFailed, NavigationTimeout, navigation.PlannerUnavailable,
                  navigation.Preempted):
        assert error.code in {getattr(NavigateToPose.Result, name) for name in names}
        assert error.code != NavigateToPose.Result.NONE


@pytest.mark.parametrize('x,y,frame,law,error,message', [
    (math.nan, 1.0, 'map', '', InvalidGoal, 'nan is not finite'),
    (1.0, math.inf, 'map', 'pid', InvalidGoal, 'inf is not finite'),
    (2e6, 1.0, 'map', '', InvalidGoal, 'beyond'),
    (1.0, 1.0, 'base_link', '', GoalFrameError, "goal frame 'base_link' is not map"),
    (1.0, 1.0, 'map', 'f9m', InvalidLaw, "law 'f9m' is not one of: p, pi, pid"),
])
def test_bad_goals_are_refused_with_their_code(x, y, frame, law, error, message) -> None:
    with pytest.raises(error, match=message):
        check_goal(x, y, frame, law)


@pytest.mark.parametrize('frame,law', [('map', ''), ('odom', 'f7mpid'), ('', 'p')])
def test_good_goals_pass(frame: str, law: str) -> None:
    check_goal(20.0, -3.5, frame, law)


@pytest.mark.parametrize('code,name,error', [
    (201, 'INVALID_PLANNER', InvalidPlanner), (204, 'GOAL_OUTSIDE_MAP', InvalidGoal),
    (206, 'GOAL_OCCUPIED', NoValidPath), (208, 'NO_VALID_PATH', NoValidPath),
    (203, 'START_OUTSIDE_MAP', NoValidPath), (207, 'TIMEOUT', NoValidPath),
    (210, 'INVALID_MAP', NoValidPath), (200, 'UNKNOWN', NoValidPath)])
def test_planner_errors_map_to_navigator_codes_keeping_the_planners_words(code, name,
                                                                          error) -> None:
    failure = planner_failure(code, name, 'goal cell (3, 4) is lethal')
    assert type(failure) is error
    assert str(failure) == f'the planner: {name} ({code}): goal cell (3, 4) is lethal'


def test_distance_remaining_along_the_waypoints() -> None:
    assert distance_remaining((0.0, 0.0), PLAN, 1) == pytest.approx(5.0 + 6.0)
    # from (0, 0) straight to the last waypoint: sqrt(3^2 + 10^2)
    assert distance_remaining((0.0, 0.0), PLAN, 2) == pytest.approx(math.sqrt(109.0))
    assert distance_remaining((3.0, 7.0), PLAN, 2) == pytest.approx(3.0)
    assert distance_remaining((1.0, 1.0), [], 0) == 0.0
    assert distance_remaining((0.0, 0.0), PLAN, 9) == pytest.approx(math.sqrt(109.0))


def test_time_remaining_at_the_current_speed() -> None:
    assert time_remaining(10.0, 2.0) == 5.0
    assert time_remaining(10.0, -2.5) == 4.0  # reversing
    assert time_remaining(10.0, 0.005) == 0.0  # standing (turning on the spot): unknown


def test_footprint_is_a_closed_circle() -> None:
    points = footprint_points(0.3, 16)
    assert len(points) == 17 and points[0] == points[-1]
    assert all(math.hypot(x, y) == pytest.approx(0.3) for x, y in points)
    with pytest.raises(ValueError):
        footprint_points(0.0)


def progress() -> GoalProgress:
    return GoalProgress(goal=(3.0, 10.0), accepted_ns=2 * S, plan_stamp_ns=OURS, plan=PLAN,
                        sent_wall=100.0)


def outcome(goal: GoalProgress, position, now_ns: int = 10 * S, wall: float = 101.0,
            time_limit: float = 0.0) -> bool:
    return goal.outcome(position, now_ns, wall, goal_tolerance=0.15, time_limit=time_limit,
                        controller_timeout=5.0)


def test_states_of_an_older_plan_are_not_this_goals() -> None:
    goal = progress()
    goal.state(StateView(plan_stamp_ns=3 * S, waypoint_index=2, waypoint_count=3,
                         goal_reached=True), wall=100.5)
    assert goal.followed is None and not outcome(goal, (3.0, 10.0))
    # before the controller takes the plan, the feedback is along the whole plan
    feedback = goal.feedback((0.0, 0.0), 1.0, now_ns=4 * S)
    assert (feedback.distance_remaining, feedback.navigation_time,
            feedback.estimated_time_remaining, feedback.number_of_replans) == \
        pytest.approx((11.0, 2.0, 11.0, 0))


def test_the_goal_succeeds_on_its_own_plan_near_the_goal() -> None:
    goal = progress()
    goal.state(StateView(OURS, 1, 3, False), wall=100.5)
    feedback = goal.feedback((3.0, 1.0), 2.0, now_ns=5 * S)
    # 3 m to waypoint 1 at (3, 4), then 6 m: 9 m, 4.5 s at 2 m/s, 3 s since acceptance
    assert (feedback.distance_remaining, feedback.estimated_time_remaining,
            feedback.navigation_time) == pytest.approx((9.0, 4.5, 3.0))
    assert not outcome(goal, (3.0, 1.0))
    goal.state(StateView(OURS, 2, 3, True), wall=101.0)
    assert outcome(goal, (3.05, 9.92))


def test_the_distance_to_the_goal_is_judged_on_odometry_as_recent_as_the_state() -> None:
    """The state that says the plan's end is reached can arrive before the odometry of its
    control step (another topic): the navigator waits for that odometry, and only for
    controller_timeout, rather than judge the robot by where it was a few steps before."""
    goal = progress()
    goal.state(StateView(OURS, 2, 3, True, stamp_ns=8 * S), wall=101.0)

    def judged(position, position_ns: int, wall: float) -> bool:
        return goal.outcome(position, 10 * S, wall, goal_tolerance=0.15, time_limit=0.0,
                            controller_timeout=5.0, position_ns=position_ns)

    assert not judged((3.0, 9.4), 8 * S - S // 10, wall=101.1)  # 0.6 m short, 0.1 s older
    assert judged((3.0, 9.95), 8 * S, wall=101.2)  # the step's own odometry: reached
    with pytest.raises(NavigationError, match='0.60 m from the goal'):
        judged((3.0, 9.4), 8 * S, wall=101.2)  # as recent and still short: not reached
    with pytest.raises(NavigationError, match='0.60 m from the goal'):
        judged((3.0, 9.4), 7 * S, wall=106.5)  # no newer odometry for controller_timeout
    # a later "reached" state does not move the stamp waited for
    goal.state(StateView(OURS, 2, 3, True, stamp_ns=9 * S), wall=101.3)
    assert judged((3.0, 9.95), 8 * S, wall=101.4)


def test_replans_the_controller_takes_are_counted() -> None:
    goal = progress()
    goal.state(StateView(OURS, 1, 3, False), wall=100.5)
    replan = [(0.0, 0.0), (3.0, 7.0), (3.0, 10.0)]  # from (3, 4): 3 m to (3, 7), then 3 m
    goal.waypoints_received(9 * S, replan)
    goal.waypoints_received(OURS, PLAN)  # our own plan seen on the topic: not a replan
    assert goal.number_of_replans == 0  # not taken by the controller yet
    goal.state(StateView(9 * S, 0, 3, False), wall=100.6)
    goal.state(StateView(9 * S, 1, 3, False), wall=100.7)
    assert goal.number_of_replans == 1
    assert goal.feedback((3.0, 4.0), 1.0, 6 * S).distance_remaining == pytest.approx(6.0)


def test_reaching_the_end_of_a_plan_elsewhere_is_not_success() -> None:
    goal = progress()
    goal.waypoints_received(9 * S, [(0.0, 0.0), (8.0, 0.0)])
    goal.state(StateView(9 * S, 1, 2, True), wall=100.5)
    with pytest.raises(NavigationError, match=r'end of its plan .* from the goal'):
        outcome(goal, (8.0, 0.0))


def test_an_empty_plan_from_someone_else_fails_the_goal() -> None:
    goal = progress()
    goal.waypoints_received(9 * S, [])
    goal.state(StateView(9 * S, 0, 0, False), wall=100.5)
    with pytest.raises(ControllerFailed, match='empty plan'):
        outcome(goal, (0.0, 0.0))


def test_time_limit_and_a_silent_controller() -> None:
    goal = progress()
    goal.state(StateView(OURS, 0, 3, False), wall=100.5)
    assert not outcome(goal, (0.0, 0.0), now_ns=12 * S, time_limit=10.0)  # 10 s: not yet over
    with pytest.raises(NavigationTimeout, match=r'time_limit \(10 s of sim time\)'):
        outcome(goal, (0.0, 0.0), now_ns=12 * S + 1, time_limit=10.0)
    with pytest.raises(ControllerFailed, match='no state from the controller for 5.1 s'):
        outcome(goal, (0.0, 0.0), wall=105.6)
    silent = progress()
    with pytest.raises(ControllerFailed, match='no state from the controller'):
        outcome(silent, (0.0, 0.0), wall=105.5)
    stale = progress()  # states keep coming, but of another plan
    stale.state(StateView(3 * S, 0, 2, False), wall=105.2)
    with pytest.raises(ControllerFailed, match='did not take the plan within 5 s'):
        outcome(stale, (0.0, 0.0), wall=105.4)
