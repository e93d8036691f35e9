"""tf for the nodes (rclpy): ``/tf`` and ``/tf_static`` into a buffer, and the lookups nodes make.

The buffer is ``wmr_common.tf_buffer.TransformBuffer`` fed by :class:`TransformListener`, or,
where the real ``tf2_ros`` is importable (a full Jazzy install), tf2_ros' Buffer and
TransformListener behind :class:`Tf2Buffer`. :func:`make_tf` picks one; either way a node
calls the same things:

- ``buffer.lookup_transform(target_frame, source_frame, time_ns=0)`` -> a
  ``wmr_common.tf_buffer.Transform`` ``target -> source`` stamped with the time used (0: the
  latest common time), raising the ``wmr_common.tf_buffer.TransformError`` family;
- ``buffer.can_transform(target_frame, source_frame, time_ns=0)`` -> bool;
- ``listener.unregister()`` (drops the subscriptions);
- :func:`lookup_pose` (the robot's planar pose in the global frame), :func:`transform_pose_stamped`
  (a geometry_msgs/PoseStamped into another frame) and :func:`scan_points_in` (a LaserScan's
  points in another frame at the scan's stamp).

QoS as tf2_ros: the listener subscribes ``/tf`` reliable, volatile, depth 100 and
``/tf_static`` reliable, transient local, depth 100 (:data:`TF_STATIC_LISTENER_QOS`; a reader of
depth 1 would keep only the last of the latched messages two static broadcasters deliver at
once); broadcasters publish ``/tf_static`` with depth 1 (:data:`TF_STATIC_QOS`, one message
holding every static transform of the publisher). The listener subscribes the absolute names,
as tf2_ros' does; a node of a namespaced graph, whose robot publishes ``<namespace>/tf``, is
started with ``-r /tf:=tf -r /tf_static:=tf_static`` (as Nav2 remaps them). Like tf2_ros'
Buffer, the listener clears its buffer when the node's clock jumps back (a replayed bag
starting over, a simulator restarted).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import ClockChange, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from sensor_msgs.msg import LaserScan

from tf2_msgs.msg import TFMessage
from wmr_common.geometry import scan_points
from wmr_common.stamps import NS, stamp_ns, to_time
from wmr_common.tf_buffer import (
    DEFAULT_CACHE_TIME,
    ConnectivityError,
    ExtrapolationError,
    FrameLookupError,
    InvalidArgumentError,
    PlanarPose,
    Transform,
    TransformBuffer,
    TransformError,
    planar_pose,
    strip_frame,
    transform_points,
    transform_pose,
)

__all__ = ['TF_QOS', 'TF_STATIC_LISTENER_QOS', 'TF_STATIC_QOS', 'Tf', 'Tf2Buffer',
           'TransformListener', 'lookup_pose', 'make_tf', 'scan_points_in', 'tf2_ros_available',
           'transform_from_message', 'transform_message', 'transform_pose_stamped']

# tf2_ros' QoS: /tf reliable, volatile, depth 100 (publishers and listeners); /tf_static
# reliable, transient local: depth 1 for a broadcaster (one message holding every static
# transform, so a late subscriber gets them all), depth 100 for a listener
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TF_STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
TF_STATIC_LISTENER_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
_WARN_PERIOD = 5.0  # [s] between two warnings about bad incoming transforms


def transform_message(transform: Transform, stamp: Any = None) -> TransformStamped:
    """A ``wmr_common.tf_buffer.Transform`` as geometry_msgs/TransformStamped at ``stamp``
    (builtin_interfaces/Time; None: the transform's own ``stamp_ns``)."""
    message = TransformStamped()
    message.header.stamp = to_time(transform.stamp_ns) if stamp is None else stamp
    message.header.frame_id = transform.parent_frame
    message.child_frame_id = transform.child_frame
    translation, rotation = message.transform.translation, message.transform.rotation
    translation.x, translation.y, translation.z = transform.translation
    rotation.x, rotation.y, rotation.z, rotation.w = transform.rotation
    return message


def transform_from_message(message: TransformStamped) -> Transform:
    """geometry_msgs/TransformStamped -> ``Transform`` (header.frame_id -> child_frame_id)."""
    t, q = message.transform.translation, message.transform.rotation
    return Transform(message.header.frame_id, message.child_frame_id, (t.x, t.y, t.z),
                     (q.x, q.y, q.z, q.w), stamp_ns(message.header.stamp))


class TransformListener:
    """Feeds ``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage) into a ``TransformBuffer``.

    A transform the buffer refuses (empty or equal frames, not finite, not a unit quaternion, a
    loop) or ignores (older than its cache) is dropped with a throttled warning; the rest of
    its message is kept.
    """

    def __init__(self, node: Node, buffer: TransformBuffer) -> None:
        self.node = node
        self.buffer = buffer
        group = ReentrantCallbackGroup()  # lookups waiting in other callbacks do not block it
        self.tf_sub = node.create_subscription(TFMessage, '/tf', self.tf_callback, TF_QOS,
                                               callback_group=group)
        self.tf_static_sub = node.create_subscription(
            TFMessage, '/tf_static', self.tf_static_callback, TF_STATIC_LISTENER_QOS,
            callback_group=group)
        threshold = JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-NS),
                                  on_clock_change=True)
        self._jump = node.get_clock().create_jump_callback(threshold,
                                                           post_callback=self.time_jumped)

    def tf_callback(self, message: TFMessage) -> None:
        self._add(message, is_static=False)

    def tf_static_callback(self, message: TFMessage) -> None:
        self._add(message, is_static=True)

    def time_jumped(self, jump: Any = None) -> None:
        """The node's clock went back, or changed source (sim time on or off): every cached
        time is void."""
        changed = jump is not None and jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED,
                                                             ClockChange.ROS_TIME_DEACTIVATED)
        if changed:
            self.node.get_logger().info('the clock changed source: clearing the tf buffer')
        else:
            self.node.get_logger().warning('time jumped back: clearing the tf buffer')
        self.buffer.clear()

    def _add(self, message: TFMessage, is_static: bool) -> None:
        for transform_stamped in message.transforms:
            transform = transform_from_message(transform_stamped)
            try:
                if not self.buffer.set_transform(transform, is_static=is_static):
                    self.node.get_logger().warning(
                        f"ignoring '{transform.parent_frame}' -> '{transform.child_frame}' at "
                        f'{transform.stamp_ns / NS:.9f} s: older than the tf cache',
                        throttle_duration_sec=_WARN_PERIOD)
            except InvalidArgumentError as error:
                self.node.get_logger().warning(f'ignoring a transform: {error}',
                                               throttle_duration_sec=_WARN_PERIOD)

    def unregister(self) -> None:
        """Drop the subscriptions and the clock-jump callback."""
        self.node.destroy_subscription(self.tf_sub)
        self.node.destroy_subscription(self.tf_static_sub)
        self._jump.unregister()


