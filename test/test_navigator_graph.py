"""The navigator through rclpy's ActionClient: success with feedback and markers, cancel,
preemption, replans, and goals that end ABORTED with their reason.

Each test starts a complete robot (motors, robot, controller, planner, navigator) as processes.
Truth: the robot's own odometry (reached = inside the goal tolerance), the controller's states
(what it commands, which plan it follows), the planner's plan on waypoints, and distances
worked out from those messages here (polyline lengths), not by the navigator's core.
"""

from __future__ import annotations

import math
import threading
import time

import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker, MarkerArray

from wmr_msgs.action import NavigateToPose
from wmr_msgs.msg import ControllerState

from support.robots import TIMEOUT, SimRobot

pytestmark = pytest.mark.graph

SUCCEEDED, CANCELED, ABORTED = 4, 5, 6  # action_msgs/GoalStatus
Result = NavigateToPose.Result
START = (1.0, 1.0)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEEP = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def polyline(points) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:]))


class Goal:
    """One goal sent through the ActionClient: its handle, feedback and result."""

    def __init__(self, probe, client: ActionClient, x: float, y: float, *, law: str = '',
                 planner_id: str = '', frame: str = 'map') -> None:
        self.probe = probe
        self.feedback: list[NavigateToPose.Feedback] = []
        goal = NavigateToPose.Goal(law=law, planner_id=planner_id)
        goal.pose.header.frame_id = frame
        goal.pose.pose.position.x, goal.pose.pose.position.y = x, y
        goal.pose.pose.orientation.w = 1.0
        future = client.send_goal_async(goal, feedback_callback=self._feedback)
        probe.wait_for(future.done, TIMEOUT, f'goal ({x}, {y}) answered')
        self.handle = future.result()
        assert self.handle.accepted  # every goal is accepted; a bad one ends ABORTED
        self.result_future = self.handle.get_result_async()

    def _feedback(self, message) -> None:
        self.feedback.append(message.feedback)

    def result(self):
        self.probe.wait_for(self.result_future.done, TIMEOUT, 'the goal ending')
        answer = self.result_future.result()
        return answer.status, answer.result


class Watch:
    """The probe's view: odometry, controller states, plans, markers; the action client."""

    def __init__(self, probe) -> None:
        node = probe.node
        self.lock = threading.Lock()
        self.odom: list[Odometry] = []
        self.states: list[ControllerState] = []
        self.waypoints: list[Path] = []
        self.markers: list[MarkerArray] = []
        node.create_subscription(Odometry, '/odom', self.odom.append, DEEP)
        node.create_subscription(ControllerState, '/controller/state', self.states.append, DEEP)
        node.create_subscription(Path, '/waypoints', self.waypoints.append, LATCHED)
        node.create_subscription(MarkerArray, '/navigator/markers', self.markers.append, LATCHED)
        self.client = ActionClient(node, NavigateToPose, '/navigate_to_pose')
        self.replan_pub = node.create_publisher(Path, '/waypoints', LATCHED)

    def position(self) -> tuple[float, float]:
        position = self.odom[-1].pose.pose.position
        return position.x, position.y

    def final_position(self, probe, goal: Goal) -> tuple[float, float]:
        """The latest odometry once this probe has read the controller's goal_reached state
        and the odometry of that instant (a busy probe reads its deep queues behind the robot,
        and the goal's last feedback can arrive after its result)."""
        def reached():
            return next((s for s in self.states if s.goal_reached and s.waypoint_count > 0),
                        None)
        probe.wait_for(lambda: reached() is not None, TIMEOUT, 'the goal_reached state')
        last = seconds(reached().header.stamp)
        probe.wait_for(lambda: seconds(self.odom[-1].header.stamp) >= last, TIMEOUT,
                       'the odometry of the goal_reached state')
        return self.position()


def start_robot(graph, probe, obstacles: int = 5, real_time_factor: float = 4.0,
                **navigator) -> tuple[SimRobot, Watch]:
    watch = Watch(probe)
    heading = math.atan2(20.0 - START[1], 20.0 - START[0])
    robot = SimRobot.start(graph, pose=(*START, heading), real_time_factor=real_time_factor,
                           planner={
        'obstacles': obstacles, 'scenario_seed': 1}, navigator={'planner_seed': 1, **navigator})
    robot.wait_until_matched(probe, minimum={'odom': 4, 'controller/state': 2})
    assert watch.client.wait_for_server(timeout_sec=TIMEOUT)
    robot.unpause(probe)  # the navigator plans from the odometry: let sim time run
    probe.wait_for(lambda: len(watch.states) > 10, TIMEOUT, 'the controller answering ticks')
    return robot, watch


