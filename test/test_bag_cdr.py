"""wmr_sim.bag.cdr: decoding CDR payloads from the ros2msg schema, checked against rclpy.

rclpy's serializer (the rmw typesupport) produces the payloads; decoding them with only the
schema text must give back every field value.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import Log, Parameter, ParameterEvent, ParameterValue
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, String

from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.bag import BagFormatError, MessageDecoder, normalize_type_name
from wmr_sim.bag.cdr import parse_definitions
from wmr_sim.bag.schemas import message_definition_text

pytestmark = pytest.mark.unit


def type_name_of(message) -> str:
    module = type(message).__module__.split('.')[0]
    return normalize_type_name(f'{module}/{type(message).__name__}')


def decode(message):
    name = type_name_of(message)
    return MessageDecoder(name, message_definition_text(name)).decode(
        serialize_message(message))


def assert_same(original, decoded, path='msg'):
    """Every field of the rclpy message equals the decoded field."""
    if hasattr(original, 'get_fields_and_field_types'):
        assert decoded._type == type_name_of(original), path
        for name in original.get_fields_and_field_types():
            assert_same(getattr(original, name), getattr(decoded, name), f'{path}.{name}')
    elif isinstance(original, (list, tuple)) and original and \
            hasattr(original[0], 'get_fields_and_field_types'):
        assert len(original) == len(decoded), path
        for index, (a, b) in enumerate(zip(original, decoded)):
            assert_same(a, b, f'{path}[{index}]')
    elif isinstance(original, (list, tuple)) and not original:
        assert len(decoded) == 0, path
    elif isinstance(original, str) or (isinstance(original, list) and
                                       all(isinstance(v, str) for v in original)):
        assert original == decoded, path
    else:
        assert np.array_equal(np.asarray(original), np.asarray(decoded)), path


def sample_messages():
    odometry = Odometry()
    odometry.header.stamp = Time(sec=12, nanosec=345)
    odometry.header.frame_id = 'odom'
    odometry.child_frame_id = 'base_link'
    odometry.pose.pose.position.x = 1.25
    odometry.pose.pose.orientation.z = 0.6
    odometry.pose.covariance = [float(i) for i in range(36)]
    odometry.twist.twist.angular.z = -0.5
    grid = OccupancyGrid()
    grid.info.width, grid.info.height, grid.info.resolution = 3, 2, 0.5
    grid.data = [0, 100, -1, 0, 50, 100]
    path = Path()
    path.header.frame_id = 'map'
    for i in range(4):
        pose = PoseStamped()
        pose.header.frame_id = f'p{i}'
        pose.pose.position.x = float(i)
        path.poses.append(pose)
    joints = JointState(name=['left_wheel_joint', 'right_wheel_joint'],
                        position=[0.1, 0.2], velocity=[1.5, -2.5], effort=[])
    state = ControllerState(law='f3mpi', distance_error=1.5, heading_error=-0.25,
                            left_command=0.3, right_command=0.4, waypoint_index=2,
                            waypoint_count=7, goal_reached=True)
    log = Log(level=Log.WARN, name='record', msg='héllo wörld', file='f.py', function='g',
              line=42)
    event = ParameterEvent(node='/planner', new_parameters=[
        Parameter(name='aco.alpha', value=ParameterValue(type=3, double_value=1.5)),
        Parameter(name='names', value=ParameterValue(type=9, string_array_value=['a', 'bc'])),
    ])
    return [odometry, grid, path, joints, state, WheelSpeeds(left=0.5, right=-0.5), log,
            event, String(data=''), String(data='x' * 3), Empty()]


@pytest.mark.parametrize('message', sample_messages(), ids=lambda m: type(m).__name__)
def test_decoded_fields_equal_rclpy_fields(message):
    assert_same(message, decode(message))


def test_numeric_arrays_come_back_as_numpy_arrays():
    grid = sample_messages()[1]
    data = decode(grid).data
    assert isinstance(data, np.ndarray) and data.dtype == np.int8
    assert data.tolist() == [0, 100, -1, 0, 50, 100]


def test_big_endian_payloads_are_decoded():
    # WheelSpeeds: header (stamp sec int32, nanosec uint32, frame_id string), left, right
    payload = b'\x00\x00\x00\x00' + struct.pack('>iI', 7, 8) + struct.pack('>I', 5) + \
        b'base\x00' + bytes(7) + struct.pack('>dd', 0.25, -0.75)  # left aligned to 8
    decoder = MessageDecoder('wmr_msgs/msg/WheelSpeeds',
                             message_definition_text('wmr_msgs/msg/WheelSpeeds'))
    decoded = decoder.decode(payload)
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (7, 8)
    assert (decoded.header.frame_id, decoded.left, decoded.right) == ('base', 0.25, -0.75)


def test_constants_are_not_fields():
    fields = parse_definitions('rcl_interfaces/msg/Log',
                               message_definition_text('rcl_interfaces/msg/Log'))
    assert [f.name for f in fields['rcl_interfaces/msg/Log']] == \
        ['stamp', 'level', 'name', 'msg', 'file', 'function', 'line']


@pytest.mark.parametrize('payload, match', [
    (b'\x00', 'shorter than its header'),
    (b'\x00\x07\x00\x00' + bytes(16), 'unsupported CDR encapsulation'),
    (serialize_message(WheelSpeeds())[:-3], 'CDR payload truncated'),
])
def test_malformed_payloads_raise_a_clear_error(payload, match):
    decoder = MessageDecoder('wmr_msgs/msg/WheelSpeeds',
                             message_definition_text('wmr_msgs/msg/WheelSpeeds'))
    with pytest.raises(BagFormatError, match=match):
        decoder.decode(payload)


def test_schemas_missing_a_dependency_or_in_idl_are_rejected():
    with pytest.raises(BagFormatError, match="lacks the definitions of \\['std_msgs/msg/Header'"):
        MessageDecoder('wmr_msgs/msg/WheelSpeeds', 'std_msgs/Header header\nfloat64 left\n')
    with pytest.raises(BagFormatError, match='ros2idl definitions are not supported'):
        parse_definitions('a/msg/B', 'int32 x\n' + '=' * 80 + '\nIDL: a/msg/C\nmodule a {};\n')
