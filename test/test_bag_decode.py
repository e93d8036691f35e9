"""BagReader.decode (mcap-ros2-support's decoder factory on the bag's schema), against rclpy.

rclpy's serializer (the rmw typesupport) produces the payloads and a BagWriter records them;
decoding them with only the schema stored in the bag must give back every field value.
Malformed payloads and schemas are a BagFormatError naming the topic, never a library error.
"""

from __future__ import annotations

import array
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from mcap.writer import Writer
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import Log, Parameter, ParameterEvent, ParameterValue
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, String

from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.bag import BagError, BagFormatError, BagReader, BagWriter, normalize_type_name
from wmr_sim.bag.schemas import message_definition_text

pytestmark = pytest.mark.unit


def type_name_of(message) -> str:
    module = type(message).__module__.split('.')[0]
    return normalize_type_name(f'{module}/{type(message).__name__}')


def assert_same(original, decoded, path='msg'):
    """Every field of the rclpy message equals the decoded field, and there are no others."""
    if hasattr(original, 'get_fields_and_field_types'):
        assert normalize_type_name(decoded._type) == type_name_of(original), path
        # constants (e.g. Log.WARN) are not fields: the decoded object has exactly the fields
        assert list(decoded.__slots__) == list(original.get_fields_and_field_types()), path
        for name in original.get_fields_and_field_types():
            assert_same(getattr(original, name), getattr(decoded, name), f'{path}.{name}')
    elif isinstance(original, (list, tuple)) and original and \
            hasattr(original[0], 'get_fields_and_field_types'):
        assert len(original) == len(decoded), path
        for index, (a, b) in enumerate(zip(original, decoded)):
            assert_same(a, b, f'{path}[{index}]')
    else:
        assert leaf(original) == leaf(decoded), path


def leaf(value):
    """A field value as plain Python: numbers, strings, or a list of them.

    rclpy gives numeric arrays as numpy/array.array and byte[] as 1-byte bytes objects; the
    library gives uint8[]/byte[] as bytes and other arrays as lists.
    """
    if isinstance(value, (bytes, array.array)):
        return list(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list):
        return [v[0] if isinstance(v, bytes) and len(v) == 1 else v for v in value]
    return value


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
        Parameter(name='bytes', value=ParameterValue(type=5, byte_array_value=[b'\x01', b'\xff'])),
    ])
    return [odometry, grid, path, joints, state, WheelSpeeds(left=0.5, right=-0.5), log,
            event, String(data=''), String(data='x' * 3), Empty()]


def record(tmp_path, messages, name='bag'):
    """A bag with one topic per message (``/t<index>``); its reader."""
    writer = BagWriter(tmp_path / name)
    for index, message in enumerate(messages):
        topic = f'/t{index}'
        writer.add_topic(topic, type_name_of(message))
        writer.write(topic, serialize_message(message), log_time=index + 1)
    writer.close()
    return BagReader(tmp_path / name)


@pytest.fixture(scope='module')
def sample_bag(tmp_path_factory):
    return record(tmp_path_factory.mktemp('decode'), sample_messages())


@pytest.mark.parametrize('index', range(len(sample_messages())),
                         ids=[type(m).__name__ for m in sample_messages()])
def test_decoded_fields_equal_rclpy_fields(sample_bag, index):
    (message,) = sample_bag.messages([f'/t{index}'])
    assert_same(sample_messages()[index], sample_bag.decode(message))


def test_int8_cells_keep_their_sign(sample_bag):
    (message,) = sample_bag.messages(['/t1'])
    assert list(sample_bag.decode(message).data) == [0, 100, -1, 0, 50, 100]


def test_big_endian_payloads_are_decoded(tmp_path):
    # WheelSpeeds: header (stamp sec int32, nanosec uint32, frame_id string), left, right
    payload = b'\x00\x00\x00\x00' + struct.pack('>iI', 7, 8) + struct.pack('>I', 5) + \
        b'base\x00' + bytes(7) + struct.pack('>dd', 0.25, -0.75)  # left aligned to 8
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/wheel_cmd', 'wmr_msgs/msg/WheelSpeeds')
    writer.write('/wheel_cmd', payload, log_time=1)
    writer.close()
    reader = BagReader(tmp_path / 'bag')
    decoded = reader.decode(next(reader.messages()))
    assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (7, 8)
    assert (decoded.header.frame_id, decoded.left, decoded.right) == ('base', 0.25, -0.75)


@pytest.mark.parametrize('payload, cause', [
    (b'\x00', 'Invalid CDR data size 1'),
    (b'\x00\x07\x00\x00' + bytes(16), 'unsupported CDR encapsulation 0007'),
    (serialize_message(WheelSpeeds())[:-3], 'unpack'),
])
def test_malformed_payloads_raise_a_clear_error(tmp_path, payload, cause):
    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/wheel_cmd', 'wmr_msgs/msg/WheelSpeeds')
    writer.write('/wheel_cmd', payload, log_time=9)
    writer.close()
    reader = BagReader(tmp_path / 'bag')
    with pytest.raises(BagFormatError, match='message on /wheel_cmd at log time 9 ns does not '
                       r'match its schema wmr_msgs/msg/WheelSpeeds \(.*' + cause):
        reader.decode(next(reader.messages()))


def raw_bag(path, schema_encoding: str, schema_text: str) -> BagReader:
    """A ROS 2 MCAP with one WheelSpeeds topic whose schema is given, written without wmr."""
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2')
        schema = writer.register_schema('wmr_msgs/msg/WheelSpeeds', schema_encoding,
                                        schema_text.encode())
        channel = writer.register_channel('/wheel_cmd', 'cdr', schema)
        writer.add_message(channel, log_time=3, data=serialize_message(WheelSpeeds()),
                           publish_time=3)
        writer.finish()
    return BagReader(path)


def test_a_schema_missing_a_dependency_is_a_format_error(tmp_path):
    reader = raw_bag(tmp_path / 'partial.mcap', 'ros2msg',
                     'std_msgs/Header header\nfloat64 left\nfloat64 right\n')
    with pytest.raises(BagFormatError, match=r'log time 3 ns does not match its schema.*'
                       r'[Dd]efinition not found'):
        reader.decode(next(reader.messages()))


def test_an_idl_schema_is_refused(tmp_path):
    reader = raw_bag(tmp_path / 'idl.mcap', 'ros2idl', 'module wmr_msgs { };')
    with pytest.raises(BagFormatError, match="schema encoding 'ros2idl', only ros2msg"):
        reader.decode(next(reader.messages()))


def test_the_complete_schema_text_decodes_without_the_installed_types(tmp_path):
    # the schema carries every dependency: the bag decodes with the same text it was written with
    text = message_definition_text('wmr_msgs/msg/WheelSpeeds')
    reader = raw_bag(tmp_path / 'full.mcap', 'ros2msg', text)
    decoded = reader.decode(next(reader.messages()))
    assert (decoded.left, decoded.right, decoded.header.frame_id) == (0.0, 0.0, '')
    with pytest.raises(BagError, match="no topic '/nope'"):
        reader.decoder('/nope')
