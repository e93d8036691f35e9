"""wmr_common.ros_tf: TFMessages into the buffer, the lookups nodes make, the tf2_ros switch.

In this process only (rclpy nodes in a leased domain, spun by the ``ros_probe`` fixture's
thread; no other process). Expected values by hand in the comments, or from numpy/scipy.
"""

from __future__ import annotations

import math
import sys
import time
import types

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import LaserScan

from tf2_msgs.msg import TFMessage
from wmr_common.geometry import yaw_quaternion
from wmr_common.ros_tf import (
    TF_QOS,
    TF_STATIC_LISTENER_QOS,
    TF_STATIC_QOS,
    Tf2Buffer,
    TransformListener,
    lookup_pose,
    make_tf,
    scan_points_in,
    transform_from_message,
    transform_message,
    transform_pose_stamped,
)
from wmr_common.stamps import to_time
from wmr_common.tf_buffer import (
    ConnectivityError,
    ExtrapolationError,
    FrameLookupError,
    Transform,
    TransformBuffer,
    TransformError,
)

pytestmark = pytest.mark.unit

S = 1_000_000_000  # [ns]
TIMEOUT = 20.0  # [s] for messages within this process


def tf(parent, child, xyz=(0.0, 0.0, 0.0), yaw=0.0, stamp=0) -> Transform:
    return Transform(parent, child, tuple(map(float, xyz)), yaw_quaternion(yaw), stamp)


def robot_buffer() -> TransformBuffer:
    """map -> odom static (1, 0), odom -> base_link at 2 s (2, 3) facing +y, base_link -> laser
    static 0.5 m ahead, turned to look backwards (yaw pi)."""
    buffer = TransformBuffer()
    buffer.set_transform(tf('map', 'odom', (1, 0, 0)), is_static=True)
    buffer.set_transform(tf('odom', 'base_link', (2, 3, 0), math.pi / 2, 2 * S))
    buffer.set_transform(tf('base_link', 'laser', (0.5, 0, 0), math.pi), is_static=True)
    return buffer


# --- messages -------------------------------------------------------------------------------------

def test_a_transform_survives_the_message_round_trip() -> None:
    transform = Transform('odom', 'base_link', (1.0, -2.0, 0.5), (0.0, 0.6, 0.0, 0.8), 3 * S + 7)
    message = transform_message(transform)
    assert (message.header.frame_id, message.child_frame_id) == ('odom', 'base_link')
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (3, 7)
    assert transform_from_message(message) == transform
    assert transform_message(transform, to_time(5 * S)).header.stamp.sec == 5  # stamp given


def test_lookup_pose_is_the_base_frame_in_the_global_frame() -> None:
    # base_link in map: odom's (2, 3) plus map -> odom's (1, 0) = (3, 3), heading pi/2, at 2 s
    pose = lookup_pose(robot_buffer(), 'map', 'base_link')
    assert pose == pytest.approx((3.0, 3.0, math.pi / 2, 2 * S))
    assert pose.stamp_ns == 2 * S
    with pytest.raises(ExtrapolationError):
        lookup_pose(robot_buffer(), 'map', 'base_link', 3 * S)
    with pytest.raises(FrameLookupError):
        lookup_pose(robot_buffer(), 'map', 'base_footprint')


def test_a_goal_in_base_link_is_taken_into_map() -> None:
    goal = PoseStamped()
    goal.header.frame_id, goal.header.stamp = 'base_link', to_time(2 * S)
    goal.pose.position.x = 1.0  # 1 m ahead of the robot, facing its right (yaw -pi/2)
    goal.pose.orientation.z, goal.pose.orientation.w = yaw_quaternion(-math.pi / 2)[2:]
    result = transform_pose_stamped(robot_buffer(), goal, 'map')
    # the robot is at (3, 3) facing +y: 1 m ahead is (3, 4), its right is +x (yaw 0)
    assert result.header.frame_id == 'map'
    assert (result.header.stamp.sec, result.header.stamp.nanosec) == (2, 0)
    p, q = result.pose.position, result.pose.orientation
    assert (p.x, p.y, p.z) == pytest.approx((3.0, 4.0, 0.0))
    assert 2.0 * math.atan2(q.z, q.w) == pytest.approx(0.0, abs=1e-12)
    goal.header.stamp = to_time(0)  # stamp 0: the latest common time, 2 s
    assert transform_pose_stamped(robot_buffer(), goal, '/map').header.stamp.sec == 2


