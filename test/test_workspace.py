"""The workspace foundation: interfaces, package layout, README truth, CI entry point."""

from __future__ import annotations

import configparser
import importlib
import json
import math
import os
import re
import subprocess
import time
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory
from conftest import REPO_ROOT
from rclpy.serialization import deserialize_message, serialize_message

README = (REPO_ROOT / 'README.md').read_text()

# (package, interface kind, type name): every interface wmr_msgs defines.
WMR_INTERFACES = [
    ('wmr_msgs', 'msg', 'WheelSpeeds'),
    ('wmr_msgs', 'msg', 'ControllerState'),
    ('wmr_msgs', 'msg', 'Contact'),
    ('wmr_msgs', 'msg', 'ReplanEvent'),
    ('wmr_msgs', 'srv', 'PlanPath'),
    ('wmr_msgs', 'action', 'NavigateToPose'),
]


def _interface_files() -> list[tuple[str, str, str]]:
    """Every .msg/.srv/.action under src/wmr_msgs, so a new type cannot skip these tests."""
    root = REPO_ROOT / 'src' / 'wmr_msgs'
    return sorted(('wmr_msgs', path.parent.name, path.stem)
                  for kind in ('msg', 'srv', 'action') for path in (root / kind).glob(f'*.{kind}'))


@pytest.mark.unit
def test_interface_list_is_complete() -> None:
    assert sorted(WMR_INTERFACES) == _interface_files()


def _import(package: str, kind: str, name: str):
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _filled(message):
    """Set every field of a message to a non-default value, recursively."""
    for field, kind in message.get_fields_and_field_types().items():
        value = getattr(message, field)
        fixed = re.fullmatch(r'(\w+)\[(\d+)\]', kind)  # e.g. the goal id's uint8[16]
        if fixed:
            base, size = fixed.group(1), int(fixed.group(2))
            element = 1.25 if base in ('float', 'double') else 7
            setattr(message, field, [element] * size)
        elif kind.startswith('sequence<'):
            continue
        elif kind == 'string':
            setattr(message, field, f'{field}-value')
        elif kind == 'boolean':
            setattr(message, field, True)
        elif kind.startswith(('float', 'double')):
            setattr(message, field, 1.25)
        elif kind.startswith(('int', 'uint')):
            setattr(message, field, 7)
        elif hasattr(value, 'get_fields_and_field_types'):
            _filled(value)
    return message


@pytest.mark.unit
@pytest.mark.parametrize('package,kind,name', WMR_INTERFACES)
def test_interface_round_trips_through_cdr(package: str, kind: str, name: str) -> None:
    cls = _import(package, kind, name)
    if kind == 'msg':
        parts = [cls]
    elif kind == 'srv':
        parts = [cls.Request, cls.Response]
    else:  # the action's own parts and the wrappers rclpy.action sends them in
        parts = [cls.Goal, cls.Result, cls.Feedback, cls.Impl.FeedbackMessage,
                 cls.Impl.SendGoalService.Request, cls.Impl.SendGoalService.Response,
                 cls.Impl.GetResultService.Request, cls.Impl.GetResultService.Response]
    for part in parts:
        message = _filled(part())
        data = serialize_message(message)
        assert isinstance(data, bytes) and len(data) > 8
        assert deserialize_message(data, part) == message
        assert deserialize_message(data, part) != part()


@pytest.mark.unit
def test_wheel_speeds_fields_and_units() -> None:
    from wmr_msgs.msg import WheelSpeeds

    fields = WheelSpeeds.get_fields_and_field_types()
    assert fields == {'header': 'std_msgs/Header', 'left': 'double', 'right': 'double'}


@pytest.mark.unit
def test_controller_state_fields() -> None:
    from wmr_msgs.msg import ControllerState

    assert ControllerState.get_fields_and_field_types() == {
        'header': 'std_msgs/Header', 'law': 'string',
        'distance_error': 'double', 'heading_error': 'double',
        'left_command': 'double', 'right_command': 'double',
        'waypoint_index': 'uint32', 'waypoint_count': 'uint32', 'goal_reached': 'boolean',
        'plan_stamp': 'builtin_interfaces/Time', 'monitor_action': 'uint8',
        'monitor_reason': 'string', 'monitor_stops': 'uint32'}
    # the collision monitor's actions, as wmr_control.collision_monitor.Action
    from wmr_control.collision_monitor import Action

    assert (ControllerState.MONITOR_NONE, ControllerState.MONITOR_STOP,
            ControllerState.MONITOR_SLOWDOWN) == (Action.NONE, Action.STOP, Action.SLOWDOWN)


