"""The controller drives the simulation through cmd_vel, as it would drive a real base.

controller (command_output cmd_vel) -> cmd_vel (TwistStamped) -> robot (cmd_vel_input, the
diff_drive_controller part) -> wheel_cmd -> motors. Truth: the twists are the controller's own
wheel speeds (its controller/state) through eq. 3.3/3.5 written out here; the wheel commands
the robot sends are those speeds again, stamped alike; and the drive takes what the batch
simulator predicts for the same law with the graph's one-tick latency, as the wheel_cmd graph
does (test_controller_graph.py).
"""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy

from wmr_control.evaluation import run_goal
from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.params import CLOCK_PERIOD, THESIS_ROBOT

from support.robots import TIMEOUT, SimRobot

pytestmark = pytest.mark.graph

GOAL = (10.0, 10.0)  # [m] the thesis's first target
L = THESIS_ROBOT.wheel_separation  # [m] the controller's wheel_separation default


def key(stamp) -> tuple[int, int]:
    return stamp.sec, stamp.nanosec


def seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def test_a_run_driven_through_cmd_vel_reaches_the_goal(graph, ros_probe) -> None:
    node = ros_probe.node
    deep = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    twists: list[TwistStamped] = []
    wheel_cmd: list[WheelSpeeds] = []
    states: list[ControllerState] = []
    odom: list[Odometry] = []
    node.create_subscription(TwistStamped, '/cmd_vel', twists.append, deep)
    node.create_subscription(WheelSpeeds, '/wheel_cmd', wheel_cmd.append, deep)
    node.create_subscription(ControllerState, '/controller/state', states.append, deep)
    node.create_subscription(Odometry, '/odom', odom.append, deep)
    goal_pub = node.create_publisher(PoseStamped, '/goal_pose', 10)

    robot = SimRobot.start(graph, cmd_vel=True, controller={'law': 'f3mpi'})
    robot.wait_until_matched(ros_probe, minimum={'cmd_vel': 2, 'wheel_cmd': 3})
    ros_probe.wait_for(lambda: goal_pub.get_subscription_count() >= 1, TIMEOUT, 'goal matched')
    assert 'commands on /cmd_vel' in robot.processes['controller'].output()
    robot.unpause(ros_probe)
    # the controller answers every tick before the goal: let it, then send the goal
    ros_probe.wait_for(lambda: len(states) > 30, TIMEOUT, 'the controller answering ticks')
    goal = PoseStamped()
    goal.header.frame_id = 'odom'
    goal.pose.position.x, goal.pose.position.y = GOAL
    before = len(states)
    goal_pub.publish(goal)
    ros_probe.wait_for(lambda: any(s.goal_reached and s.waypoint_count == 1
                                   for s in states[before:]), TIMEOUT, f'{GOAL} reached')
    started = next(s for s in states[before:] if s.waypoint_count == 1 and not s.goal_reached)
    start = seconds(started.header.stamp)
    reach = next(seconds(o.header.stamp) - start for o in odom
                 if seconds(o.header.stamp) > start
                 and math.dist((o.pose.pose.position.x, o.pose.pose.position.y), GOAL) < 0.1)
    batch = run_goal('f3mpi', GOAL, command_latency=CLOCK_PERIOD)
    assert batch.metrics.reached
    assert reach == pytest.approx(batch.metrics.reach_time, rel=0.05)

    # every twist is the state's wheel speeds through eq. 3.3 and 3.5, same stamp (the probe
    # compares what it has of both: the controller keeps answering ticks meanwhile)
    ros_probe.wait_for(lambda: len(twists) >= len(states) and len(wheel_cmd) >= len(states),
                       TIMEOUT, 'every command received')
    by_stamp = {key(s.header.stamp): s for s in list(states)}
    compared = [t for t in list(twists) if key(t.header.stamp) in by_stamp]
    assert len(compared) >= len(by_stamp) - 5
    moving = 0
    for twist in compared:
        state = by_stamp[key(twist.header.stamp)]
        left, right = state.left_command, state.right_command
        assert twist.twist.linear.x == pytest.approx((right + left) / 2.0, abs=1e-12)
        assert twist.twist.angular.z == pytest.approx((right - left) / L, abs=1e-12)
        assert (twist.twist.linear.y, twist.twist.linear.z, twist.twist.angular.x,
                twist.twist.angular.y) == (0.0, 0.0, 0.0, 0.0)
        moving += left != right or left != 0.0
    assert moving > 100
    # the robot sends the motors those wheel speeds again, with the twist's stamp
    forwarded = [c for c in list(wheel_cmd) if key(c.header.stamp) in by_stamp]
    assert len(forwarded) >= len(by_stamp) - 5
    for command in forwarded:
        state = by_stamp[key(command.header.stamp)]
        assert (command.left, command.right) == pytest.approx(
            (state.left_command, state.right_command), abs=1e-9)