def test_scan_points_land_in_the_target_frame_at_the_scan_stamp() -> None:
    scan = LaserScan()
    scan.header.frame_id, scan.header.stamp = 'laser', to_time(2 * S)
    scan.angle_min, scan.angle_increment = 0.0, math.pi / 2
    scan.range_min, scan.range_max = 0.1, 10.0
    scan.ranges = [1.0, 2.0, math.inf, 4.0]  # beams at 0, pi/2, pi, 3 pi/2 in the laser
    points = scan_points_in(robot_buffer(), scan, 'map')
    # the laser sits at (3, 3.5) in map looking -y (robot facing +y, laser turned back): its
    # x axis is map's -y and its y axis map's +x
    np.testing.assert_allclose(points, [[3.0, 2.5], [5.0, 3.5], [-1.0, 3.5]], atol=1e-12)
    base = scan_points_in(robot_buffer(), scan, 'base_link')  # at 0.5 m ahead, looking back
    np.testing.assert_allclose(base, [[-0.5, 0.0], [0.5, -2.0], [0.5, 4.0]], atol=1e-12)
    scan.header.stamp = to_time(S)
    with pytest.raises(ExtrapolationError, match='only'):
        scan_points_in(robot_buffer(), scan, 'map')


# --- the listener ---------------------------------------------------------------------------------

def stamped(parent, child, xyz=(0.0, 0.0, 0.0), yaw=0.0, stamp=0) -> TransformStamped:
    return transform_message(tf(parent, child, xyz, yaw, stamp))