@pytest.mark.unit
def test_plan_path_contract_matches_nav2_codes() -> None:
    from wmr_msgs.srv import PlanPath

    codes = {name: getattr(PlanPath.Response, name) for name in (
        'NONE', 'UNKNOWN', 'INVALID_PLANNER', 'START_OUTSIDE_MAP', 'GOAL_OUTSIDE_MAP',
        'START_OCCUPIED', 'GOAL_OCCUPIED', 'TIMEOUT', 'NO_VALID_PATH', 'INVALID_MAP')}
    # nav2_msgs/action/ComputePathToPose (Jazzy) values, plus our two additions
    assert codes == {'NONE': 0, 'UNKNOWN': 200, 'INVALID_PLANNER': 201,
                     'START_OUTSIDE_MAP': 203, 'GOAL_OUTSIDE_MAP': 204, 'START_OCCUPIED': 205,
                     'GOAL_OCCUPIED': 206, 'TIMEOUT': 207, 'NO_VALID_PATH': 208,
                     'INVALID_MAP': 210}
    request = PlanPath.Request.get_fields_and_field_types()
    assert request == {'start': 'geometry_msgs/PoseStamped', 'goal': 'geometry_msgs/PoseStamped',
                       'use_start': 'boolean', 'planner_id': 'string', 'seed': 'uint32',
                       'send_waypoints': 'boolean', 'map': 'nav_msgs/OccupancyGrid'}
    response = PlanPath.Response.get_fields_and_field_types()
    for field, kind in {'path': 'nav_msgs/Path', 'length': 'double', 'raw_length': 'double',
                        'planning_time': 'builtin_interfaces/Duration', 'iterations': 'uint32',
                        'error_code': 'uint16', 'error_msg': 'string'}.items():
        assert response[field] == kind


@pytest.mark.unit
def test_navigate_to_pose_contract_follows_nav2() -> None:
    from wmr_msgs.action import NavigateToPose

    assert NavigateToPose.Goal.get_fields_and_field_types() == {
        'pose': 'geometry_msgs/PoseStamped', 'law': 'string', 'planner_id': 'string'}
    # nav2_msgs/action/NavigateToPose (Jazzy) feedback, number_of_recoveries -> number_of_replans
    assert NavigateToPose.Feedback.get_fields_and_field_types() == {
        'current_pose': 'geometry_msgs/PoseStamped',
        'navigation_time': 'builtin_interfaces/Duration',
        'estimated_time_remaining': 'builtin_interfaces/Duration',
        'number_of_replans': 'int16', 'distance_remaining': 'float'}
    assert NavigateToPose.Result.get_fields_and_field_types() == {
        'error_code': 'uint16', 'error_msg': 'string'}
    codes = {name: value for name, value in vars(NavigateToPose.Result).items()
             if name.isupper() and isinstance(value, int)}
    # nav2_msgs' NavigateToPose values (Kilted and later; Jazzy's defines only NONE) where Nav2
    # has the code, wmr's own from 9010
    nav2 = {'NONE': 0, 'UNKNOWN': 9000, 'TF_ERROR': 9002, 'TIMEOUT': 9003}
    assert {k: codes[k] for k in nav2} == nav2
    ours = {k: v for k, v in codes.items() if k not in nav2}
    assert set(ours) == {'INVALID_GOAL', 'INVALID_LAW', 'INVALID_PLANNER', 'NO_VALID_PATH',
                         'PLANNER_UNAVAILABLE', 'CONTROLLER_FAILED', 'PREEMPTED'}
    assert len(set(ours.values())) == len(ours) and all(9010 <= v < 9100 for v in ours.values())