def test_a_goal_succeeds_with_feedback_markers_and_the_law_it_names(graph, ros_probe) -> None:
    robot, watch = start_robot(graph, ros_probe)
    goal = Goal(ros_probe, watch.client, 20.0, 20.0, law='f5mpi', planner_id='aco')
    status, result = goal.result()
    assert (status, result.error_code, result.error_msg) == (SUCCEEDED, Result.NONE, '')
    assert math.dist(watch.final_position(ros_probe, goal), (20.0, 20.0)) <= 0.15

    plans = [p for p in watch.waypoints if p.poses]
    assert len(plans) == 1  # the navigator's plan (it asks the planner not to send one)
    plan = [(p.pose.position.x, p.pose.position.y) for p in plans[0].poses]
    assert len(plan) > 2 and math.dist(plan[0], START) < 1e-9 and plan[-1] == (20.0, 20.0)
    driven = [s for s in watch.states if s.plan_stamp == plans[0].header.stamp]
    assert driven and {s.law for s in driven} == {'f5mpi'}

    feedback = goal.feedback
    assert len(feedback) >= 5
    first, last = feedback[0], feedback[-1]
    assert first.distance_remaining == pytest.approx(polyline(plan), abs=0.3)
    assert last.distance_remaining < 0.5
    assert all(f.number_of_replans == 0 for f in feedback)
    assert all(f.current_pose.header.frame_id == 'map' for f in feedback)
    times = [seconds(f.navigation_time) for f in feedback]
    assert times == sorted(times) and times[-1] > 4.0  # 29 m at <= 6 m/s: more than 4.8 s
    # the probe reads its deep queues behind the robot: let it read the odometry up to the
    # last feedback's stamp before comparing
    last_stamp = max(seconds(f.current_pose.header.stamp) for f in feedback)
    ros_probe.wait_for(lambda: seconds(watch.odom[-1].header.stamp) >= last_stamp, TIMEOUT,
                       'the odometry of the last feedback')
    measured = {(o.pose.pose.position.x, o.pose.pose.position.y, seconds(o.header.stamp))
                for o in watch.odom}
    for f in feedback:
        # the feedback pose is an odometry pose, stamped as that odometry was
        pose = f.current_pose.pose.position
        assert (pose.x, pose.y, seconds(f.current_pose.header.stamp)) in measured
        if seconds(f.estimated_time_remaining) > 0:
            speed = f.distance_remaining / seconds(f.estimated_time_remaining)
            assert 0.01 < speed <= 6.0 + 1e-6  # the wheel-speed limit bounds the body speed
    # distance remaining falls as the robot drives (corners: at most a tick's travel back)
    assert all(b.distance_remaining <= a.distance_remaining + 0.1
               for a, b in zip(feedback, feedback[1:]))

    (markers,) = [m for m in watch.markers if m.markers][-1:]
    by_ns = {marker.ns: marker for marker in markers.markers}
    assert set(by_ns) == {'plan', 'waypoints', 'footprint'}
    assert by_ns['plan'].type == Marker.LINE_STRIP and by_ns['plan'].header.frame_id == 'map'
    assert [(p.x, p.y) for p in by_ns['plan'].points] == plan
    assert [(p.x, p.y) for p in by_ns['waypoints'].points] == plan
    footprint = by_ns['footprint']
    assert footprint.header.frame_id == 'base_link' and footprint.frame_locked
    assert all(math.hypot(p.x, p.y) == pytest.approx(0.3) for p in footprint.points)


def test_cancel_stops_the_robot_at_the_next_control_step(graph, ros_probe) -> None:
    robot, watch = start_robot(graph, ros_probe)
    goal = Goal(ros_probe, watch.client, 20.0, 20.0)
    ros_probe.wait_for(lambda: len(goal.feedback) > 3 and goal.feedback[-1].current_pose
                       .pose.position.x > 3.0, TIMEOUT, 'the robot under way')
    # hold sim time, so that the instant of the cancel is exact in sim time
    robot.set_parameter(ros_probe, 'robot', 'paused', True)

    def still() -> bool:
        count = len(watch.states)
        time.sleep(0.5)
        return len(watch.states) == count
    ros_probe.wait_for(still, TIMEOUT, 'sim time held')
    held = seconds(watch.states[-1].header.stamp)
    cancel = goal.handle.cancel_goal_async()
    ros_probe.wait_for(cancel.done, TIMEOUT, 'the cancel answered')
    status, result = goal.result()
    assert (status, result.error_code) == (CANCELED, Result.NONE)
    ros_probe.wait_for(lambda: any(not p.poses for p in watch.waypoints), TIMEOUT,
                       'the empty plan')
    robot.unpause(ros_probe)
    ros_probe.wait_for(lambda: seconds(watch.states[-1].header.stamp) > held + 1.0, TIMEOUT,
                       'a second of sim time after the cancel')
    before = [s for s in watch.states if seconds(s.header.stamp) <= held]
    after = [s for s in watch.states if seconds(s.header.stamp) > held]
    assert before[-1].left_command != 0.0 or before[-1].right_command != 0.0  # it was driving
    # the first control step after the cancel (one period later) and every one after: zero
    assert seconds(after[0].header.stamp) == pytest.approx(held + 0.01, abs=1e-9)
    assert all(s.left_command == 0.0 and s.right_command == 0.0 and s.waypoint_count == 0
               for s in after)
    speed = watch.odom[-1].twist.twist
    assert abs(speed.linear.x) < 1e-3 and abs(speed.angular.z) < 1e-3  # at rest