def test_the_listener_fills_the_buffer_from_tf_and_two_late_static_broadcasters(
        ros_probe) -> None:
    node = ros_probe.node
    # two static broadcasters (robot, sensor mount) publish before the listener exists: the
    # transient local writers deliver both to the late reader
    robot_static = node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    mount_static = node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    robot_static.publish(TFMessage(transforms=[stamped('map', 'odom', (1, 0, 0))]))
    mount_static.publish(TFMessage(transforms=[stamped('base_link', 'laser', (0.5, 0, 0))]))
    buffer, listener = make_tf(node, use_tf2_ros=False)
    assert isinstance(buffer, TransformBuffer) and isinstance(listener, TransformListener)
    try:
        ros_probe.wait_for(lambda: {'map', 'odom', 'base_link', 'laser'} <= set(buffer.frames()),
                           TIMEOUT, 'both static transforms')
        tf_pub = node.create_publisher(TFMessage, '/tf', TF_QOS)
        bad = stamped('odom', 'base_link', (math.nan, 0, 0), 0.0, S)
        ros_probe.wait_for(lambda: tf_pub.get_subscription_count() > 0, TIMEOUT, '/tf matched')
        for k in (1, 2):  # odom -> base_link at 1 and 2 s, with a NaN one in the same message
            tf_pub.publish(TFMessage(transforms=[
                bad, stamped('odom', 'base_link', (float(k), 0, 0), 0.0, k * S)]))
        ros_probe.wait_for(lambda: buffer.can_transform('map', 'laser', 2 * S), TIMEOUT,
                           'odom -> base_link at 2 s')
        # map -> laser at 1.5 s by hand: 1 + 1.5 + 0.5 = 3 m along x
        assert buffer.lookup_transform('map', 'laser', 3 * S // 2).translation == \
            pytest.approx((3.0, 0.0, 0.0))
        assert lookup_pose(buffer, 'map', 'base_link') == pytest.approx((3.0, 0.0, 0.0, 2 * S))
    finally:
        listener.unregister()
    ros_probe.wait_for(lambda: node.count_subscribers('/tf') == 0 ==
                       node.count_subscribers('/tf_static'), TIMEOUT, 'the listener gone')


def test_the_static_listener_qos_keeps_every_latched_broadcaster(ros_probe) -> None:
    """Three static broadcasters, then a reader that is not spun for a second: with
    TF_STATIC_LISTENER_QOS (depth 100, tf2_ros' listener) it takes all three. A reader of the
    broadcasters' depth 1 keeps only the last (this test fails with it)."""
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node('tf_static_reader', context=ros_probe.context)
    executor = SingleThreadedExecutor(context=ros_probe.context)
    try:
        publishers = [ros_probe.node.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
                      for _ in range(3)]
        for k, publisher in enumerate(publishers):
            publisher.publish(TFMessage(transforms=[stamped('base_link', f'sensor{k}')]))
        got: list[str] = []
        node.create_subscription(TFMessage, '/tf_static',
                                 lambda message: got.extend(t.child_frame_id
                                                            for t in message.transforms),
                                 TF_STATIC_LISTENER_QOS)
        time.sleep(1.0)  # all three arrive while nothing takes them
        executor.add_node(node)
        deadline = time.monotonic() + 2.0
        while len(got) < 3 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert sorted(got) == ['sensor0', 'sensor1', 'sensor2']
    finally:
        executor.shutdown()
        node.destroy_node()


def test_the_listener_clears_the_buffer_when_sim_time_jumps_back(ros_probe) -> None:
    node = rclpy.create_node('tf_sim_time', context=ros_probe.context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    ros_probe.executor.add_node(node)
    clock_pub = ros_probe.node.create_publisher(Clock, '/clock', 10)
    buffer, listener = make_tf(node, use_tf2_ros=False)
    try:
        def clock_at(seconds: int) -> None:
            def arrived() -> bool:
                clock_pub.publish(Clock(clock=to_time(seconds * S)))
                return node.get_clock().now().nanoseconds == seconds * S
            ros_probe.wait_for(arrived, TIMEOUT, f'sim time {seconds} s')

        clock_at(100)
        buffer.set_transform(tf('odom', 'base_link', stamp=100 * S))
        clock_at(101)  # forward: kept
        assert buffer.frames() == ['base_link', 'odom']
        clock_at(5)  # back by 96 s (a bag played again): every stamp is void
        ros_probe.wait_for(lambda: buffer.frames() == [], TIMEOUT, 'the buffer cleared')
    finally:
        listener.unregister()
        ros_probe.executor.remove_node(node)
        node.destroy_node()


# --- the tf2_ros switch ---------------------------------------------------------------------------

def fake_tf2_ros() -> types.ModuleType:
    """tf2_ros' Python surface the switch uses (Jazzy: Buffer(cache_time, node),
    lookup_transform/can_transform(target, source, rclpy Time) with TransformStamped out,
    TransformListener(buffer, node, qos=, static_qos=), tf2's exception classes), backed by
    the wmr core so the answers are known."""
    module = types.ModuleType('tf2_ros')
    module.TransformException = type('TransformException', (Exception,), {})
    for name in ('LookupException', 'ConnectivityException', 'ExtrapolationException',
                 'InvalidArgumentException', 'TimeoutException'):
        setattr(module, name, type(name, (module.TransformException,), {}))
    ours_to_theirs = {FrameLookupError: module.LookupException,
                      ConnectivityError: module.ConnectivityException,
                      ExtrapolationError: module.ExtrapolationException}

    class Buffer:
        def __init__(self, cache_time=None, node=None):
            self.cache_time, self.node, self.core = cache_time, node, robot_buffer()

        def lookup_transform(self, target_frame, source_frame, time, timeout=None):
            try:
                transform = self.core.lookup_transform(target_frame, source_frame,
                                                       time.nanoseconds)
            except TransformError as error:
                raise ours_to_theirs.get(type(error), module.TimeoutException)(str(error)) \
                    from None
            return transform_message(transform)

        def can_transform(self, target_frame, source_frame, time, timeout=None):
            return self.core.can_transform(target_frame, source_frame, time.nanoseconds)

    class TransformListener:
        def __init__(self, buffer, node, *, spin_thread=False, qos=None, static_qos=None):
            self.buffer, self.node, self.qos, self.static_qos = buffer, node, qos, static_qos

        def unregister(self):
            pass

    module.Buffer, module.TransformListener = Buffer, TransformListener
    return module


def test_with_tf2_ros_nodes_make_the_same_calls(ros_probe, monkeypatch) -> None:
    fake = fake_tf2_ros()
    monkeypatch.setitem(sys.modules, 'tf2_ros', fake)
    buffer, listener = make_tf(ros_probe.node, cache_time=4.0)  # None: tf2_ros, importable
    assert isinstance(buffer, Tf2Buffer) and isinstance(listener, fake.TransformListener)
    assert buffer.buffer.cache_time.nanoseconds == 4 * S and buffer.buffer.node is ros_probe.node
    assert (listener.buffer, listener.qos, listener.static_qos) == \
        (buffer.buffer, TF_QOS, TF_STATIC_LISTENER_QOS)
    assert lookup_pose(buffer, '/map', 'base_link') == pytest.approx((3.0, 3.0, math.pi / 2,
                                                                      2 * S))
    assert buffer.can_transform('map', 'laser', 2 * S) and not buffer.can_transform('map', 'x')
    for args, kind in ((('map', 'gps'), FrameLookupError),
                       (('map', 'base_link', 5 * S), ExtrapolationError)):
        with pytest.raises(kind):
            buffer.lookup_transform(*args)
    buffer.buffer.core.set_transform(tf('world', 'gps'), is_static=True)
    with pytest.raises(ConnectivityError):
        buffer.lookup_transform('map', 'gps')
    with pytest.raises(TransformError) as other:  # a kind without a wmr twin: the base class
        buffer.buffer.lookup_transform = lambda *_args: (_ for _ in ()).throw(
            fake.TimeoutException('timed out'))
        buffer.lookup_transform('map', 'gps')
    assert type(other.value) is TransformError and 'timed out' in str(other.value)
    listener.unregister()


def test_without_tf2_ros_the_core_is_used(ros_probe, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, 'tf2_ros', None)  # import tf2_ros raises ImportError
    buffer, listener = make_tf(ros_probe.node)
    try:
        assert isinstance(buffer, TransformBuffer) and isinstance(listener, TransformListener)
    finally:
        listener.unregister()
    with pytest.raises(ImportError):
        make_tf(ros_probe.node, use_tf2_ros=True)


def test_scipy_agrees_with_the_hand_worked_laser_pose() -> None:
    """The laser's pose used above, independently: R_z(pi/2) R_z(pi) = R_z(3 pi/2)."""
    laser = robot_buffer().lookup_transform('map', 'laser')
    expected = Rotation.from_euler('z', math.pi / 2) * Rotation.from_euler('z', math.pi)
    assert (Rotation.from_quat(laser.rotation).inv() * expected).magnitude() == \
        pytest.approx(0.0, abs=1e-12)
    assert laser.translation == pytest.approx((3.0, 3.5, 0.0))
