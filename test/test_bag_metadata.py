"""wmr_sim.bag.metadata: rosbag2 BagMetadata version 9 in yaml-cpp's block style."""

from __future__ import annotations

import pytest
import yaml

from wmr_sim.bag import (
    BagFormatError,
    BagMetadata,
    FileInformation,
    QosProfile,
    TopicInformation,
    TopicMetadata,
)
from wmr_sim.bag.errors import BagNotFoundError
from wmr_sim.bag.metadata import INT64_MAX, emit_yaml, read_metadata_file

pytestmark = pytest.mark.unit


def example() -> BagMetadata:
    topic = TopicMetadata('/odom', 'nav_msgs/msg/Odometry', 'cdr',
                          [QosProfile(history='unknown', depth=0)], 'RIHS01_abc')
    return BagMetadata(duration=2_500_000_000, starting_time=1_700_000_000_000_000_000,
                       message_count=5, topics_with_message_count=[TopicInformation(topic, 5)],
                       relative_file_paths=['bag_0.mcap'],
                       files=[FileInformation('bag_0.mcap', 1_700_000_000_000_000_000,
                                              2_500_000_000, 5)],
                       ros_distro='jazzy')


def test_yaml_is_in_yaml_cpp_block_style():
    # Sequences indented under their key, "" for empty strings, ~ for an empty map, [] for an
    # empty list, no trailing newline (what rosbag2's YAML::Dump produces).
    text = emit_yaml({'a': {'b': 1, 'c': ''}, 'd': [{'e': 'x', 'f': {'g': True}}, 'h'],
                      'i': [], 'j': None, 'k': '/topic', 'l': 'two words', 'm': '123'})
    assert text == '\n'.join([
        'a:',
        '  b: 1',
        '  c: ""',
        'd:',
        '  - e: x',
        '    f:',
        '      g: true',
        '  - h',
        'i: []',
        'j: ~',
        'k: /topic',
        'l: "two words"',
        'm: "123"',
    ])
    assert yaml.safe_load(text)['m'] == '123'


def test_metadata_yaml_has_rosbag2_keys_in_rosbag2_order():
    node = yaml.safe_load(example().to_yaml())
    info = node['rosbag2_bagfile_information']
    assert list(node) == ['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['duration'] == {'nanoseconds': 2_500_000_000}
    assert info['starting_time'] == {'nanoseconds_since_epoch': 1_700_000_000_000_000_000}
    topic = info['topics_with_message_count'][0]
    assert topic['message_count'] == 5
    assert list(topic['topic_metadata']) == ['name', 'type', 'serialization_format',
                                             'offered_qos_profiles', 'type_description_hash']
    # version 9 writes the profiles as a YAML list (not a YAML text as versions <= 8 did)
    assert topic['topic_metadata']['offered_qos_profiles'][0]['history'] == 'unknown'
    assert info['files'][0] == {'path': 'bag_0.mcap',
                                'starting_time': {'nanoseconds_since_epoch':
                                                  1_700_000_000_000_000_000},
                                'duration': {'nanoseconds': 2_500_000_000}, 'message_count': 5}
    assert info['custom_data'] is None and info['compression_format'] == ''


def test_serialized_metadata_is_the_same_mapping_without_the_outer_key():
    metadata = example()
    assert yaml.safe_load(metadata.serialized()) == \
        yaml.safe_load(metadata.to_yaml())['rosbag2_bagfile_information']


def test_round_trip_through_text_and_file(tmp_path):
    metadata = example()
    assert BagMetadata.from_yaml(metadata.to_yaml()) == metadata
    assert BagMetadata.from_yaml(metadata.serialized()) == metadata
    metadata.write(tmp_path)
    assert read_metadata_file(tmp_path) == metadata


def test_empty_bag_metadata_keeps_rosbag2_sentinels():
    info = yaml.safe_load(BagMetadata().to_yaml())['rosbag2_bagfile_information']
    assert info['starting_time']['nanoseconds_since_epoch'] == INT64_MAX
    assert info['topics_with_message_count'] == [] and info['message_count'] == 0


def test_version_8_metadata_with_qos_as_text_is_read():
    node = example().to_node()
    node['version'] = 8
    profiles = node['topics_with_message_count'][0]['topic_metadata']
    profiles['offered_qos_profiles'] = yaml.safe_dump(profiles['offered_qos_profiles'])
    parsed = BagMetadata.from_node(node)
    assert parsed.topics_with_message_count[0].topic_metadata.offered_qos_profiles == \
        [QosProfile(history='unknown', depth=0)]


@pytest.mark.parametrize('text, match', [
    ('rosbag2_bagfile_information: [', 'not valid YAML'),
    ('something_else: 1', 'not a rosbag2 metadata file'),
    ('rosbag2_bagfile_information:\n  version: 9\n', "missing field 'storage_identifier'"),
    ('rosbag2_bagfile_information:\n  version: nine\n', 'malformed bag metadata'),
])
def test_malformed_metadata_files_name_the_file_and_the_problem(tmp_path, text, match):
    (tmp_path / 'metadata.yaml').write_text(text)
    with pytest.raises(BagFormatError, match=match) as error:
        read_metadata_file(tmp_path)
    assert str(tmp_path / 'metadata.yaml') in str(error.value)


def test_missing_metadata_file(tmp_path):
    with pytest.raises(BagNotFoundError, match='metadata.yaml: no such file'):
        read_metadata_file(tmp_path)
