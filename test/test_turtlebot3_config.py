"""The TurtleBot3 Burger parameters (src/wmr_control/config/turtlebot3_burger.yaml, README
"Driving a real diff-drive base") drive a simulated base of the Burger's geometry through
cmd_vel, the way they would drive the real robot or turtlebot3_gazebo.

The simulated robot is given the Burger's wheel separation, wheel radius and rim speed limit
(ROBOTIS e-Manual: 0.160 m, 0.033 m, 0.22 m/s) and its base frame; controller, navigator and
planner read only the config file. Truth: the robot's odometry (the goal reached within the
file's tolerance) and every twist on cmd_vel turned back into wheel speeds with the Burger's
0.16 m (eq. 3.3 written out here), which stay within its 0.22 m/s.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.action import ActionClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

from wmr_msgs.action import NavigateToPose

from support.robots import TIMEOUT, SimRobot

CONFIG = Path(get_package_share_directory('wmr_control')) / 'config' / 'turtlebot3_burger.yaml'
BURGER = {'wheel_separation': 0.16, 'wheel_radius': 0.033, 'max_wheel_speed': 0.22}
START, GOAL = (1.0, 1.0), (2.5, 2.0)  # [m] in an empty 20 m map
DEEP = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)


@pytest.mark.unit
def test_the_file_holds_the_burgers_numbers_for_each_node() -> None:
    values = {node: body['ros__parameters'] for node, body in
              yaml.safe_load(CONFIG.read_text()).items()}
    controller = values['controller']
    assert controller['command_output'] == 'cmd_vel'
    assert (controller['wheel_separation'], controller['max_wheel_speed']) == (0.16, 0.22)
    assert values['navigator']['goal_tolerance'] >= controller['goal_tolerance']
    assert values['navigator']['base_frame_id'] == 'base_footprint'
    assert values['planner']['robot_radius'] >= values['navigator']['footprint_radius']


@pytest.mark.graph
def test_the_burger_parameters_drive_a_burger_through_cmd_vel(graph, ros_probe) -> None:
    odom: list[Odometry] = []
    twists: list[TwistStamped] = []
    ros_probe.node.create_subscription(Odometry, '/odom', odom.append, DEEP)
    ros_probe.node.create_subscription(TwistStamped, '/cmd_vel', twists.append, DEEP)
    client = ActionClient(ros_probe.node, NavigateToPose, '/navigate_to_pose')
    heading = math.atan2(GOAL[1] - START[1], GOAL[0] - START[0])
    files = {'controller': CONFIG, 'navigator': CONFIG, 'planner': CONFIG}
    robot = SimRobot.start(graph, pose=(*START, heading), cmd_vel=True, motor=BURGER,
                           robot={**BURGER, 'base_frame_id': 'base_footprint'},
                           planner={'obstacles': 0}, navigator={}, files=files)
    robot.wait_until_matched(ros_probe, minimum={'odom': 3, 'cmd_vel': 2})
    assert client.wait_for_server(timeout_sec=TIMEOUT)
    robot.unpause(ros_probe)
    ros_probe.wait_for(lambda: len(odom) > 5, TIMEOUT, 'odometry')
    assert odom[-1].child_frame_id == 'base_footprint'

    goal = NavigateToPose.Goal()
    goal.pose.header.frame_id = 'map'
    goal.pose.pose.position.x, goal.pose.pose.position.y = GOAL
    goal.pose.pose.orientation.w = 1.0
    sent = client.send_goal_async(goal)
    ros_probe.wait_for(sent.done, TIMEOUT, 'the goal answered')
    ended = sent.result().get_result_async()
    ros_probe.wait_for(ended.done, TIMEOUT, 'the goal ending')
    answer = ended.result()
    assert (answer.status, answer.result.error_code) == (4, NavigateToPose.Result.NONE), \
        answer.result.error_msg  # action_msgs/GoalStatus SUCCEEDED
    stamp = odom[-1].header.stamp
    ros_probe.wait_for(lambda: len(odom) > 0 and (odom[-1].header.stamp.sec, odom[-1]
                       .header.stamp.nanosec) > (stamp.sec, stamp.nanosec), TIMEOUT,
                       'the odometry after the result')
    position = odom[-1].pose.pose.position
    tolerance = yaml.safe_load(CONFIG.read_text())['navigator']['ros__parameters'][
        'goal_tolerance']
    assert math.dist((position.x, position.y), GOAL) <= tolerance

    moving = [t.twist for t in twists if t.twist.linear.x != 0.0 or t.twist.angular.z != 0.0]
    assert len(moving) > 100  # 1.8 m at 0.22 m/s: more than 8 s of 50 Hz commands
    half = BURGER['wheel_separation'] / 2.0
    for twist in moving:
        right = twist.linear.x + twist.angular.z * half  # eq. 3.3 solved for the wheels
        left = twist.linear.x - twist.angular.z * half
        assert max(abs(left), abs(right)) <= BURGER['max_wheel_speed'] + 1e-9
    # the Burger's speed is what limits it: the wheels reach their limit on the way
    assert max(abs(t.linear.x) for t in moving) > 0.9 * BURGER['max_wheel_speed']
