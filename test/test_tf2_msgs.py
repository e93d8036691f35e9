"""tf2_msgs: the workspace's stand-in (src/tf2_msgs) hashes like upstream's, so viewers read /tf.

RViz and Foxglove on a full ROS install match a topic's type by name and RIHS01 type hash; the
hashes asserted here are upstream's (ROS 2 Jazzy, ros2/geometry2 tf2_msgs), seen in public
material and recomputed by a second library (rosbags' Jazzy type store). On an underlay that has
tf2_msgs the installed package is used and must give the same answers.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory
from conftest import REPO_ROOT
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore

# RIHS01 of tf2_msgs/msg/TFMessage in ROS 2 Jazzy, as seen in public material: the /tf_static
# liveliness token that rmw_zenoh_cpp 0.2.13 announced for Jazzy's tf2_ros
# static_transform_publisher, captured in xblick/xblick tests/test_ros.py (STATIC_TF, commit
# 889f94486d095ea542e435627a353e6cd1f80cd8); the same value is asserted as "hash_matches_jazzy"
# by a Rust ROS 2 client's tf2_msgs binding and listed in rmw_zenoh key-expression captures.
TF_MESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
# RIHS01 of tf2_msgs/msg/TF2Error in Jazzy, as seen in a public C++ CdrTopicInfo table of Jazzy
# type hashes (type name tf2_msgs::msg::dds_::TF2Error_)
TF2_ERROR_HASH = 'RIHS01_db2485e7d6a0ec75bf087e058ee45df682acc3a621ca7780503d10aac141809a'
UPSTREAM = {'TFMessage': TF_MESSAGE_HASH, 'TF2Error': TF2_ERROR_HASH}


def installed_hash(name: str) -> str:
    share = Path(get_package_share_directory('tf2_msgs'))
    document = json.loads((share / 'msg' / f'{name}.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in document['type_hashes']}
    return hashes[f'tf2_msgs/msg/{name}']


@pytest.mark.unit
@pytest.mark.parametrize('name', sorted(UPSTREAM))
def test_installed_type_hash_is_upstreams(name):
    assert installed_hash(name) == UPSTREAM[name]


@pytest.mark.unit
@pytest.mark.parametrize('name', sorted(UPSTREAM))
def test_rosbags_jazzy_type_store_computes_the_same_hash(name):
    # rosbags hashes its own copy of the Jazzy definitions (REP 2011), independently of rosidl
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01(f'tf2_msgs/msg/{name}') == UPSTREAM[name]


@pytest.mark.unit
def test_fields_and_constants_are_upstreams():
    from tf2_msgs.msg import TF2Error, TFMessage

    store = get_typestore(Stores.ROS2_JAZZY)
    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'}
    constants, fields = store.fielddefs['tf2_msgs/msg/TF2Error']
    assert [name for name, _definition in fields] == \
        list(TF2Error.get_fields_and_field_types()) == ['error', 'error_string']
    assert {name: getattr(TF2Error, name) for name, _type, _value in constants} == \
        {name: value for name, _type, value in constants}
    assert TF2Error.TRANSFORM_ERROR == 6


@pytest.mark.unit
def test_a_tf_message_round_trips_and_rosbags_reads_its_bytes():
    from tf2_msgs.msg import TFMessage

    transform = TransformStamped()
    transform.header.frame_id, transform.child_frame_id = 'odom', 'base_link'
    transform.header.stamp.sec = 3
    transform.transform.translation.x = 1.5
    transform.transform.rotation.z, transform.transform.rotation.w = 0.6, 0.8
    message = TFMessage(transforms=[transform, TransformStamped(child_frame_id='wheel')])
    data = serialize_message(message)
    assert deserialize_message(data, TFMessage) == message
    decoded = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data, 'tf2_msgs/msg/TFMessage')
    assert [t.child_frame_id for t in decoded.transforms] == ['base_link', 'wheel']
    assert decoded.transforms[0].transform.rotation.w == 0.8


@pytest.mark.unit
def test_a_publisher_offers_upstreams_hash_on_the_graph(ros_probe):
    from tf2_msgs.msg import TFMessage

    ros_probe.node.create_publisher(TFMessage, 'tf', 10)
    (endpoint,) = ros_probe.node.get_publishers_info_by_topic('/tf')
    assert endpoint.topic_type == 'tf2_msgs/msg/TFMessage'
    assert str(endpoint.topic_type_hash) == TF_MESSAGE_HASH


@pytest.mark.unit
def test_a_bag_records_upstreams_hash(tmp_path):
    import yaml

    from wmr_sim.bag import BagWriter

    with BagWriter(tmp_path / 'bag') as writer:
        writer.add_topic('/tf', 'tf2_msgs/msg/TFMessage')
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    (topic,) = info['rosbag2_bagfile_information']['topics_with_message_count']
    assert topic['topic_metadata']['type_description_hash'] == TF_MESSAGE_HASH


# --- the build uses an underlay's tf2_msgs when there is one ----------------------------------

SCRIPT = REPO_ROOT / 'scripts' / 'underlay_skips.sh'


def underlay_skips(prefixes: list[Path], *packages: str) -> str:
    environment = dict(os.environ, AMENT_PREFIX_PATH=':'.join(str(p) for p in prefixes))
    completed = subprocess.run([str(SCRIPT), *packages], capture_output=True, text=True,
                               env=environment, timeout=30)
    assert completed.returncode == 0, completed.stderr
    return completed.stdout.strip()


def ament_prefix(root: Path, *packages: str) -> Path:
    index = root / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    for package in packages:
        (index / package).write_text('')
    return root


@pytest.mark.slow
def test_an_underlay_with_tf2_msgs_makes_colcon_skip_the_stand_in(tmp_path):
    venv = ament_prefix(tmp_path / 'venv', 'geometry_msgs')
    ros = ament_prefix(tmp_path / 'opt_ros_jazzy', 'geometry_msgs', 'tf2_msgs')
    assert underlay_skips([venv], 'tf2_msgs') == ''
    assert underlay_skips([venv, ros], 'tf2_msgs') == '--packages-skip tf2_msgs'
    assert underlay_skips([venv, ros], 'tf2_msgs', 'nothing_msgs') == \
        '--packages-skip tf2_msgs'


@pytest.mark.slow
def test_the_workspaces_own_install_is_not_an_underlay(tmp_path):
    # after a build, install/tf2_msgs is on AMENT_PREFIX_PATH: it must not skip itself
    own = REPO_ROOT / 'install' / 'tf2_msgs'
    if not (own / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'tf2_msgs').exists():
        pytest.skip('the stand-in was not built here (the underlay has tf2_msgs)')
    assert underlay_skips([own, ament_prefix(tmp_path / 'venv', 'rclpy')], 'tf2_msgs') == ''


@pytest.mark.unit
def test_the_makefile_passes_the_skips_to_colcon():
    makefile = (REPO_ROOT / 'Makefile').read_text()
    assert re.search(r'colcon build .*\\\n\s+\$\$\(scripts/underlay_skips\.sh tf2_msgs\)',
                     makefile)


@pytest.mark.slow
def test_the_stand_in_refuses_to_shadow_an_installed_tf2_msgs(tmp_path):
    """A plain `colcon build` on a ROS install stops with the way out instead of overlaying it."""
    import shutil

    if shutil.which('cmake') is None:
        pytest.skip('cmake is not installed')
    ros = ament_prefix(tmp_path / 'opt_ros_jazzy', 'tf2_msgs')
    # the underlay alone: the check comes before anything else is looked up
    environment = dict(os.environ, AMENT_PREFIX_PATH=str(ros))
    completed = subprocess.run(
        ['cmake', '-S', str(REPO_ROOT / 'src' / 'tf2_msgs'), '-B', str(tmp_path / 'build'),
         f'-DCMAKE_INSTALL_PREFIX={tmp_path / "install"}'],
        capture_output=True, text=True, env=environment, timeout=120)
    assert completed.returncode != 0
    output = ' '.join((completed.stdout + completed.stderr).split())
    assert f'tf2_msgs is already installed in {ros}' in output
    assert 'colcon build --packages-skip tf2_msgs' in output