@pytest.mark.unit
def test_navigate_to_pose_hashes_agree_with_rosbags() -> None:
    """rosidl's RIHS01 of the goal, result and feedback, recomputed by rosbags (REP 2011)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    share = Path(get_package_share_directory('wmr_msgs')) / 'action'
    installed = {h['type_name']: h['hash_string'] for h in
                 json.loads((share / 'NavigateToPose.json').read_text())['type_hashes']}
    sections = re.split(r'^---$', (share / 'NavigateToPose.action').read_text(), flags=re.M)
    assert len(sections) == 3
    for section, part in zip(sections, ('Goal', 'Result', 'Feedback')):
        type_name = f'wmr_msgs/action/NavigateToPose_{part}'
        store.register(get_types_from_msg(section, type_name))
        assert store.hash_rihs01(type_name) == installed[type_name], part


@pytest.mark.unit
def test_navigate_to_pose_goal_feedback_and_result_through_rclpy_action(ros_probe) -> None:
    """The generated action type works with rclpy.action: goal, feedback and result arrive."""
    from rclpy.action import ActionClient, ActionServer

    from wmr_msgs.action import NavigateToPose

    def execute(goal_handle):
        feedback = NavigateToPose.Feedback(distance_remaining=2.5, number_of_replans=1)
        feedback.current_pose.pose.position.x = goal_handle.request.pose.pose.position.x - 2.5
        goal_handle.publish_feedback(feedback)
        time.sleep(0.2)  # let the feedback reach the client before the result
        goal_handle.succeed()
        return NavigateToPose.Result(error_code=NavigateToPose.Result.NONE)

    server = ActionServer(ros_probe.node, NavigateToPose, 'navigate_to_pose', execute)
    client = ActionClient(ros_probe.node, NavigateToPose, 'navigate_to_pose')
    try:
        assert client.wait_for_server(timeout_sec=10.0)
        received = []
        goal = NavigateToPose.Goal(law='f3mpi', planner_id='astar')
        goal.pose.header.frame_id = 'map'
        goal.pose.pose.position.x = 20.0
        sent = client.send_goal_async(goal, feedback_callback=lambda m: received.append(m))
        ros_probe.wait_for(sent.done, 10.0, 'the goal response')
        handle = sent.result()
        assert handle.accepted
        result = handle.get_result_async()
        ros_probe.wait_for(result.done, 10.0, 'the result')
        assert result.result().result.error_code == NavigateToPose.Result.NONE
        ros_probe.wait_for(lambda: received, 5.0, 'the feedback')
        assert received[0].feedback.distance_remaining == 2.5
        assert received[0].feedback.current_pose.pose.position.x == 17.5
    finally:
        client.destroy()
        server.destroy()


@pytest.mark.unit
@pytest.mark.parametrize('package,kind,name', WMR_INTERFACES)
def test_type_description_installed(package: str, kind: str, name: str) -> None:
    share = Path(get_package_share_directory(package))
    description = json.loads((share / kind / f'{name}.json').read_text())
    assert description['type_description_msg']['type_description']['type_name'] == \
        f'{package}/{kind}/{name}'
    hashes = {h['type_name']: h['hash_string'] for h in description['type_hashes']}
    assert re.fullmatch(r'RIHS01_[0-9a-f]{64}', hashes[f'{package}/{kind}/{name}'])
    assert (share / kind / f'{name}.{kind}').is_file()
    assert (share / kind / f'{name}.idl').is_file()


def _readme_executables() -> list[tuple[str, str]]:
    """(package, executable) rows of the README's executables table."""
    rows = re.findall(r'^\|\s*`(wmr_\w+)`\s*\|\s*`(\w+)`\s*\|', README, flags=re.MULTILINE)
    assert rows, 'README has no executables table'
    return rows


def _setup_cfgs() -> dict[str, configparser.ConfigParser]:
    """package -> its setup.cfg, for every Python package (its setup.py only calls setup())."""
    configs = {}
    for setup in sorted((REPO_ROOT / 'src').glob('*/setup.py')):
        assert setup.read_text().split('\n', 1)[1] == 'from setuptools import setup\n\nsetup()\n', \
            f'{setup}: the configuration belongs in setup.cfg'
        config = configparser.ConfigParser(interpolation=None)
        assert config.read(setup.parent / 'setup.cfg'), f'{setup.parent}/setup.cfg missing'
        configs[setup.parent.name] = config
    assert len(configs) == 4, configs
    return configs


@pytest.mark.unit
def test_readme_names_every_console_script() -> None:
    declared = set()
    for package, config in _setup_cfgs().items():
        scripts = config.get('options.entry_points', 'console_scripts', fallback='')
        for exe in re.findall(r'^(\w+) = [\w.]+:main$', scripts, flags=re.MULTILINE):
            declared.add((package, exe))
    assert declared == set(_readme_executables())


@pytest.mark.unit
@pytest.mark.parametrize('package,executable', _readme_executables())
def test_ros2_run_layout(package: str, executable: str) -> None:
    prefix = Path(get_package_prefix(package))
    path = prefix / 'lib' / package / executable
    assert path.is_file(), f'{path} missing: `ros2 run {package} {executable}` would fail'
    assert os.access(path, os.X_OK)
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).is_file()
    assert (prefix / 'share' / package / 'package.xml').is_file()