def test_a_new_goal_preempts_the_running_one_and_replans_are_counted(graph,
                                                                     ros_probe) -> None:
    robot, watch = start_robot(graph, ros_probe, obstacles=0)
    first = Goal(ros_probe, watch.client, 20.0, 20.0)
    ros_probe.wait_for(lambda: len(first.feedback) > 2 and first.feedback[-1].current_pose
                       .pose.position.x > 3.0, TIMEOUT, 'the first goal under way')
    second = Goal(ros_probe, watch.client, 16.0, 4.0)
    status, result = first.result()
    assert (status, result.error_code) == (ABORTED, Result.PREEMPTED)
    assert 'preempted by goal' in result.error_msg
    # the second goal is driven; a replan to the same goal (published by someone else, as
    # issue 12's planner will) is followed and counted
    ros_probe.wait_for(lambda: len(second.feedback) > 2, TIMEOUT, 'the second goal under way')
    x, y = watch.position()
    replan = Path()
    replan.header.frame_id = 'map'
    replan.header.stamp = watch.states[-1].header.stamp
    for px, py in ((x, y), (x + 0.5 * (16.0 - x), 2.0), (16.0, 4.0)):
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = px, py
        replan.poses.append(pose)
    watch.replan_pub.publish(replan)
    status, result = second.result()
    assert (status, result.error_code) == (SUCCEEDED, Result.NONE)
    assert math.dist(watch.final_position(ros_probe, second), (16.0, 4.0)) <= 0.15
    assert second.feedback[-1].number_of_replans == 1
    # the robot turned to the new goal without stopping: no empty plan was sent, and no
    # control step of the three plans commanded zero before the second goal was reached
    assert all(p.poses for p in watch.waypoints) and len(watch.waypoints) == 3
    stamps = {(p.header.stamp.sec, p.header.stamp.nanosec) for p in watch.waypoints}
    driving = [s for s in watch.states if (s.plan_stamp.sec, s.plan_stamp.nanosec) in stamps
               and not s.goal_reached]
    assert {(s.plan_stamp.sec, s.plan_stamp.nanosec) for s in driving} == stamps
    assert all(s.left_command != 0.0 or s.right_command != 0.0 for s in driving)


def test_bad_goals_end_aborted_with_the_reason_and_the_drive_goes_on(graph,
                                                                     ros_probe) -> None:
    import numpy as np

    from wmr_planner.grid import PlanningGrid
    from wmr_planner.maps import thesis_scenario

    scenario = thesis_scenario(5, 1)
    iy, ix = np.argwhere(np.asarray(PlanningGrid(scenario.occupancy).lethal))[0]
    occupied = scenario.occupancy.cell_to_world((int(ix), int(iy)))
    cases = [  # (goal, expected code, words of the reason)
        (dict(x=math.nan, y=5.0), Result.INVALID_GOAL, 'nan is not finite'),
        (dict(x=5.0, y=5.0, frame='base_link'), Result.TF_ERROR, "goal frame 'base_link'"),
        (dict(x=5.0, y=5.0, law='f9m'), Result.INVALID_LAW, "law 'f9m' is not one of"),
        (dict(x=5.0, y=5.0, planner_id='dijkstra'), Result.INVALID_PLANNER,
         'INVALID_PLANNER (201)'),
        (dict(x=50.0, y=50.0), Result.INVALID_GOAL, 'GOAL_OUTSIDE_MAP (204)'),
        (dict(x=occupied[0], y=occupied[1]), Result.NO_VALID_PATH, 'GOAL_OCCUPIED (206)'),
    ]
    # real time: the bad goals are answered while the good one drives (if the machine is so
    # slow that they are not, what is asserted still holds)
    robot, watch = start_robot(graph, ros_probe, real_time_factor=1.0)
    good = Goal(ros_probe, watch.client, 20.0, 20.0)
    ros_probe.wait_for(lambda: len(good.feedback) > 1, TIMEOUT, 'the good goal under way')
    bad = [Goal(ros_probe, watch.client, goal.pop('x'), goal.pop('y'), **goal)
           for goal, _code, _words in cases]
    for goal, (_goal, code, words) in zip(bad, cases):
        status, result = goal.result()
        assert (status, result.error_code) == (ABORTED, code), result.error_msg
        assert words in result.error_msg
    status, result = good.result()  # and it was not disturbed
    assert (status, result.error_code) == (SUCCEEDED, Result.NONE)
    assert math.dist(watch.final_position(ros_probe, good), (20.0, 20.0)) <= 0.15
    assert len(watch.waypoints) == 1  # only the good goal's plan reached the controller
    assert all(f.number_of_replans == 0 for f in good.feedback)


