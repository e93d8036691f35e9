"""wmr_sim.robot_node: wheel states in, /odom and /clock out, fed in-process (no other process).

The odometry and pacing cores are tested in test_robot_timing.py; here the messages. Expected
poses come from the closed form of an arc (eq. 3.3-3.5, 3.9) written out here, not from the
kinematics module the node uses.
"""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from wmr_sim.robot_node import RobotNode

from support.ros import CapturedPublisher

pytestmark = pytest.mark.unit

TICK = 10_000_000  # [ns] clock_period default
SEPARATION, RADIUS = 0.5, 0.1  # [m] the defaults (config/thesis_robot.yaml)



@pytest.fixture
def robot(ros_domain: int):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = RobotNode(context=context, parameter_overrides=[
        Parameter('x', value=1.0), Parameter('y', value=-2.0), Parameter('theta', value=0.3),
        Parameter('publish_rate', value=100.0)])
    node.odom_pub, node.wheel_speeds_pub, node.clock_pub = (
        CapturedPublisher(), CapturedPublisher(), CapturedPublisher())
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def joint_state(stamp_ns: int, name: str, position: list[float], velocity: list[float]):
    msg = JointState(name=[name], position=position, velocity=velocity)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


def report(node: RobotNode, stamp_ns: int, left: tuple[float, float],
           right: tuple[float, float]) -> None:
    """Both motors' (angle [rad], angular speed [rad/s]) at ``stamp_ns``."""
    node.joint_states_callback(joint_state(stamp_ns, 'left_wheel_joint', [left[0]], [left[1]]))
    node.joint_states_callback(joint_state(stamp_ns, 'right_wheel_joint', [right[0]],
                                           [right[1]]))


def arc(pose, left_travel: float, right_travel: float):
    """Closed form: the ICC circle (or a line) for the wheels' travel [m]."""
    x, y, theta = pose
    rotation = (right_travel - left_travel) / SEPARATION
    distance = 0.5 * (left_travel + right_travel)
    if rotation == 0.0:
        return x + distance * math.cos(theta), y + distance * math.sin(theta), theta
    radius = distance / rotation
    return (x + radius * (math.sin(theta + rotation) - math.sin(theta)),
            y - radius * (math.cos(theta + rotation) - math.cos(theta)), theta + rotation)


def test_a_tick_integrates_the_exact_arc_of_the_wheel_increments(robot) -> None:
    report(robot, TICK, (0.04, 4.0), (0.06, 6.0))
    assert robot.wheels_reported(TICK)
    robot.advance_pose(TICK)
    assert robot.pose == pytest.approx(arc((1.0, -2.0, 0.3), 0.004, 0.006), abs=1e-12)
    robot.publish_outputs()
    (odom,) = robot.odom_pub.messages
    assert (odom.header.frame_id, odom.child_frame_id) == ('odom', 'base_link')
    assert odom.header.stamp.nanosec == TICK
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == robot.pose[:2]
    assert 2.0 * math.atan2(odom.pose.pose.orientation.z, odom.pose.pose.orientation.w) == \
        pytest.approx(robot.pose[2])
    assert odom.twist.twist.linear.x == pytest.approx(0.5 * (0.4 + 0.6))  # eq. 3.5
    assert odom.twist.twist.angular.z == pytest.approx((0.6 - 0.4) / SEPARATION)  # eq. 3.3
    (speeds,) = robot.wheel_speeds_pub.messages
    assert (speeds.left, speeds.right) == pytest.approx((0.4, 0.6))
    assert robot.clock_pub.messages[-1].clock.nanosec == TICK


def test_the_robot_waits_for_both_wheels_of_the_same_tick(robot) -> None:
    robot.joint_states_callback(joint_state(TICK, 'left_wheel_joint', [0.1], [1.0]))
    assert not robot.wheels_reported(TICK)
    robot.joint_states_callback(joint_state(2 * TICK, 'right_wheel_joint', [0.1], [1.0]))
    assert not robot.wheels_reported(TICK)


@pytest.mark.parametrize('name,position,velocity', [
    ('right_wheel_joint', [math.nan], [1.0]),
    ('right_wheel_joint', [0.1], [math.inf]),
    ('right_wheel_joint', [0.1], []),  # no velocity
    ('caster_joint', [0.1], [1.0]),  # not a wheel of this robot
])
def test_malformed_wheel_states_are_ignored(robot, name, position, velocity) -> None:
    robot.joint_states_callback(joint_state(TICK, 'left_wheel_joint', [0.1], [1.0]))
    robot.joint_states_callback(joint_state(TICK, name, position, velocity))
    assert not robot.wheels_reported(TICK)
    assert 'right' not in robot.odometry.reports


def test_a_restarted_motor_is_resynchronised_without_motion(robot) -> None:
    report(robot, TICK, (0.05, 5.0), (0.05, 5.0))
    robot.advance_pose(TICK)
    moved = robot.pose
    report(robot, 2 * TICK, (0.10, 5.0), (-30.0, 5.0))  # the right motor restarted
    robot.advance_pose(2 * TICK)
    assert robot.pose == pytest.approx(arc(moved, 0.005, 0.0), abs=1e-12)


def test_odom_is_published_at_publish_rate(robot) -> None:
    robot.set_parameters([Parameter('publish_rate', value=50.0)])
    robot.publish_outputs()  # t = 0, as the lock-step loop starts
    for k in range(1, 5):
        report(robot, k * TICK, (0.0, 0.0), (0.0, 0.0))
        robot.advance_pose(k * TICK)
        robot.publish_outputs()
    assert [o.header.stamp.nanosec for o in robot.odom_pub.messages] == [0, 2 * TICK, 4 * TICK]
    assert len(robot.clock_pub.messages) == 5  # /clock every tick
