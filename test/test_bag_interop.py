"""Bags written by wmr_sim.bag open in the independent readers users have.

mcap-ros2-support (Foxglove's decoder) and rosbags (its Jazzy type store plus our .msg files)
must read every message of a bag with every mission type, wmr_msgs included; the bag core must
not need rclpy.
"""

from __future__ import annotations

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.bag import BagReader, BagWriter, QosProfile

from support.bags import jazzy_typestore_with_wmr_msgs

pytestmark = pytest.mark.unit

LATCHED = QosProfile(history='keep_last', depth=1, durability='transient_local')


def mission_messages():
    grid = OccupancyGrid()
    grid.info.width = grid.info.height = 4
    grid.info.resolution = 0.5
    grid.data = [0] * 15 + [100]
    path = PathMsg()
    path.poses = [PoseStamped() for _ in range(3)]
    return {
        '/clock': (Clock, [Clock() for _ in range(5)], []),
        '/odom': (Odometry, [Odometry(child_frame_id='base_link') for _ in range(20)], []),
        '/wheel_cmd': (WheelSpeeds, [WheelSpeeds(left=0.1 * i) for i in range(10)], []),
        '/wheel_speeds': (WheelSpeeds, [WheelSpeeds(right=0.2 * i) for i in range(10)], []),
        '/joint_states': (JointState, [JointState(name=['left_wheel_joint'], position=[0.5],
                                                  velocity=[1.0], effort=[2.0])
                                       for _ in range(10)], []),
        '/controller/state': (ControllerState, [ControllerState(law='pid', waypoint_count=3)
                                                for _ in range(7)], []),
        '/goal_pose': (PoseStamped, [PoseStamped()], []),
        '/plan': (PathMsg, [path], [LATCHED]),
        '/map': (OccupancyGrid, [grid], [LATCHED]),
    }


@pytest.fixture(scope='module')
def mission_bag(tmp_path_factory):
    directory = tmp_path_factory.mktemp('interop') / 'mission'
    writer = BagWriter(directory, chunk_size=4096)
    log_time = 1_000_000
    for topic, (message_type, messages, qos) in mission_messages().items():
        type_name = f'{message_type.__module__.split(".")[0]}/msg/{message_type.__name__}'
        writer.add_topic(topic, type_name, offered_qos_profiles=qos or [QosProfile()])
        for message in messages:
            log_time += 1_000
            writer.write(topic, serialize_message(message), log_time)
    writer.close()
    return directory


def expected_counts():
    return {topic: len(messages) for topic, (_t, messages, _q) in mission_messages().items()}


def test_mcap_ros2_support_decodes_every_message(mission_bag):
    counts: dict[str, int] = {}
    with open(mission_bag / 'mission_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/controller/state':
                assert decoded.law == 'pid' and decoded.waypoint_count == 3
            if channel.topic == '/map':
                assert list(decoded.data)[-1] == 100
    assert counts == expected_counts()


@pytest.mark.parametrize('which', ['directory', 'single mcap'])
def test_rosbags_reads_the_directory_and_the_single_file(mission_bag, which):
    path = mission_bag if which == 'directory' else mission_bag / 'mission_0.mcap'
    counts: dict[str, int] = {}
    with AnyReader([path], default_typestore=jazzy_typestore_with_wmr_msgs()) as reader:
        for connection, _timestamp, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == '/wheel_cmd':
                assert message.right == 0.0
    assert counts == expected_counts()


def test_rosbags_sees_our_metadata_and_qos(mission_bag):
    with Rosbag2Reader(mission_bag) as reader:
        assert reader.message_count == sum(expected_counts().values())
        topics = {c.topic: c for c in reader.connections}
        assert topics['/map'].msgtype == 'nav_msgs/msg/OccupancyGrid'
        (profile,) = topics['/map'].ext.offered_qos_profiles
        assert profile.durability.name.lower() == 'transient_local'


def test_metadata_counts_equal_the_messages_in_the_file(mission_bag):
    info = yaml.safe_load((mission_bag / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    in_file: dict[str, int] = {}
    with open(mission_bag / 'mission_0.mcap', 'rb') as stream:
        for _schema, channel, _message in make_reader(stream).iter_messages():
            in_file[channel.topic] = in_file.get(channel.topic, 0) + 1
    in_metadata = {t['topic_metadata']['name']: t['message_count']
                   for t in info['topics_with_message_count']}
    assert in_metadata == in_file == expected_counts()
    assert info['message_count'] == sum(in_file.values())


def test_our_reader_agrees(mission_bag):
    reader = BagReader(mission_bag)
    assert {n: t.message_count for n, t in reader.topics.items()} == expected_counts()
    assert all(reader.decode(m) is not None for m in reader.messages())