# Python import name -> the rosdep key a package.xml declares for it (each key checked against
# ros/rosdistro: docs/rosdep-keys.json, test_rosdep_keys.py). mcap and mcap_ros2 come with the
# pip key mcap-ros2-support (pip installs mcap, and mcap zstandard and lz4, as its dependencies).
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'numba': 'python3-numba',
               'matplotlib': 'python3-matplotlib', 'PIL': 'python3-pil',
               'mcap': 'mcap-ros2-support', 'mcap_ros2': 'mcap-ros2-support',
               'pytest': 'python3-pytest', 'scipy': 'python3-scipy',
               'networkx': 'python3-networkx', 'control': 'python-control-pip',
               'rosbags': 'python3-rosbags-pip', 'shapely': 'python3-shapely',
               'tqdm': 'python3-tqdm', 'tf2_ros': 'tf2_ros_py'}
# imported with no rosdep key at all: pip-installed (requirements*.txt), named in a package.xml
# comment and in the README's install notes
PIP_ONLY = {'skfuzzy': 'scikit-fuzzy', 'cma': 'cma', 'distributed': 'distributed'}


def _imported_top_level_names(*directories: Path) -> set[str]:
    """Top-level modules imported by the .py files under ``directories`` (subpackages too),
    without the standard library and the directories' own modules."""
    import ast
    import sys

    names: set[str] = set()
    local: set[str] = {directory.name for directory in directories}
    for directory in directories:
        local.update(path.name for path in directory.rglob('*') if path.is_dir())  # test/support
        for source in directory.rglob('*.py'):
            local.add(source.stem)
            for node in ast.walk(ast.parse(source.read_text())):
                if isinstance(node, ast.Import):
                    names.update(alias.name.split('.')[0] for alias in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split('.')[0])
    return {name for name in names if name not in sys.stdlib_module_names
            and name != '__future__' and name not in local}


def _declared(xml: str, tags: str = r'(?:exec_|test_|build_)?depend') -> set[str]:
    return set(re.findall(rf'<{tags}>([^<]+)</{tags}>', xml))


@pytest.mark.unit
@pytest.mark.parametrize('package', ['wmr_common', 'wmr_sim', 'wmr_control', 'wmr_planner'])
def test_package_xml_declares_every_import(package: str) -> None:
    """rosdep installs what package.xml names: each imported package must be declared.

    Every module of the package counts, subpackages (wmr_sim.bag) included.
    """
    xml = (REPO_ROOT / 'src' / package / 'package.xml').read_text()
    declared = _declared(xml, r'(?:exec_)?depend')
    needed = {ROSDEP_KEYS.get(name, name)
              for name in _imported_top_level_names(REPO_ROOT / 'src' / package / package)
              if name not in PIP_ONLY}
    assert needed - declared == set(), f'{package}/package.xml lacks {sorted(needed - declared)}'


@pytest.mark.unit
def test_test_bench_and_script_imports_are_declared_or_documented_pip_only() -> None:
    """What the tests, benchmarks and scripts import is some package's dependency.

    A module with no rosdep key is in PIP_ONLY, named in a package.xml comment and in the
    README's install notes.
    """
    packages = list((REPO_ROOT / 'src').glob('*/package.xml'))
    xmls = '\n'.join(p.read_text() for p in packages)
    declared = _declared(xmls) | {p.parent.name for p in packages}
    imported = _imported_top_level_names(*(REPO_ROOT / d for d in ('test', 'bench', 'scripts')))
    needed = {ROSDEP_KEYS.get(name, name) for name in imported if name not in PIP_ONLY}
    assert needed - declared == set(), f'no package.xml declares {sorted(needed - declared)}'
    anywhere = imported | _imported_top_level_names(REPO_ROOT / 'src')
    for module, distribution in PIP_ONLY.items():
        assert module in anywhere, f'{module} is no longer imported: drop it from PIP_ONLY'
        assert distribution in xmls and distribution in README, distribution


@pytest.mark.unit
def test_no_package_declares_a_key_known_not_to_exist() -> None:
    # the keys issue 14 found missing from ros/rosdistro; their replacements are in ROSDEP_KEYS
    xmls = '\n'.join(p.read_text() for p in (REPO_ROOT / 'src').glob('*/package.xml'))
    assert not {'python3-zstandard', 'python3-control', 'mcap'} & _declared(xmls)


