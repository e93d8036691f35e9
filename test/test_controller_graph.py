"""The controller in the node graph: controller, motor_left, motor_right, robot as processes.

Truth is the batch simulator running the same WaypointFollower core
(wmr_control.evaluation) with the graph's one-tick command latency. Sim time is
lock-stepped (the robot owns /clock; the motors wait for the controller's answer to each
tick), so the run does not depend on machine load; wall-clock timeouts are generous
upper bounds only.
"""

from __future__ import annotations

import math
import pathlib
import re
import time

import pytest
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from wmr_control.evaluation import run_goal
from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.params import CLOCK_PERIOD

pytestmark = pytest.mark.graph

PARAMS_FILE = (pathlib.Path(get_package_share_directory('wmr_sim')) / 'config'
               / 'thesis_robot.yaml')
TIMEOUT = 180.0  # [s] wall; discovery and start-up on a loaded 2-core machine can be slow
TOLERANCE = 0.1  # [m] the controller's default goal_tolerance


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _heading(odom: Odometry) -> float:
    q = odom.pose.pose.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class ControllerProbe:
    """Records /odom, /controller/state and /wheel_cmd; sends goals and parameters."""

    def __init__(self, probe) -> None:
        self.probe = probe
        node = probe.node
        deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.odom: list[Odometry] = []
        self.states: list[ControllerState] = []
        self.commands: list[WheelSpeeds] = []
        self.subscriptions = [
            node.create_subscription(Odometry, '/odom', self.odom.append, deep),
            node.create_subscription(ControllerState, '/controller/state', self.states.append,
                                     deep),
            node.create_subscription(WheelSpeeds, '/wheel_cmd', self.commands.append, deep)]
        self.goal_pub = node.create_publisher(PoseStamped, '/goal_pose', QoSProfile(depth=10))
        self.path_pub = node.create_publisher(Path, '/waypoints', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.odom_pub = node.create_publisher(Odometry, '/odom', QoSProfile(depth=10))
        self.set_client = node.create_client(SetParameters, '/controller/set_parameters')
        self.get_client = node.create_client(GetParameters, '/controller/get_parameters')

    def wait_for_lock_step(self) -> None:
        """The controller answers every 10 ms tick (the motors then wait for its answers)."""
        def regular() -> bool:
            stamps = [round(_seconds(s.header.stamp) / CLOCK_PERIOD) for s in self.states[-30:]]
            return len(stamps) == 30 and stamps == list(range(stamps[0], stamps[0] + 30))
        self.probe.wait_for(regular, TIMEOUT, 'the controller answering every tick')

    def wait_until_matched(self) -> None:
        def matched() -> bool:
            return (self.goal_pub.get_subscription_count() >= 1
                    and self.path_pub.get_subscription_count() >= 1
                    and all(sub.get_publisher_count() >= 1 for sub in self.subscriptions))
        self.probe.wait_for(matched, TIMEOUT, 'probe matched with controller and robot')

    def unpause_robot(self) -> None:
        client = self.probe.node.create_client(SetParameters, '/robot/set_parameters')
        request = SetParameters.Request(
            parameters=[Parameter('paused', value=False).to_parameter_msg()])
        response = self.probe.call(client, request, timeout=TIMEOUT)
        assert response.results[0].successful, response.results[0].reason

    def send_goal(self, x: float, y: float) -> int:
        """Publish a goal; returns how many states had been received before it."""
        before = len(self.states)
        goal = PoseStamped()
        goal.header.frame_id = 'odom'
        goal.pose.position.x, goal.pose.position.y = x, y
        goal.pose.orientation.w = 1.0
        self.goal_pub.publish(goal)
        return before

    def set_parameter(self, name: str, value) -> tuple[bool, str]:
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        result = self.probe.call(self.set_client, request, timeout=TIMEOUT).results[0]
        return result.successful, result.reason

    def get_parameter(self, name: str):
        response = self.probe.call(self.get_client, GetParameters.Request(names=[name]),
                                   timeout=TIMEOUT)
        return response.values[0].string_value

    def drive_start(self, goal: tuple[float, float], after: int) -> int:
        """Index of the first state of the new plan (its stamp is when the drive starts)."""
        def started() -> bool:
            return any(self._is_plan(state, goal) for state in self.states[after:])
        self.probe.wait_for(started, TIMEOUT, f'controller following the goal {goal}')
        return next(k for k in range(after, len(self.states))
                    if self._is_plan(self.states[k], goal))

    @staticmethod
    def _is_plan(state: ControllerState, goal: tuple[float, float]) -> bool:
        return state.waypoint_count == 1 and not state.goal_reached and state.distance_error > 0.2

    def wait_reached(self, after: int, what: str) -> ControllerState:
        self.probe.wait_for(lambda: any(s.goal_reached for s in self.states[after:]), TIMEOUT,
                            what)
        return next(s for s in self.states[after:] if s.goal_reached)

    def reach_time(self, goal: tuple[float, float], start: float) -> float:
        """Sim time from ``start`` to the first /odom inside the tolerance disc."""
        for odom in self.odom:
            t = _seconds(odom.header.stamp)
            position = odom.pose.pose.position
            if t > start and math.hypot(position.x - goal[0],
                                        position.y - goal[1]) < TOLERANCE:
                return t - start
        raise AssertionError(f'no /odom inside the disc around {goal}')

    def latest_pose(self) -> tuple[float, float, float]:
        odom = self.odom[-1]
        position = odom.pose.pose.position
        return position.x, position.y, _heading(odom)


def start_graph(graph) -> None:
    for side in ('left', 'right'):
        graph.start('wmr_sim', 'motor', name=f'motor_{side}', params_file=PARAMS_FILE,
                    parameters={'side': side, 'use_sim_time': True, 'command_wait': 5.0})
    graph.start('wmr_sim', 'robot', name='robot', params_file=PARAMS_FILE,
                parameters={'real_time_factor': 4.0, 'paused': True, 'publish_rate': 100.0})
    graph.start('wmr_control', 'controller', name='controller',
                parameters={'use_sim_time': True, 'law': 'f3mpi'})


def test_controller_drives_the_graph_like_the_batch_simulator(graph, ros_probe) -> None:
    probe = ControllerProbe(ros_probe)
    start_graph(graph)
    controller = graph.processes[-1]
    probe.wait_until_matched()
    # the motors must hear the controller before sim time runs, or they do not wait for it:
    # its /wheel_cmd publisher matched with both motors and this probe
    def wheel_cmd_matched() -> bool:
        counts = re.findall(r'/wheel_cmd: (\d+) subscription\(s\) matched', controller.output())
        return bool(counts) and max(map(int, counts)) >= 3
    probe.probe.wait_for(wheel_cmd_matched, TIMEOUT,
                         'controller /wheel_cmd matched with both motors and the probe')
    probe.unpause_robot()
    probe.wait_for_lock_step()

    # 1. a /goal_pose of (10, 10) with f3mpi, against the batch simulator
    goal = (10.0, 10.0)
    after = probe.drive_start(goal, probe.send_goal(*goal))
    start = _seconds(probe.states[after].header.stamp)
    reached = probe.wait_reached(after, 'goal (10, 10) reached')
    assert reached.law == 'f3mpi'
    graph_time = probe.reach_time(goal, start)
    batch = run_goal('f3mpi', goal, command_latency=CLOCK_PERIOD)
    assert batch.metrics.reached
    assert graph_time == pytest.approx(batch.metrics.reach_time, rel=0.05)

    # after the goal: zero wheel commands and goal_reached, every control step
    done = _seconds(reached.header.stamp)
    probe.probe.wait_for(lambda: _seconds(probe.states[-1].header.stamp) > done + 0.5,
                         TIMEOUT, 'states after the goal')
    later = [s for s in probe.states if _seconds(s.header.stamp) > done]
    assert all(s.goal_reached and s.left_command == 0.0 and s.right_command == 0.0
               for s in later)
    commands = [c for c in probe.commands if _seconds(c.header.stamp) > done]
    assert commands and all((c.left, c.right) == (0.0, 0.0) for c in commands)
    assert all(c.header.frame_id == 'base_link' for c in commands)

    # 2. a run-time law change takes effect: the next goal is driven by f5mpid, as the
    # batch simulator predicts from the pose the robot stopped at (and not as f3mpi would)
    ok, reason = probe.set_parameter('law', 'f5mpid')
    assert ok, reason
    second = (4.0, 12.0)
    rest = probe.latest_pose()  # at rest since the goal was reached
    after = probe.drive_start(second, probe.send_goal(*second))
    start = _seconds(probe.states[after].header.stamp)
    reached = probe.wait_reached(after, 'goal (4, 12) reached with f5mpid')
    assert reached.law == 'f5mpid'
    assert {s.law for s in probe.states[after:]} == {'f5mpid'}
    graph_time = probe.reach_time(second, start)
    with_new_law = run_goal('f5mpid', second, initial_pose=rest, command_latency=CLOCK_PERIOD)
    with_old_law = run_goal('f3mpi', second, initial_pose=rest, command_latency=CLOCK_PERIOD)
    assert graph_time == pytest.approx(with_new_law.metrics.reach_time, rel=0.05)
    assert abs(with_old_law.metrics.reach_time - with_new_law.metrics.reach_time) \
        > 0.1 * with_new_law.metrics.reach_time  # the two laws are distinguishable here

    # 3. an invalid law is rejected with the valid names; the node keeps running on f5mpid
    ok, reason = probe.set_parameter('law', 'f9m')
    assert not ok
    assert "law 'f9m' is not one of" in reason and 'f3mpi' in reason and 'f7mpid' in reason
    assert probe.get_parameter('law') == 'f5mpid'
    ok, reason = probe.set_parameter('goal_tolerance', -1.0)
    assert not ok and 'goal_tolerance' in reason

    # 4. a NaN goal, NaN odometry, a plan with a NaN waypoint and a goal in a foreign
    # frame are rejected; nothing non-finite reaches the wheels, the plan is kept
    count = len(probe.states)
    probe.send_goal(math.nan, 3.0)
    bad = Odometry()
    bad.header.frame_id = 'odom'
    bad.pose.pose.position.x = math.inf
    bad.pose.pose.orientation.w = 1.0
    probe.odom_pub.publish(bad)
    bad_plan = Path()
    bad_plan.header.frame_id = 'odom'
    for x, y in ((1.0, 1.0), (math.nan, 2.0)):
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        bad_plan.poses.append(pose)
    probe.path_pub.publish(bad_plan)
    foreign = PoseStamped()
    foreign.header.frame_id = 'base_link'
    foreign.pose.position.x = 1.0
    probe.goal_pub.publish(foreign)
    warnings = ('ignoring goal (nan, 3.0): nan is not finite',
                'ignoring odometry with an unusable pose: inf is not finite',
                'ignoring waypoints with unusable points at [1] (nan is not finite)',
                "ignoring goal in frame 'base_link'")
    probe.probe.wait_for(lambda: all(w in controller.output() for w in warnings), TIMEOUT,
                         'the controller warning about every bad input')
    probe.probe.wait_for(lambda: len(probe.states) > count + 50, TIMEOUT,
                         'states after the NaN goal')
    assert controller.alive()
    tail = probe.states[count:]
    assert all(s.goal_reached and s.law == 'f5mpid' for s in tail)
    assert all(math.isfinite(c.left) and math.isfinite(c.right) for c in probe.commands)
    assert all(process.alive() for process in graph.processes)


@pytest.mark.parametrize('parameters,reason', [
    ({'law': 'f9m'}, "law 'f9m' is not one of: p, pi, pid"),
    ({'goal_slowdown_heading': 1.6}, 'goal_stop_heading (1.5 rad) must exceed'),
], ids=['unknown-law', 'inconsistent-governor'])
def test_bad_start_up_parameters_end_with_one_line_error(graph, ros_probe, parameters,
                                                         reason) -> None:
    controller = graph.start('wmr_control', 'controller', name='controller',
                             parameters=parameters)
    ros_probe.wait_for(lambda: not controller.alive(), TIMEOUT, 'the controller exiting')
    assert controller.returncode == 2
    assert f'cannot start: {reason}' in controller.output()
    assert 'Traceback' not in controller.output()


def test_no_odometry_no_wheel_commands(graph, ros_probe) -> None:
    """Without odometry (or with stale odometry) the controller commands nothing.

    The probe plays the robot: it owns /clock and publishes /odom only when told to.
    """
    probe = ControllerProbe(ros_probe)
    clock_pub = ros_probe.node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    controller = graph.start('wmr_control', 'controller', name='controller',
                             parameters={'use_sim_time': True, 'odom_timeout': 0.2})
    ros_probe.wait_for(lambda: probe.goal_pub.get_subscription_count() >= 1
                       and clock_pub.get_subscription_count() >= 1
                       and probe.odom_pub.get_subscription_count() >= 1
                       and probe.subscriptions[2].get_publisher_count() >= 1, TIMEOUT,
                       'probe matched with the controller')
    probe.send_goal(5.0, 0.0)
    sim_ns = 0

    def advance(ticks: int, odom: bool) -> None:
        nonlocal sim_ns
        for _ in range(ticks):
            sim_ns += 10_000_000
            stamp = Time(sec=sim_ns // 1_000_000_000, nanosec=sim_ns % 1_000_000_000)
            if odom:
                message = Odometry()
                message.header.stamp = stamp
                message.header.frame_id = 'odom'
                message.pose.pose.orientation.w = 1.0
                probe.odom_pub.publish(message)
            clock_pub.publish(Clock(clock=stamp))
            time.sleep(0.01)  # [s] wall: lets the controller see each tick

    advance(100, odom=False)  # 1 s of sim time, no odometry
    assert probe.commands == [] and controller.alive()
    advance(50, odom=True)  # odometry arrives: the pending goal is driven
    ros_probe.wait_for(lambda: any(c.right > 0.0 for c in probe.commands), TIMEOUT,
                       'wheel commands once odometry arrives')
    advance(60, odom=False)  # odometry stops: older than odom_timeout, commands stop
    count = len(probe.commands)
    advance(60, odom=False)
    assert len(probe.commands) == count
    assert 'not commanding the wheels' in controller.output()
    assert controller.alive()


# a planner-like plan through 1 m cell centres of a 20 x 20 map (45 and 90 degree corners)
PLAN = [(1.5, 1.5), (2.5, 2.5), (3.5, 3.5), (4.5, 3.5), (5.5, 3.5), (6.5, 4.5), (6.5, 5.5),
        (6.5, 6.5), (5.5, 7.5), (5.5, 8.5), (6.5, 9.5), (7.5, 9.5)]


def _distance_to_polyline(x: float, y: float, points) -> float:
    best = math.inf
    for (ax, ay), (bx, by) in zip(points[:-1], points[1:]):
        dx, dy = bx - ax, by - ay
        t = min(max(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0), 1.0)
        best = min(best, math.hypot(x - ax - t * dx, y - ay - t * dy))
    return best


def test_late_controller_follows_the_latched_waypoints(graph, ros_probe) -> None:
    probe = ControllerProbe(ros_probe)
    path_pub = probe.path_pub  # transient local: created before the controller exists
    plan = Path()
    plan.header.frame_id = 'map'
    for x, y in PLAN:
        pose = PoseStamped()
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.w = 1.0
        plan.poses.append(pose)
    path_pub.publish(plan)  # before the controller exists: it must still get the plan

    for side in ('left', 'right'):
        graph.start('wmr_sim', 'motor', name=f'motor_{side}', params_file=PARAMS_FILE,
                    parameters={'side': side, 'use_sim_time': True, 'command_wait': 5.0})
    graph.start('wmr_sim', 'robot', name='robot', params_file=PARAMS_FILE,
                parameters={'real_time_factor': 4.0, 'paused': True, 'publish_rate': 100.0,
                            'x': 1.5, 'y': 1.5, 'theta': 0.0})
    controller = graph.start('wmr_control', 'controller', name='controller',
                             parameters={'use_sim_time': True, 'law': 'f3mpi'})
    probe.wait_until_matched()
    ros_probe.wait_for(lambda: path_pub.get_subscription_count() >= 1, TIMEOUT,
                       'controller subscribed to /waypoints')

    def wheel_cmd_matched() -> bool:
        counts = re.findall(r'/wheel_cmd: (\d+) subscription\(s\) matched', controller.output())
        return bool(counts) and max(map(int, counts)) >= 3
    ros_probe.wait_for(wheel_cmd_matched, TIMEOUT, 'controller /wheel_cmd matched')
    ros_probe.wait_for(lambda: 'new plan: 12 waypoints' in controller.output(), TIMEOUT,
                       'the latched plan received by the late controller')
    probe.unpause_robot()
    reached = probe.wait_reached(0, 'end of the plan reached')
    assert reached.waypoint_count == len(PLAN) and reached.waypoint_index == len(PLAN) - 1

    deviation = max(_distance_to_polyline(o.pose.pose.position.x, o.pose.pose.position.y, PLAN)
                    for o in probe.odom)
    assert deviation < 0.2  # [m] the driven path stays inside the planned cells
    # (no timing comparison here: the plan is driven from the first tick, before the motors
    # have seen an answer to wait for, so the first commands may land a tick late)

    # an empty plan clears it: no waypoints, zero commands
    count = len(probe.states)
    path_pub.publish(Path())
    probe.probe.wait_for(lambda: any(s.waypoint_count == 0 for s in probe.states[count:]),
                         TIMEOUT, 'the empty plan taking effect')
    cleared = next(k for k in range(count, len(probe.states))
                   if probe.states[k].waypoint_count == 0)
    probe.probe.wait_for(lambda: len(probe.states) > cleared + 20, TIMEOUT, 'states after')
    assert all(s.waypoint_count == 0 and not s.goal_reached and s.left_command == 0.0
               and s.right_command == 0.0 for s in probe.states[cleared:])
