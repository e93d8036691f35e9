"""wmr_sim.bag.schemas: ros2msg schemas and RIHS01 hashes from the installed interfaces.

Independent truth: the installed .msg files themselves, rosbags' type store (its own parser of
the same definitions and its own RIHS01 implementation), and mcap-ros2-support's parser.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from ament_index_python.packages import get_package_share_directory
from mcap_ros2._dynamic import generate_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from wmr_sim.bag import UnknownTypeError, message_definition, normalize_type_name, type_hash
from wmr_sim.bag.schemas import DEFINITION_DELIMITER, message_definition_text

pytestmark = pytest.mark.unit

MISSION_TYPES = [
    'rosgraph_msgs/msg/Clock', 'wmr_msgs/msg/WheelSpeeds', 'sensor_msgs/msg/JointState',
    'nav_msgs/msg/Odometry', 'geometry_msgs/msg/PoseStamped', 'nav_msgs/msg/Path',
    'wmr_msgs/msg/ControllerState', 'nav_msgs/msg/OccupancyGrid',
    'rcl_interfaces/msg/ParameterEvent', 'rcl_interfaces/msg/Log', 'std_msgs/msg/String',
    'std_msgs/msg/Empty',
]


def msg_file(type_name: str) -> str:
    package, _, name = normalize_type_name(type_name).split('/')
    return (Path(get_package_share_directory(package)) / 'msg' / f'{name}.msg').read_text()


@pytest.fixture(scope='module')
def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    for name in ('WheelSpeeds', 'ControllerState'):
        store.register(get_types_from_msg(msg_file(f'wmr_msgs/msg/{name}'),
                                          f'wmr_msgs/msg/{name}'))
    return store


def sections(text: str) -> list[tuple[str, str]]:
    """(name, body) of each dependency section, split on the delimiter line."""
    parts = text.split('\n' + DEFINITION_DELIMITER + '\n')
    result = []
    for part in parts[1:]:
        header, _, body = part.partition('\n')
        result.append((header, body))
    return result


def nested_types(store, type_name: str) -> set[str]:
    """Every message type reachable from type_name's fields, by rosbags' own parse."""
    found: set[str] = set()

    def visit(name: str) -> None:
        for _field, (kind, detail) in store.fielddefs[name][1]:
            names = []
            if kind.name == 'NAME':
                names = [detail]
            elif kind.name in ('ARRAY', 'SEQUENCE') and detail[0][0].name == 'NAME':
                names = [detail[0][1]]
            for nested in names:
                if nested not in found:
                    found.add(nested)
                    visit(nested)

    visit(type_name)
    return found


def test_delimiter_is_exactly_80_equals_signs():
    assert DEFINITION_DELIMITER == '=' * 80


@pytest.mark.parametrize('type_name', MISSION_TYPES)
def test_schema_starts_with_the_installed_msg_file_and_holds_each_dependency_once(
        type_name, typestore):
    text = message_definition_text(type_name)
    assert text.startswith(msg_file(type_name))
    found = sections(text)
    names = [header for header, _ in found]
    assert all(header.startswith('MSG: ') for header in names)
    dependencies = [header[len('MSG: '):] for header in names]
    assert len(dependencies) == len(set(dependencies))
    assert set(dependencies) == nested_types(typestore, type_name)
    for dependency, (_header, body) in zip(dependencies, found):
        assert dependency.count('/') == 2 and '/msg/' in dependency  # pkg/msg/Type
        assert body.startswith(msg_file(dependency))


def test_dependencies_come_depth_first_in_sorted_order():
    # nav_msgs/Odometry uses std_msgs/Header, geometry_msgs/PoseWithCovariance and
    # TwistWithCovariance; PoseWithCovariance uses Pose, which uses Point and Quaternion.
    names = [h[len('MSG: '):] for h, _ in sections(message_definition_text(
        'nav_msgs/msg/Odometry'))]
    assert names == [
        'geometry_msgs/msg/PoseWithCovariance', 'geometry_msgs/msg/Pose',
        'geometry_msgs/msg/Point', 'geometry_msgs/msg/Quaternion',
        'geometry_msgs/msg/TwistWithCovariance', 'geometry_msgs/msg/Twist',
        'geometry_msgs/msg/Vector3', 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time']


def test_message_definition_names_the_schema_pkg_msg_type_with_ros2msg_encoding():
    name, encoding, data = message_definition('nav_msgs/Odometry')
    assert (name, encoding) == ('nav_msgs/msg/Odometry', 'ros2msg')
    assert data.decode() == message_definition_text('nav_msgs/msg/Odometry')


@pytest.mark.parametrize('type_name', MISSION_TYPES)
def test_an_independent_parser_accepts_every_schema(type_name):
    decoders = generate_dynamic(type_name, message_definition_text(type_name))
    assert type_name in decoders


@pytest.mark.parametrize('type_name', MISSION_TYPES)
def test_type_hash_matches_rosbags_rihs01(type_name, typestore):
    assert type_hash(type_name) == typestore.hash_rihs01(type_name)
    assert type_hash(type_name).startswith('RIHS01_')


@pytest.mark.parametrize('bad, match', [
    ('nav_msgs/msg/NoSuchType', 'NoSuchType.msg does not exist'),
    ('no_such_package/msg/Thing', "package 'no_such_package' is not in the ament index"),
    ('not a type', 'is not a ROS 2 message type name'),
    ('nav_msgs/srv/Odometry', 'is not a ROS 2 message type name'),
])
def test_unknown_or_malformed_types_raise_a_clear_error(bad, match):
    with pytest.raises(UnknownTypeError, match=match):
        message_definition_text(bad)


def test_type_names_are_normalized():
    assert normalize_type_name('std_msgs/String') == 'std_msgs/msg/String'
    assert normalize_type_name('std_msgs/msg/String') == 'std_msgs/msg/String'