@pytest.mark.unit
def test_license_file_is_the_apache_license_every_package_declares() -> None:
    text = (REPO_ROOT / 'LICENSE').read_text()
    assert text.split()[:5] == ['Apache', 'License', 'Version', '2.0,', 'January']
    assert 'TERMS AND CONDITIONS FOR USE, REPRODUCTION, AND DISTRIBUTION' in text
    assert 'END OF TERMS AND CONDITIONS' in text
    for xml in (REPO_ROOT / 'src').glob('*/package.xml'):
        assert re.findall(r'<license>([^<]+)</license>', xml.read_text()) == ['Apache-2.0'], xml
    for package, config in _setup_cfgs().items():
        assert config['metadata']['license'] == 'Apache-2.0', package


def _git_identities() -> set[tuple[str, str]]:
    log = subprocess.run(['git', 'log', '--format=%an%x09%ae'], cwd=REPO_ROOT,
                         capture_output=True, text=True)
    if log.returncode != 0:
        pytest.skip('not a git checkout')
    return {tuple(line.split('\t')) for line in log.stdout.splitlines() if '\t' in line}


@pytest.mark.slow
def test_package_metadata_names_a_real_maintainer_and_one_version() -> None:
    identities = _git_identities()
    configs = _setup_cfgs()
    versions = set()
    for xml_path in sorted((REPO_ROOT / 'src').glob('*/package.xml')):
        xml = xml_path.read_text()
        (maintainer,) = re.findall(r'<maintainer email="([^"]+)">([^<]+)</maintainer>', xml)
        email, name = maintainer
        assert (name, email) in identities, f'{xml_path}: {name} <{email}> is not in git log'
        (version,) = re.findall(r'<version>([^<]+)</version>', xml)
        config = configs.get(xml_path.parent.name)
        if config is not None:
            metadata = config['metadata']
            assert (metadata['version'], metadata['maintainer'], metadata['maintainer_email']) \
                == (version, name, email), xml_path.parent / 'setup.cfg'
        if xml_path.parent.name.startswith('wmr_'):
            versions.add(version)
    # one version for the workspace's own packages, past the 0.1.0 they were first written as
    assert len(versions) == 1 and versions != {'0.1.0'}, versions


@pytest.mark.unit
def test_readme_shows_the_two_commands_and_ci_runs_one() -> None:
    assert re.search(r'^make run$', README, flags=re.MULTILINE)
    assert re.search(r'^make test$', README, flags=re.MULTILINE)
    ci = (REPO_ROOT / '.ci' / 'run').read_text()
    commands = [line.strip() for line in ci.splitlines()
                if line.strip() and not line.lstrip().startswith('#')]
    assert 'make test' in commands


@pytest.mark.slow
def test_build_outputs_are_ignored() -> None:
    ignored = subprocess.run(
        ['git', 'check-ignore', '.venv/', 'build/', 'install/', 'log/', 'runs/'],
        cwd=REPO_ROOT, capture_output=True, text=True)
    if ignored.returncode == 128:
        pytest.skip('not a git checkout')
    assert ignored.stdout.split() == ['.venv/', 'build/', 'install/', 'log/', 'runs/']


@pytest.mark.graph
def test_plan_path_between_two_processes(graph, ros_probe) -> None:
    """A PlanPath request crosses from this process to the planner process and back.

    The planner plans on its default map (the thesis scenario, 5 obstacles, seed 1): the
    driven plan is no longer than the grid path and no shorter than the straight line.
    """
    from geometry_msgs.msg import PoseStamped

    from wmr_msgs.srv import PlanPath

    graph.start('wmr_planner', 'planner')
    client = ros_probe.node.create_client(PlanPath, 'plan_path')
    request = PlanPath.Request()
    request.use_start = True
    request.start = PoseStamped()
    request.start.pose.position.x, request.start.pose.position.y = 1.0, 1.0
    request.goal.pose.position.x, request.goal.pose.position.y = 20.0, 20.0
    response = ros_probe.call(client, request)
    assert response.error_code == PlanPath.Response.NONE, response.error_msg
    first, last = response.path.poses[0].pose.position, response.path.poses[-1].pose.position
    assert (first.x, first.y, last.x, last.y) == (1.0, 1.0, 20.0, 20.0)
    length = sum(math.dist((a.pose.position.x, a.pose.position.y),
                           (b.pose.position.x, b.pose.position.y))
                 for a, b in zip(response.path.poses, response.path.poses[1:]))
    assert response.length == pytest.approx(length, rel=1e-9)
    assert 19 * math.sqrt(2) - 1e-9 <= response.length <= response.raw_length + 1e-9
