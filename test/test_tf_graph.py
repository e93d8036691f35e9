"""The TF tree of a running graph (motors, robot, controller as processes) agrees with odom.

A viewer (RViz, Foxglove) places the robot from tf: map -> odom (tf_static, latched) and
odom -> base_link (tf). The probe subscribes as tf2's listener does (tf reliable volatile,
tf_static reliable transient local) and checks, while the controller drives to a goal, that
every odom has a transform with the same stamp and the same pose, and that the chain
map -> odom -> base_link puts base_link where odom says; the wmr listener
(``wmr_common.ros_tf``) in the probe finds the same pose.
"""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tf2_msgs.msg import TFMessage
from wmr_common.geometry import yaw_of
from wmr_common.ros_tf import lookup_pose, make_tf
from wmr_common.stamps import stamp_ns
from wmr_msgs.msg import ControllerState

from support.robots import TIMEOUT, SimRobot

pytestmark = pytest.mark.graph

GOAL = (3.0, 2.0)  # [m]


def compose(parent, child):
    """parent (x, y, yaw) then child (x, y, yaw) in parent's frame: the planar composition."""
    x, y, yaw = parent
    cx, cy, cyaw = child
    return (x + math.cos(yaw) * cx - math.sin(yaw) * cy,
            y + math.sin(yaw) * cx + math.cos(yaw) * cy, yaw + cyaw)


def planar(transform) -> tuple[float, float, float]:
    t, q = transform.translation, transform.rotation
    assert (t.z, q.x, q.y) == (0.0, 0.0, 0.0)  # planar: no height, no roll or pitch
    assert q.z * q.z + q.w * q.w == pytest.approx(1.0)
    return t.x, t.y, 2.0 * math.atan2(q.z, q.w)


def test_tf_tree_is_present_and_consistent_with_odom(graph, ros_probe) -> None:
    node = ros_probe.node
    odom: list[Odometry] = []
    tf: list[TFMessage] = []
    static: list[TFMessage] = []
    states: list[ControllerState] = []
    deep = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Odometry, '/odom', odom.append, deep)
    node.create_subscription(TFMessage, '/tf', tf.append, deep)
    node.create_subscription(TFMessage, '/tf_static', static.append, latched)
    node.create_subscription(ControllerState, '/controller/state', states.append, deep)
    goal_pub = node.create_publisher(PoseStamped, '/goal_pose', 10)
    buffer, _listener = make_tf(node, use_tf2_ros=False)

    robot = SimRobot.start(graph, pose=(1.0, -0.5, 0.4))
    robot.wait_until_matched(ros_probe, minimum={'odom': 2, 'tf': 1})
    ros_probe.wait_for(lambda: goal_pub.get_subscription_count() >= 1, TIMEOUT, 'goal matched')
    robot.unpause(ros_probe)
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x, goal.pose.position.y = GOAL
    goal_pub.publish(goal)
    ros_probe.wait_for(lambda: any(s.goal_reached and s.waypoint_count == 1 for s in states),
                       TIMEOUT, f'the goal {GOAL} reached')
    ros_probe.wait_for(lambda: len(tf) >= len(odom) > 0 and static, TIMEOUT, 'tf caught up')

    # map -> odom: one latched message, the identity (map and odom coincide in the simulator)
    (transforms,) = [message.transforms for message in static]
    (map_odom,) = transforms
    assert (map_odom.header.frame_id, map_odom.child_frame_id) == ('map', 'odom')
    assert planar(map_odom.transform) == (0.0, 0.0, 0.0)

    # odom -> base_link: exactly one transform per odom message, same stamp, same pose
    by_stamp = {}
    for message in tf:
        for transform in message.transforms:
            assert (transform.header.frame_id, transform.child_frame_id) == ('odom', 'base_link')
            stamp = (transform.header.stamp.sec, transform.header.stamp.nanosec)
            assert stamp not in by_stamp
            by_stamp[stamp] = transform.transform
    assert len(odom) > 50 and len(by_stamp) == len(odom)  # 100 Hz for the 0.8 s drive and more
    moved = 0.0
    for message in odom:
        transform = by_stamp[(message.header.stamp.sec, message.header.stamp.nanosec)]
        position, orientation = message.pose.pose.position, message.pose.pose.orientation
        assert (transform.translation.x, transform.translation.y, transform.translation.z) == \
            (position.x, position.y, position.z)
        assert (transform.rotation.x, transform.rotation.y, transform.rotation.z,
                transform.rotation.w) == (orientation.x, orientation.y, orientation.z,
                                          orientation.w)
        moved = max(moved, math.hypot(position.x - 1.0, position.y + 0.5))
    assert moved > 2.0  # the transforms followed a drive, not a robot at rest
    # the chain puts base_link at the goal: map -> odom -> base_link of the last odom
    last = odom[-1]
    chained = compose(planar(map_odom.transform), planar(
        by_stamp[(last.header.stamp.sec, last.header.stamp.nanosec)]))
    assert math.dist(chained[:2], GOAL) <= 0.1 + 1e-9  # the controller's goal_tolerance
    # the wmr listener heard the same tree: base_link in map at the last odom's stamp; at time
    # 0 (the latest common time: map -> odom is static) a stamp the robot sent, no older
    pose = lookup_pose(buffer, 'map', 'base_link', stamp_ns(last.header.stamp))
    assert pose[:2] == pytest.approx(chained[:2], abs=1e-12)
    assert pose.yaw == pytest.approx(yaw_of(last.pose.pose.orientation), abs=1e-12)
    latest = lookup_pose(buffer, 'map', 'base_link').stamp_ns
    assert latest >= stamp_ns(last.header.stamp)
    ros_probe.wait_for(lambda: latest in {stamp_ns(t.header.stamp) for m in tf
                                          for t in m.transforms}, TIMEOUT, 'that stamp on /tf')
