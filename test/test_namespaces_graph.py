"""Two complete robots in one ROS domain, /r1 and /r2, each reaching its own goal.

Each robot is motors, robot, controller and planner in its own namespace (``-r __ns``) with its
own sim clock (``/clock`` remapped to ``/rN/clock``: both simulators publish a clock, and
rclpy's time source reads the absolute ``/clock``). Nothing crosses between them: each plans on
its own map, drives on its own clock, and the root names (/odom, /clock, /wheel_cmd, ...) stay
empty. Truth for "reached": each robot's own odometry inside the controller's goal tolerance of
its own goal, which is far from the other's.
"""

from __future__ import annotations

import math

import pytest
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from wmr_msgs.msg import ControllerState
from wmr_msgs.srv import PlanPath
from wmr_sim.graph import NodeGraph

from support.robots import TIMEOUT, SimRobot

pytestmark = pytest.mark.graph

TOLERANCE = 0.1  # [m] the controller's goal_tolerance
# (namespace, scenario (obstacles, seed), start, goal): the thesis map with different obstacles
ROBOTS = [('/r1', (5, 1), (1.0, 1.0), (20.0, 20.0)),
          ('/r2', (0, 1), (18.0, 3.0), (3.0, 17.0))]


class Watch:
    """One robot's topics, seen from the probe (default namespace, absolute names)."""

    def __init__(self, node, namespace: str) -> None:
        deep = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self.odom: list[Odometry] = []
        self.states: list[ControllerState] = []
        self.clock: list[Clock] = []
        node.create_subscription(Odometry, f'{namespace}/odom', self.odom.append, deep)
        node.create_subscription(ControllerState, f'{namespace}/controller/state',
                                 self.states.append, deep)
        node.create_subscription(Clock, f'{namespace}/clock', self.clock.append, deep)
        self.plan_client = node.create_client(PlanPath, f'{namespace}/plan_path')

    def reached(self) -> bool:
        return any(s.goal_reached and s.waypoint_count > 1 for s in self.states)


def test_two_namespaced_robots_share_a_domain_and_each_reaches_its_goal(
        ros_domain, ros_probe, tmp_path) -> None:
    graphs = [NodeGraph(tmp_path / namespace.strip('/'), domain_id=ros_domain,
                        namespace=namespace) for namespace, *_rest in ROBOTS]
    try:
        robots, watches = [], []
        for graph, (namespace, (obstacles, seed), start, goal) in zip(graphs, ROBOTS):
            heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
            robots.append(SimRobot.start(graph, pose=(*start, heading), real_time_factor=4.0,
                                         planner={'obstacles': obstacles,
                                                  'scenario_seed': seed}))
            watches.append(Watch(ros_probe.node, namespace))
        for robot in robots:
            robot.wait_until_matched(ros_probe, minimum={'odom': 3})
        for watch, (namespace, _scenario, start, goal) in zip(watches, ROBOTS):
            request = PlanPath.Request(use_start=True, send_waypoints=True, planner_id='aco',
                                       seed=1)
            for pose, (x, y) in ((request.start, start), (request.goal, goal)):
                pose.header.frame_id = 'map'
                pose.pose.position.x, pose.pose.position.y = x, y
                pose.pose.orientation.w = 1.0
            response = ros_probe.call(watch.plan_client, request, timeout=TIMEOUT,
                                      resend_after=20.0)
            assert response.error_code == PlanPath.Response.NONE, (namespace, response.error_msg)
        for robot in robots:
            robot.unpause(ros_probe)
        for watch, (namespace, *_rest) in zip(watches, ROBOTS):
            ros_probe.wait_for(watch.reached, TIMEOUT, f'{namespace} reaching its goal')

        for watch, (namespace, _scenario, start, goal), other in zip(
                watches, ROBOTS, reversed(ROBOTS)):
            final = watch.odom[-1].pose.pose.position
            assert math.dist((final.x, final.y), goal) <= TOLERANCE + 0.05, namespace
            assert math.dist((final.x, final.y), other[3]) > 10.0
            first = watch.odom[0].pose.pose.position
            assert math.dist((first.x, first.y), start) < 1e-9, namespace
            # each controller was driven by its own clock: its states are stamped on it
            ticks = {(c.clock.sec, c.clock.nanosec) for c in watch.clock}
            assert all((s.header.stamp.sec, s.header.stamp.nanosec) in ticks
                       for s in watch.states[:200])
        # the two clocks are two clocks: different lengths of drive, different last ticks
        assert watches[0].clock[-1].clock != watches[1].clock[-1].clock
        node = ros_probe.node
        for root in ('/clock', '/odom', '/wheel_cmd', '/joint_states', '/controller/state',
                     '/waypoints', '/tf'):
            assert node.count_publishers(root) == 0, root
        for namespace, *_rest in ROBOTS:
            assert node.count_publishers(f'{namespace}/clock') == 1
            assert node.count_publishers(f'{namespace}/joint_states') == 2
        services = {name for name, _types in node.get_service_names_and_types()}
        assert {'/r1/plan_path', '/r2/plan_path', '/r1/controller/set_parameters',
                '/r2/robot/set_parameters'} <= services
        assert '/plan_path' not in services
    except BaseException:
        for graph in graphs:
            for process in graph.processes:
                print(f'----- {graph.namespace} {process.label} (exit {process.returncode})')
                print(process.output()[-3000:])
        raise
    finally:
        for graph in graphs:
            codes = graph.stop_all()
            assert all(code == 0 for code in codes.values()), codes
