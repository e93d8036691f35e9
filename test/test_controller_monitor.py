"""The controller's collision monitor, in-process: wheel commands stopped, slowed, released.

The node is built in this process and fed its inputs by calling its callbacks (no other
process); control steps run at chosen sim instants. What is checked is the closed form of
the zones (``wmr_control.collision_monitor``'s docstring): a stop removes the forward part
(V_L + V_R = 0, eq. 3.5) and keeps the turn; a slowdown scales both wheels; without any scan
the commands are the law's, exactly as a static run's.
"""

from __future__ import annotations

import math

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan

from wmr_control.controller_node import ControllerNode
from wmr_msgs.msg import ControllerState

from support.ros import CapturedPublisher

pytestmark = pytest.mark.unit

NS = 1_000_000_000
BEAMS = 360


@pytest.fixture
def controller(ros_domain: int):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = ControllerNode(context=context, parameter_overrides=[Parameter('law', value='f3mpi')])
    node.command_publisher, node.state_publisher = CapturedPublisher(), CapturedPublisher()
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def odom(x: float, y: float, theta: float, t: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * NS), NS)
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(theta / 2), \
        math.cos(theta / 2)
    return msg


def route(points, t: float) -> Path:
    msg = Path()
    msg.header.frame_id = 'map'
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * NS), NS)
    for x, y in points:
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def scan(t: float, ahead: float | None, frame_id: str = 'base_link') -> LaserScan:
    """A 360-beam scan: a wall of returns ``ahead`` [m] in front (beams 170-190), else none."""
    msg = LaserScan()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(round(t * NS), NS)
    msg.angle_min, msg.angle_increment = -math.pi, 2 * math.pi / BEAMS
    msg.angle_max = msg.angle_min + (BEAMS - 1) * msg.angle_increment
    msg.range_min, msg.range_max = 0.12, 10.0
    ranges = [math.inf] * BEAMS
    if ahead is not None:
        for k in range(170, 191):
            ranges[k] = ahead / math.cos((k - 180) * msg.angle_increment)
    msg.ranges = ranges
    return msg


def step(node: ControllerNode, t: float):
    node._control_step(round(t * NS), 0.01)
    command, state = node.command_publisher.messages[-1], node.state_publisher.messages[-1]
    return command.left, command.right, state


def test_without_a_scan_the_laws_commands_pass(controller) -> None:
    controller.odom_callback(odom(0.0, 0.0, 0.0, 0.0))
    controller.waypoints_callback(route([(0.0, 0.0), (10.0, 0.0)], 0.0))
    left, right, state = step(controller, 0.01)
    assert left > 1.0 and right > 1.0  # straight at a far goal: both wheels forward
    assert (state.monitor_action, state.monitor_reason, state.monitor_stops) == \
        (ControllerState.MONITOR_NONE, 'off', 0)


def test_an_obstacle_ahead_stops_then_a_clear_scan_releases(controller) -> None:
    controller.odom_callback(odom(0.0, 0.0, 0.0, 0.0))
    controller.waypoints_callback(route([(0.0, 0.0), (10.0, 0.0)], 0.0))
    free_left, free_right, _ = step(controller, 0.01)
    # returns 0.5 m ahead: inside the stop zone (0.3 m footprint + 0.3 m + |V| 0.2 s)
    controller.scan_callback(scan(0.02, 0.5))
    left, right, state = step(controller, 0.02)
    assert left + right == pytest.approx(0.0, abs=1e-12)  # no forward part (eq. 3.5)
    assert right - left == pytest.approx(free_right - free_left, abs=1e-9)  # the turn kept
    assert (state.monitor_action, state.monitor_reason, state.monitor_stops) == \
        (ControllerState.MONITOR_STOP, 'stop zone', 1)
    # the obstacle is gone: the stop holds for release_time (0.5 s), then the command passes
    controller.scan_callback(scan(0.1, None))
    assert step(controller, 0.1)[2].monitor_reason == 'held'
    controller.scan_callback(scan(0.6, None))
    left, right, state = step(controller, 0.6)
    assert (state.monitor_action, state.monitor_reason) == (ControllerState.MONITOR_NONE, 'clear')
    assert left == pytest.approx(free_left) and right == pytest.approx(free_right)
    assert state.monitor_stops == 1


