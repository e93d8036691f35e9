"""wmr_sim.bag.writer: the bag layout of ``ros2 bag record -s mcap`` (Jazzy).

Checked with the mcap library's own reader (independent of our reader) and PyYAML.
"""

from __future__ import annotations

import os

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from wmr_sim.bag import BagError, BagWriter, QosProfile, UnknownTypeError, type_hash
from wmr_sim.bag.metadata import INT64_MAX
from wmr_sim.bag.qos import serialize_qos_profiles
from wmr_sim.bag.schemas import message_definition_text

pytestmark = pytest.mark.unit

LATCHED = QosProfile(history='keep_last', depth=1, durability='transient_local')


def odometry(i: int) -> bytes:
    message = Odometry()
    message.header.stamp.sec = i
    message.header.frame_id = 'odom'
    message.child_frame_id = 'base_link'
    message.pose.pose.position.x = 0.1 * i
    return serialize_message(message)


def write_sample(directory, **options):
    writer = BagWriter(directory, **options)
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry', offered_qos_profiles=[QosProfile()])
    writer.add_topic('/chatter', 'std_msgs/String', offered_qos_profiles=[LATCHED, LATCHED],
                     type_description_hash='RIHS01_given')
    for i in range(50):
        writer.write('/odom', odometry(i), log_time=1_000 + 10 * i, publish_time=990 + 10 * i,
                     sequence=7 + i)
    writer.write('/chatter', serialize_message(String(data='hi')), log_time=1_005)
    writer.close()
    return writer


def read_all(path):
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = list(reader.iter_metadata())
        return reader.get_header(), summary, messages, metadata


def test_layout_is_bag_directory_with_numbered_mcap_and_metadata_yaml(tmp_path):
    writer = write_sample(tmp_path / 'run')
    assert sorted(os.listdir(tmp_path / 'run')) == ['metadata.yaml', 'run_0.mcap']
    assert writer.path == tmp_path / 'run' / 'run_0.mcap'


def test_header_schemas_and_channels_follow_rosbag2(tmp_path):
    write_sample(tmp_path / 'bag')
    header, summary, _, _ = read_all(tmp_path / 'bag' / 'bag_0.mcap')
    assert header.profile == 'ros2'
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {'nav_msgs/msg/Odometry', 'std_msgs/msg/String'}
    for name, schema in schemas.items():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == message_definition_text(name)
    channels = {c.topic: c for c in summary.channels.values()}
    assert all(c.message_encoding == 'cdr' for c in channels.values())
    assert set(channels['/odom'].metadata) == {'offered_qos_profiles', 'topic_type_hash'}
    assert channels['/odom'].metadata['topic_type_hash'] == type_hash('nav_msgs/msg/Odometry')
    assert channels['/chatter'].metadata == {
        'offered_qos_profiles': serialize_qos_profiles([LATCHED, LATCHED]),
        'topic_type_hash': 'RIHS01_given'}


def test_messages_keep_payload_times_and_sequence(tmp_path):
    write_sample(tmp_path / 'bag')
    _, summary, messages, _ = read_all(tmp_path / 'bag' / 'bag_0.mcap')
    odom = [m for _s, c, m in messages if c.topic == '/odom']
    assert [m.data for m in odom] == [odometry(i) for i in range(50)]
    assert [m.log_time for m in odom] == [1_000 + 10 * i for i in range(50)]
    assert [m.publish_time for m in odom] == [990 + 10 * i for i in range(50)]
    assert [m.sequence for m in odom] == [7 + i for i in range(50)]
    chatter = [m for _s, c, m in messages if c.topic == '/chatter']
    assert chatter[0].publish_time == 1_005 and chatter[0].sequence == 1  # defaults
    assert summary.statistics.message_count == 51


def test_rosbag2_metadata_record_at_open_and_at_close(tmp_path):
    write_sample(tmp_path / 'bag')
    _, _, _, records = read_all(tmp_path / 'bag' / 'bag_0.mcap')
    assert [r.name for r in records] == ['rosbag2', 'rosbag2']
    opened, closed = (yaml.safe_load(r.metadata['serialized_metadata']) for r in records)
    assert opened['message_count'] == 0 and opened['topics_with_message_count'] == []
    assert opened['starting_time']['nanoseconds_since_epoch'] == INT64_MAX
    metadata_yaml = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert closed == metadata_yaml['rosbag2_bagfile_information']


def test_metadata_yaml_counts_equal_the_messages_in_the_file(tmp_path):
    write_sample(tmp_path / 'bag')
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    _, summary, messages, _ = read_all(tmp_path / 'bag' / 'bag_0.mcap')
    counted: dict[str, int] = {}
    for _s, channel, _m in messages:
        counted[channel.topic] = counted.get(channel.topic, 0) + 1
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count']} == counted
    assert info['message_count'] == len(messages) == info['files'][0]['message_count']
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_000
    assert info['duration']['nanoseconds'] == 490
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['files'][0]['path'] == 'bag_0.mcap'
    assert info['ros_distro'] == 'jazzy' or info['ros_distro'] == os.environ.get('ROS_DISTRO')


@pytest.mark.parametrize('compression, expected', [('zstd', 'zstd'), ('none', '')])
def test_chunks_are_compressed_as_configured_and_sized(tmp_path, compression, expected):
    write_sample(tmp_path / 'bag', compression=compression, chunk_size=4096)
    with open(tmp_path / 'bag' / 'bag_0.mcap', 'rb') as stream:
        chunks = [r for r in StreamReader(stream, emit_chunks=True).records
                  if isinstance(r, Chunk)]
    assert len(chunks) > 3  # 50 Odometry messages of ~700 bytes in 4 KiB chunks
    assert {c.compression for c in chunks} == {expected}
    assert all(c.uncompressed_size < 4096 + 2000 for c in chunks)


def test_an_existing_directory_is_not_overwritten(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagError, match="already exists .* can't overwrite"):
        BagWriter(tmp_path / 'bag')


def test_bad_options_and_unknown_topics_or_types(tmp_path):
    with pytest.raises(BagError, match="unknown compression 'lz5'"):
        BagWriter(tmp_path / 'a', compression='lz5')
    with pytest.raises(BagError, match='chunk_size must be a positive'):
        BagWriter(tmp_path / 'b', chunk_size=0)
    writer = BagWriter(tmp_path / 'c')
    with pytest.raises(UnknownTypeError, match='NoSuch'):
        writer.add_topic('/x', 'std_msgs/msg/NoSuch')
    with pytest.raises(BagError, match="topic '/y' was not added"):
        writer.write('/y', b'\0\1\0\0', log_time=1)
    writer.add_topic('/s', 'std_msgs/msg/String')
    with pytest.raises(BagError, match='already recorded as std_msgs/msg/String'):
        writer.add_topic('/s', 'nav_msgs/msg/Odometry')
    writer.close()
    with pytest.raises(BagError, match='is closed'):
        writer.write('/s', serialize_message(String()), log_time=1)


def test_empty_bag_is_valid(tmp_path):
    BagWriter(tmp_path / 'bag').close()
    _, summary, messages, _ = read_all(tmp_path / 'bag' / 'bag_0.mcap')
    assert messages == [] and summary.statistics.message_count == 0
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['message_count'] == 0
    assert info['starting_time']['nanoseconds_since_epoch'] == INT64_MAX
