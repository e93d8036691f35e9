"""Bags the tests write or read with independent readers (mcap-ros2-support, rosbags).

- :func:`write_synthetic_mission`: a 16 s mission whose every quantity has a closed form
  (``PLAN``, ``DEPART``, ``ARRIVE``, ``CORNER``, :func:`robot_pose`), what test_report.py checks
  the report against;
- :func:`write_odometry_bag`: 2 s of /odom, /chatter and a latched /map, for replay;
- :func:`check_independent_readers`, :func:`jazzy_typestore_with_wmr_msgs`: the recorded bag
  read by Foxglove's decoder and by rosbags' Jazzy type store with our .msg files.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import OccupancyGrid, Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from wmr_msgs.msg import ControllerState, WheelSpeeds
from wmr_sim.bag import BagWriter, QosProfile

__all__ = ['ARRIVE', 'CORNER', 'DEPART', 'EPOCH', 'LATCHED', 'PLAN', 'check_independent_readers',
           'grid', 'path',
           'jazzy_typestore_with_wmr_msgs', 'robot_pose', 'write_odometry_bag',
           'write_synthetic_mission']

EPOCH = 1_700_000_000_000_000_000  # [ns] log clock at sim time 0
PLAN = [(1.0, 1.0), (8.0, 1.0), (8.0, 8.0)]  # [m], length 14
DEPART, ARRIVE = 1.0, 15.5  # [s] sim time: plan received, goal reached
CORNER = DEPART + 6.9 / (13.8 / (ARRIVE - DEPART))  # [s] at (7.9, 1.1)
LATCHED = [QosProfile(history='keep_last', depth=1, durability='transient_local')]


def robot_pose(t: float) -> tuple[float, float, float]:
    """x [m], y [m], yaw [rad] at sim time t: 13.8 m at constant speed from DEPART to ARRIVE."""
    s = min(max(t - DEPART, 0.0), ARRIVE - DEPART) * 13.8 / (ARRIVE - DEPART)
    if s <= 6.9:
        return 1.0 + s, 1.1, 0.0
    return 7.9, 1.1 + (s - 6.9), math.pi / 2


def stamp(message, t: float, stamped: bool) -> None:
    if stamped:
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(round(t * 1e9), 10**9)


def grid(values: np.ndarray, frame: str = 'map') -> OccupancyGrid:
    message = OccupancyGrid()
    message.header.frame_id = frame
    message.info.resolution = 0.5
    message.info.height, message.info.width = values.shape
    message.info.origin.orientation.w = 1.0
    message.data = [int(v) for v in values.ravel()]
    return message


def path(points, frame: str = 'map') -> PathMsg:
    message = PathMsg()
    message.header.frame_id = frame
    for x, y in points:
        pose = PoseStamped()
        pose.header.frame_id = frame
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation.w = 1.0
        message.poses.append(pose)
    return message


def write_synthetic_mission(directory, *, stamped: bool = True, time_scale: float = 1.0,
                            pheromone: bool = True, namespace: str = ''):
    """A 16 s mission bag; log time = EPOCH + sim time * time_scale; unstamped: stamps 0;
    every topic under ``namespace`` (its clock too, as a namespaced graph remaps it)."""
    writer = BagWriter(directory)
    topics = {'/clock': 'rosgraph_msgs/msg/Clock', '/odom': 'nav_msgs/msg/Odometry',
              '/controller/state': 'wmr_msgs/msg/ControllerState',
              '/wheel_cmd': 'wmr_msgs/msg/WheelSpeeds', '/wheel_speeds': 'wmr_msgs/msg/WheelSpeeds',
              '/goal_pose': 'geometry_msgs/msg/PoseStamped', '/map': 'nav_msgs/msg/OccupancyGrid',
              '/plan': 'nav_msgs/msg/Path', '/waypoints': 'nav_msgs/msg/Path'}
    if pheromone:
        topics['/planner/pheromone'] = 'nav_msgs/msg/OccupancyGrid'
    for topic, type_name in topics.items():
        latched = topic in ('/map', '/plan', '/waypoints', '/planner/pheromone')
        writer.add_topic(namespace + topic, type_name,
                         offered_qos_profiles=LATCHED if latched else [])

    def write(topic: str, message, t: float) -> None:
        writer.write(namespace + topic, serialize_message(message),
                     EPOCH + round(t * time_scale * 1e9))

    occupancy = np.zeros((20, 20), dtype=int)
    occupancy[8:12, 8:12] = 100  # x, y in [4, 6]
    occupancy[0, 0] = -1  # unknown is not an obstacle
    write('/map', grid(occupancy), 0.0)
    write('/plan', path(PLAN), 0.9)
    write('/waypoints', path(PLAN), 0.9)
    if pheromone:
        write('/planner/pheromone', grid(np.arange(400).reshape(20, 20) % 101), 0.9)
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x, goal.pose.position.y = PLAN[-1]
    stamp(goal, 0.5, stamped)
    write('/goal_pose', goal, 0.5)
    for k in range(1601):  # 100 Hz: /clock and /odom; the corner time is on the grid
        t = k / 100
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(k * 10_000_000, 10**9)
        write('/clock', clock, t)
        x, y, yaw = robot_pose(t)
        odometry = Odometry(child_frame_id='base_link')
        odometry.header.frame_id = 'odom'
        stamp(odometry, t, stamped)
        odometry.pose.pose.position.x, odometry.pose.pose.position.y = x, y
        odometry.pose.pose.orientation.z = math.sin(yaw / 2)
        odometry.pose.pose.orientation.w = math.cos(yaw / 2)
        write('/odom', odometry, t)
        if k % 5 == 0:  # 20 Hz: controller
            active = t >= DEPART
            state = ControllerState(law='f3mpi', waypoint_count=3 if active else 0,
                                    waypoint_index=2 if t >= CORNER else 1,
                                    goal_reached=t >= ARRIVE)
            state.distance_error = math.hypot(8.0 - x, 8.0 - y) if active else 0.0
            state.heading_error = 0.2 * math.sin(t)
            stamp(state, t, stamped)
            write('/controller/state', state, t)
            command = WheelSpeeds(left=0.9, right=1.0)
            stamp(command, t, stamped)
            write('/wheel_cmd', command, t)
            actual = WheelSpeeds(left=0.85, right=0.95)
            stamp(actual, t, stamped)
            write('/wheel_speeds', actual, t)
    writer.close()
    return directory


def write_odometry_bag(directory):
    """2 s of /odom at 50 Hz, /chatter at 5 Hz and a latched /map; no /clock."""
    writer = BagWriter(directory)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry', offered_qos_profiles=[QosProfile()])
    writer.add_topic('/chatter', 'std_msgs/msg/String', offered_qos_profiles=[QosProfile()])
    writer.add_topic('/map', 'nav_msgs/msg/OccupancyGrid', offered_qos_profiles=[QosProfile(
        history='keep_last', depth=1, durability='transient_local')])
    start = 5_000_000_000
    grid = OccupancyGrid()
    grid.info.width = grid.info.height = 2
    grid.data = [0, 100, 0, 0]
    writer.write('/map', serialize_message(grid), start)
    for i in range(100):
        odometry = Odometry()
        odometry.header.stamp.sec = i
        writer.write('/odom', serialize_message(odometry), start + i * 20_000_000)
        if i % 10 == 0:
            writer.write('/chatter', serialize_message(String(data=str(i))),
                         start + i * 20_000_000 + 1)
    writer.close()
    return directory


def jazzy_typestore_with_wmr_msgs():
    store = get_typestore(Stores.ROS2_JAZZY)
    share = Path(get_package_share_directory('wmr_msgs')) / 'msg'
    for name in ('WheelSpeeds', 'ControllerState'):
        store.register(get_types_from_msg((share / f'{name}.msg').read_text(),
                                          f'wmr_msgs/msg/{name}'))
    return store


def check_independent_readers(bag: Path, published: dict[str, int]) -> None:
    """Foxglove's mcap-ros2-support and rosbags read every message of ``bag``; the counts
    agree with metadata.yaml and with ``published`` (topic -> messages)."""
    (mcap_file,) = bag.glob('*.mcap')
    decoded: dict[str, int] = {}
    with open(mcap_file, 'rb') as stream:
        for _s, channel, _m, message in make_reader(
                stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic == '/controller/state':
                assert message.law == 'f3mpi'
    for path in (bag, mcap_file):
        read: dict[str, int] = {}
        with AnyReader([path], default_typestore=jazzy_typestore_with_wmr_msgs()) as reader:
            for connection, _t, raw in reader.messages():
                if connection.topic in published or connection.topic == '/map':
                    reader.deserialize(raw, connection.msgtype)
                read[connection.topic] = read.get(connection.topic, 0) + 1
        assert read == decoded
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count'] if t['message_count']} == decoded
    for topic, count in published.items():
        assert decoded[topic] == count