# --- tf2_ros where it is installed ----------------------------------------------------------------

def tf2_ros_available() -> bool:
    """Whether the real tf2_ros imports here (a full ROS 2 install; not the PyPI wheels)."""
    try:
        import tf2_ros  # noqa: F401
    except ImportError:
        return False
    return True


class Tf2Buffer:
    """tf2_ros.Buffer behind the calls of ``TransformBuffer`` that nodes make:
    ``lookup_transform`` and ``can_transform`` in integer nanoseconds, ``Transform`` out and
    tf2's exceptions as the ``TransformError`` family."""

    def __init__(self, node: Node, cache_time: float = DEFAULT_CACHE_TIME) -> None:
        import tf2_ros

        self._tf2 = tf2_ros
        self.buffer = tf2_ros.Buffer(cache_time=Duration(nanoseconds=round(cache_time * NS)),
                                     node=node)

    def lookup_transform(self, target_frame: str, source_frame: str, time_ns: int = 0
                         ) -> Transform:
        if time_ns < 0:
            raise InvalidArgumentError(f'time must be >= 0 ns (0: the latest), got {time_ns}')
        try:
            message = self.buffer.lookup_transform(strip_frame(target_frame),
                                                   strip_frame(source_frame),
                                                   Time(nanoseconds=time_ns))
        except self._tf2.TransformException as error:
            raise self._error(error) from error
        return transform_from_message(message)

    def can_transform(self, target_frame: str, source_frame: str, time_ns: int = 0) -> bool:
        if time_ns < 0:
            return False
        return bool(self.buffer.can_transform(strip_frame(target_frame),
                                              strip_frame(source_frame),
                                              Time(nanoseconds=time_ns)))

    def _error(self, error: Exception) -> TransformError:
        kinds = ((self._tf2.LookupException, FrameLookupError),
                 (self._tf2.ConnectivityException, ConnectivityError),
                 (self._tf2.ExtrapolationException, ExtrapolationError),
                 (self._tf2.InvalidArgumentException, InvalidArgumentError))
        kind = next((ours for theirs, ours in kinds if isinstance(error, theirs)),
                    TransformError)
        return kind(str(error))