def test_without_odometry_or_planner_the_goal_ends_with_the_reason(graph, ros_probe) -> None:
    watch = Watch(ros_probe)
    graph.start('wmr_control', 'navigator', name='navigator',
                parameters={'odom_timeout': 1.0, 'planner_timeout': 1.0})
    assert watch.client.wait_for_server(timeout_sec=TIMEOUT)
    status, result = Goal(ros_probe, watch.client, 3.0, 4.0).result()
    assert (status, result.error_code) == (ABORTED, Result.UNKNOWN)
    assert 'no odometry on /odom' in result.error_msg
    odom = Odometry()
    odom.header.frame_id = 'odom'
    odom.pose.pose.orientation.w = 1.0
    publisher = ros_probe.node.create_publisher(Odometry, '/odom', 10)
    ros_probe.wait_for(lambda: publisher.get_subscription_count() >= 1, TIMEOUT, 'odom matched')
    publisher.publish(odom)
    status, result = Goal(ros_probe, watch.client, 3.0, 4.0).result()
    assert (status, result.error_code) == (ABORTED, Result.PLANNER_UNAVAILABLE)
    assert '/plan_path did not answer' in result.error_msg
    assert graph.processes[0].alive()


def test_a_plan_answered_after_the_resend_is_taken(graph, ros_probe, ros_domain) -> None:
    """A planner that uses more than the navigator's 5 s resend wait (its own budget is 5 s
    and it overruns a little) is not abandoned: its answer to the first request is taken.
    The stand-in planner answers the first request after 7 s with a plan to (3, 4) and holds
    the resent one until the test ends; the plan reaching /waypoints is the truth."""
    from wmr_msgs.srv import PlanPath

    from support.ros import RosProbe

    release = threading.Event()
    requests: list[float] = []

    def plan(request, response):
        requests.append(time.monotonic())
        if len(requests) > 1:
            release.wait(30.0)  # a resent request: never answered within the test
            return response
        time.sleep(7.0)
        for x, y in ((0.0, 0.0), (3.0, 4.0)):
            pose = PoseStamped()
            pose.header.frame_id = 'map'
            pose.pose.position.x, pose.pose.position.y = x, y
            pose.pose.orientation.w = 1.0
            response.path.poses.append(pose)
        response.path.header.frame_id = 'map'
        response.length = 5.0
        return response

    planner = RosProbe(ros_domain, name='planner')
    try:
        planner.node.create_service(PlanPath, '/plan_path', plan)
        watch = Watch(ros_probe)
        graph.start('wmr_control', 'navigator', name='navigator',
                    parameters={'planner_timeout': 12.0, 'controller_timeout': 1.0})
        assert watch.client.wait_for_server(timeout_sec=TIMEOUT)
        odom = Odometry()
        odom.header.frame_id = 'odom'
        odom.pose.pose.orientation.w = 1.0
        publisher = ros_probe.node.create_publisher(Odometry, '/odom', 10)
        ros_probe.wait_for(lambda: publisher.get_subscription_count() >= 1, TIMEOUT,
                           'odom matched')
        publisher.publish(odom)
        status, result = Goal(ros_probe, watch.client, 3.0, 4.0).result()
        # no controller runs: the goal ends on it, after the plan was taken and sent
        assert (status, result.error_code) == (ABORTED, Result.CONTROLLER_FAILED), \
            result.error_msg
        assert len(requests) == 2 and requests[1] - requests[0] >= 4.5  # it was resent
        ros_probe.wait_for(lambda: watch.waypoints, TIMEOUT, 'the plan on /waypoints')
        sent = watch.waypoints[0]  # then the empty plan that stops the controller at the abort
        assert [(p.pose.position.x, p.pose.position.y) for p in sent.poses] == \
            [(0.0, 0.0), (3.0, 4.0)]
    finally:
        release.set()
        planner.close()
