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


# --- tf -----------------------------------------------------------------------------------------

def make_robot(context, **values) -> RobotNode:
    node = RobotNode(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in values.items()])
    for name in ('odom_pub', 'wheel_speeds_pub', 'clock_pub', 'tf_pub', 'tf_static_pub'):
        setattr(node, name, CapturedPublisher())
    if hasattr(node, 'wheel_cmd_pub'):
        node.wheel_cmd_pub = CapturedPublisher()
    return node


@pytest.fixture
def context(ros_domain: int):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_every_odom_has_its_transform_with_the_same_stamp_and_pose(context) -> None:
    node = make_robot(context, x=2.0, y=-1.0, theta=2.5, publish_rate=100.0)
    try:
        node.publish_outputs()
        report(node, TICK, (0.04, 4.0), (0.07, 7.0))
        node.advance_pose(TICK)
        node.publish_outputs()
        assert len(node.odom_pub.messages) == len(node.tf_pub.messages) == 2
        for odom, tf in zip(node.odom_pub.messages, node.tf_pub.messages):
            (transform,) = tf.transforms
            assert transform.header.stamp == odom.header.stamp
            assert (transform.header.frame_id, transform.child_frame_id) == ('odom', 'base_link')
            t, q = transform.transform.translation, transform.transform.rotation
            p, o = odom.pose.pose.position, odom.pose.pose.orientation
            assert (t.x, t.y, t.z) == (p.x, p.y, p.z)
            assert (q.x, q.y, q.z, q.w) == (o.x, o.y, o.z, o.w)
        # the pose of the second: the arc of the tick, heading as a unit quaternion about z
        x, y, theta = arc((2.0, -1.0, 2.5), 0.004, 0.007)
        (transform,) = node.tf_pub.messages[-1].transforms
        assert (transform.transform.translation.x, transform.transform.translation.y) == \
            pytest.approx((x, y), abs=1e-12)
        q = transform.transform.rotation
        assert (q.z, q.w) == pytest.approx((math.sin(theta / 2), math.cos(theta / 2)))
    finally:
        node.destroy_node()


def test_frame_ids_and_enable_odom_tf_as_diff_drive_controller_names_them(context) -> None:
    node = make_robot(context, odom_frame_id='r1/odom', base_frame_id='r1/base_footprint')
    try:
        node.publish_outputs()
        odom = node.odom_pub.messages[-1]
        assert (odom.header.frame_id, odom.child_frame_id) == ('r1/odom', 'r1/base_footprint')
        (transform,) = node.tf_pub.messages[-1].transforms
        assert (transform.header.frame_id, transform.child_frame_id) == \
            ('r1/odom', 'r1/base_footprint')
        assert node.wheel_speeds_pub.messages[-1].header.frame_id == 'r1/base_footprint'
        assert node.set_parameters([Parameter('enable_odom_tf', value=False)])[0].successful
        node.next_publish_ns = 0
        node.publish_outputs()
        assert len(node.odom_pub.messages) == 2 and len(node.tf_pub.messages) == 1
    finally:
        node.destroy_node()


def test_map_to_odom_is_the_identity_on_tf_static(context) -> None:
    node = make_robot(context, odom_frame_id='odom')
    try:
        node.publish_static_transforms()
        (message,) = node.tf_static_pub.messages
        (transform,) = message.transforms
        assert (transform.header.frame_id, transform.child_frame_id) == ('map', 'odom')
        t, q = transform.transform.translation, transform.transform.rotation
        assert (t.x, t.y, t.z, q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    finally:
        node.destroy_node()
    silent = make_robot(context, map_frame_id='')
    try:
        silent.publish_static_transforms()
        assert silent.tf_static_pub.messages == []
    finally:
        silent.destroy_node()


@pytest.mark.parametrize('values,reason', [
    ({'odom_frame_id': ''}, 'odom_frame_id must be a frame id'),
    ({'base_frame_id': 'base link'}, 'base_frame_id must be a frame id'),
    ({'map_frame_id': 'odom'}, 'must differ'),
])
def test_bad_frame_ids_are_refused_at_start_up(context, values, reason) -> None:
    from wmr_common.errors import StartupError

    with pytest.raises(StartupError, match=reason):
        RobotNode(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in values.items()])


# --- cmd_vel -------------------------------------------------------------------------------------

def twist(stamp_ns: int, linear: float, angular: float):
    from geometry_msgs.msg import TwistStamped

    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.twist.linear.x, msg.twist.angular.z = linear, angular
    return msg


def test_cmd_vel_input_commands_the_motors_with_the_twists_stamp(context) -> None:
    node = make_robot(context, cmd_vel_input=True, max_wheel_speed=1.0)
    try:
        # V = 0.8, omega = 1.2 (L = 0.5): V_L = 0.5, V_R = 1.1, over the 1.0 limit:
        # both x 1/1.1
        node.cmd_vel_callback(twist(0, 0.8, 1.2))
        (command,) = node.wheel_cmd_pub.messages
        assert (command.left, command.right) == pytest.approx((0.5 / 1.1, 1.0))
        assert command.header.stamp.sec == 0 and command.header.stamp.nanosec == 0
        assert command.header.frame_id == 'base_link'
        for k in range(1, 4):
            report(node, k * TICK, (0.0, 0.0), (0.0, 0.0))
            node.advance_pose(k * TICK)
        node.cmd_vel_callback(twist(3 * TICK, 0.2, 0.0))
        assert node.wheel_cmd_pub.messages[-1].header.stamp.nanosec == 3 * TICK
        assert (node.wheel_cmd_pub.messages[-1].left,
                node.wheel_cmd_pub.messages[-1].right) == pytest.approx((0.2, 0.2))
        # NaN and a twist older than cmd_vel_timeout: nothing sent, the node goes on
        node.cmd_vel_callback(twist(3 * TICK, math.nan, 0.0))
        report(node, 60 * TICK, (0.0, 0.0), (0.0, 0.0))
        node.advance_pose(60 * TICK)
        node.cmd_vel_callback(twist(5 * TICK, 0.3, 0.0))  # 0.55 s old at t = 0.6 s
        assert len(node.wheel_cmd_pub.messages) == 2
    finally:
        node.destroy_node()


def test_a_stale_twist_brakes_at_the_tick_it_times_out(context) -> None:
    node = make_robot(context, cmd_vel_input=True)
    try:
        node.cmd_vel_callback(twist(0, 1.0, 0.0))
        for k in range(1, 53):
            report(node, k * TICK, (0.0, 0.0), (0.0, 0.0))
            node.advance_pose(k * TICK)
            node.brake_if_stale()
        stops = node.wheel_cmd_pub.messages[1:]
        # fresh up to 0.5 s: the first tick past it (0.51 s) brakes, once (no limits set)
        assert [(s.header.stamp.nanosec, s.left, s.right) for s in stops] == \
            [(51 * TICK, 0.0, 0.0)]
    finally:
        node.destroy_node()


def test_without_cmd_vel_input_the_robot_commands_nothing(context) -> None:
    node = make_robot(context)
    try:
        assert node.drive is None and not hasattr(node, 'wheel_cmd_pub')
        assert 'cmd_vel' not in {name for name, _types in node.get_topic_names_and_types()}
    finally:
        node.destroy_node()