class Tf(NamedTuple):
    """What :func:`make_tf` returns: keep both (the listener feeds the buffer while it lives)."""

    buffer: TransformBuffer | Tf2Buffer
    listener: Any  # TransformListener, or tf2_ros.TransformListener


def make_tf(node: Node, cache_time: float = DEFAULT_CACHE_TIME,
            use_tf2_ros: bool | None = None) -> Tf:
    """A buffer and the listener feeding it from ``node``'s subscriptions.

    Args:
        cache_time: how long [s] the buffer keeps each dynamic link's past.
        use_tf2_ros: True: tf2_ros (ImportError where it is missing); False: the wmr core;
            None: tf2_ros where it imports, else the wmr core.
    """
    if use_tf2_ros is None:
        use_tf2_ros = tf2_ros_available()
    if use_tf2_ros:
        import tf2_ros

        buffer = Tf2Buffer(node, cache_time)
        return Tf(buffer, tf2_ros.TransformListener(buffer.buffer, node, qos=TF_QOS,
                                                    static_qos=TF_STATIC_LISTENER_QOS))
    core = TransformBuffer(cache_time)
    return Tf(core, TransformListener(node, core))


# --- what nodes look up ---------------------------------------------------------------------------

def lookup_pose(buffer: TransformBuffer | Tf2Buffer, global_frame: str = 'map',
                robot_base_frame: str = 'base_link', time_ns: int = 0) -> PlanarPose:
    """The robot's pose in the global frame (nav2_util's getCurrentPose): the origin and heading
    of ``robot_base_frame`` in ``global_frame`` at time_ns (0: the latest common time, e.g. of
    ``map -> odom -> base_link``), with the stamp used. Raises the TransformError family."""
    return planar_pose(buffer.lookup_transform(global_frame, robot_base_frame, time_ns))


def transform_pose_stamped(buffer: TransformBuffer | Tf2Buffer, pose: PoseStamped,
                           target_frame: str, time_ns: int | None = None) -> PoseStamped:
    """``pose`` (e.g. a goal) expressed in ``target_frame``, transformed at time_ns (None: the
    pose's own stamp; 0 there, or here, is the latest common time); the result is stamped with
    the time used, as tf2's doTransform stamps it.

    Raises:
        TransformError: the lookup fails, or the pose's orientation is not a unit quaternion
            (InvalidArgumentError).
    """
    time = stamp_ns(pose.header.stamp) if time_ns is None else time_ns
    transform = buffer.lookup_transform(target_frame, pose.header.frame_id, time)
    p, q = pose.pose.position, pose.pose.orientation
    position, rotation = transform_pose(transform, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
    result = PoseStamped()
    result.header.frame_id = strip_frame(target_frame)
    result.header.stamp = to_time(transform.stamp_ns)
    out_p, out_q = result.pose.position, result.pose.orientation
    out_p.x, out_p.y, out_p.z = position
    out_q.x, out_q.y, out_q.z, out_q.w = rotation
    return result


def scan_points_in(buffer: TransformBuffer | Tf2Buffer, scan: LaserScan, target_frame: str,
                   time_ns: int | None = None) -> np.ndarray:
    """The scan's returns in [range_min, range_max] as (n, 2) points [m] in ``target_frame``:
    polar to x, y in the scan's frame (``wmr_common.geometry.scan_points``), then through
    ``target_frame -> scan frame`` at time_ns (None: the scan's stamp), projected on the
    target's x-y plane. Raises the TransformError family."""
    time = stamp_ns(scan.header.stamp) if time_ns is None else time_ns
    transform = buffer.lookup_transform(target_frame, scan.header.frame_id, time)
    points = scan_points(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min,
                         scan.range_max)
    return transform_points(transform, points)
