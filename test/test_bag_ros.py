"""wmr_sim.bag_ros: the bag core's QoS and type names against rclpy's own objects."""

from __future__ import annotations

import pytest
from nav_msgs.msg import Odometry
from rclpy.duration import Duration, Infinite
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from wmr_sim.bag import QosProfile, UnknownTypeError
from wmr_sim.bag.qos import INFINITE_NS
from wmr_sim.bag_ros import import_message_type, qos_from_rclpy, qos_to_rclpy

pytestmark = pytest.mark.unit


def test_import_message_type_by_name():
    assert import_message_type('nav_msgs/msg/Odometry') is Odometry
    assert import_message_type('nav_msgs/Odometry') is Odometry


@pytest.mark.parametrize('name, match', [
    ('no_such_pkg/msg/Thing', "message package 'no_such_pkg' is not installed"),
    ('nav_msgs/msg/Nothing', "'nav_msgs/msg/Nothing' is not a message type"),
    ('garbage', 'is not a ROS 2 message type name'),
])
def test_unknown_types_raise_a_clear_error(name, match):
    with pytest.raises(UnknownTypeError, match=match):
        import_message_type(name)


def test_rclpy_profiles_convert_both_ways():
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         deadline=Duration(seconds=2), lifespan=Infinite,
                         liveliness=LivelinessPolicy.AUTOMATIC,
                         liveliness_lease_duration=Duration(nanoseconds=5))
    ours = qos_from_rclpy(latched)
    assert ours == QosProfile(history='keep_last', depth=1, reliability='reliable',
                              durability='transient_local', deadline=2 * 10**9,
                              lifespan=INFINITE_NS, liveliness='automatic',
                              liveliness_lease_duration=5)
    assert qos_to_rclpy(ours) == latched


def test_unknown_policies_of_remote_endpoints_become_usable_ones():
    remote = QosProfile(history='unknown', depth=0, reliability='best_effort')
    profile = qos_to_rclpy(remote)
    assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == 1
    assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