def test_an_obstacle_in_the_slowdown_zone_scales_both_wheels(controller) -> None:
    controller.odom_callback(odom(0.0, 0.0, 0.0, 0.0))
    controller.waypoints_callback(route([(0.0, 0.0), (10.0, 0.0)], 0.0))
    free_left, free_right, _ = step(controller, 0.01)
    # between the stop zone's end (0.3 m footprint + 0.3 m + |V| 0.2 s from the centre) and
    # the slowdown zone's (0.3 + 1.0 + |V| 0.2 s)
    speed = 0.5 * (free_left + free_right)
    controller.scan_callback(scan(0.02, 0.3 + 0.65 + 0.2 * speed))
    left, right, state = step(controller, 0.02)
    assert state.monitor_action == ControllerState.MONITOR_SLOWDOWN
    assert (left, right) == pytest.approx((0.3 * free_left, 0.3 * free_right))


def test_a_stale_scan_stops_and_a_new_plan_releases_a_held_stop(controller) -> None:
    controller.odom_callback(odom(0.0, 0.0, 0.0, 0.0))
    controller.waypoints_callback(route([(0.0, 0.0), (10.0, 0.0)], 0.0))
    controller.scan_callback(scan(0.01, None))  # (a stamp of 0 would be taken as now)
    left, right, state = step(controller, 1.5)  # 1.49 s after the last scan (timeout 1 s)
    assert (state.monitor_action, state.monitor_reason) == (ControllerState.MONITOR_STOP,
                                                            'no scan')
    assert left + right == pytest.approx(0.0, abs=1e-12)
    controller.scan_callback(scan(1.5, 0.5))
    assert step(controller, 1.5)[2].monitor_reason == 'stop zone'
    controller.scan_callback(scan(1.6, None))
    assert step(controller, 1.6)[2].monitor_reason == 'held'
    controller.waypoints_callback(route([(0.0, 0.0), (0.0, 10.0)], 1.6))  # a new plan
    assert step(controller, 1.61)[2].monitor_reason in ('clear', 'turning in place')


def test_a_scan_is_seen_from_where_the_robot_is_now(controller) -> None:
    """Base-shift correction: an obstacle 0.5 m ahead when scanned is 0.5 m to the right once
    the robot has turned left by 90 degrees: out of the zones (0.35 m half-width)."""
    controller.odom_callback(odom(0.0, 0.0, 0.0, 0.02))
    controller.scan_callback(scan(0.02, 0.5))
    controller.odom_callback(odom(0.0, 0.0, math.pi / 2, 0.03))
    controller.waypoints_callback(route([(0.0, 0.0), (0.0, 10.0)], 0.03))
    left, right, state = step(controller, 0.04)
    assert state.monitor_action == ControllerState.MONITOR_NONE, state.monitor_reason
    assert left > 0.0 and right > 0.0
    # and once it faces the obstacle again, it stops
    controller.odom_callback(odom(0.0, 0.0, 0.0, 0.05))
    controller.waypoints_callback(route([(0.0, 0.0), (10.0, 0.0)], 0.05))
    assert step(controller, 0.06)[2].monitor_reason == 'stop zone'


def test_scans_are_taken_in_the_configured_base_frame_only(ros_domain: int) -> None:
    """A namespaced robot's base frame (``r1/base_link``): its scans stop the robot, a scan in
    another frame is ignored (the commands stay the law's), and the commands and the state
    carry that frame."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = ControllerNode(context=context, parameter_overrides=[
        Parameter('law', value='f3mpi'), Parameter('base_frame_id', value='r1/base_link')])
    node.command_publisher, node.state_publisher = CapturedPublisher(), CapturedPublisher()
    try:
        node.odom_callback(odom(0.0, 0.0, 0.0, 0.0))
        node.waypoints_callback(route([(0.0, 0.0), (10.0, 0.0)], 0.0))
        free_left, free_right, _ = step(node, 0.01)
        node.scan_callback(scan(0.02, 0.5, frame_id='base_link'))  # not this robot's frame
        left, right, state = step(node, 0.02)
        assert (state.monitor_action, state.monitor_reason) == (ControllerState.MONITOR_NONE,
                                                                'off')
        assert (left, right) == pytest.approx((free_left, free_right))
        node.scan_callback(scan(0.03, 0.5, frame_id='r1/base_link'))
        left, right, state = step(node, 0.03)
        assert (state.monitor_action, state.monitor_reason) == (ControllerState.MONITOR_STOP,
                                                                'stop zone')
        assert left + right == pytest.approx(0.0, abs=1e-12)
        assert {m.header.frame_id for m in node.command_publisher.messages} == {'r1/base_link'}
        assert {m.header.frame_id for m in node.state_publisher.messages} == {'r1/base_link'}
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_bad_base_frame_id_is_refused_at_start_up(ros_domain: int) -> None:
    from wmr_common.errors import StartupError

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        with pytest.raises(StartupError, match='base_frame_id must be a frame id'):
            ControllerNode(context=context,
                           parameter_overrides=[Parameter('base_frame_id', value='base link')])
    finally:
        rclpy.try_shutdown(context=context)
