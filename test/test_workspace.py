"""The workspace foundation: interfaces, package layout, README truth, CI entry point."""

from __future__ import annotations

import importlib
import json
import math
import os
import re
import subprocess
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
    ('wmr_msgs', 'srv', 'PlanPath'),
]


def _interface_files() -> list[tuple[str, str, str]]:
    """Every .msg/.srv under src/wmr_msgs, so a new type cannot skip these tests."""
    root = REPO_ROOT / 'src' / 'wmr_msgs'
    return sorted(('wmr_msgs', path.parent.name, path.stem)
                  for kind in ('msg', 'srv') for path in (root / kind).glob(f'*.{kind}'))


@pytest.mark.unit
def test_interface_list_is_complete() -> None:
    assert sorted(WMR_INTERFACES) == _interface_files()


def _import(package: str, kind: str, name: str):
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _filled(message):
    """Set every field of a message to a non-default value, recursively."""
    for field, kind in message.get_fields_and_field_types().items():
        value = getattr(message, field)
        if kind == 'string':
            setattr(message, field, f'{field}-value')
        elif kind == 'boolean':
            setattr(message, field, True)
        elif kind.startswith(('float', 'double')):
            setattr(message, field, 1.25)
        elif kind.startswith(('int', 'uint')):
            setattr(message, field, 7)
        elif kind.startswith('sequence<'):
            continue
        elif hasattr(value, 'get_fields_and_field_types'):
            _filled(value)
    return message


@pytest.mark.unit
@pytest.mark.parametrize('package,kind,name', WMR_INTERFACES)
def test_interface_round_trips_through_cdr(package: str, kind: str, name: str) -> None:
    cls = _import(package, kind, name)
    parts = [cls] if kind == 'msg' else [cls.Request, cls.Response]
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
        'waypoint_index': 'uint32', 'waypoint_count': 'uint32', 'goal_reached': 'boolean'}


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


@pytest.mark.unit
def test_readme_names_every_console_script() -> None:
    declared = set()
    for setup in (REPO_ROOT / 'src').glob('*/setup.py'):
        for exe in re.findall(r"'(\w+) = [\w.]+:main'", setup.read_text()):
            declared.add((setup.parent.name, exe))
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


# Python import name -> the rosdep key a package.xml declares for it.
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'numba': 'python3-numba',
               'matplotlib': 'python3-matplotlib', 'zstandard': 'python3-zstandard',
               'PIL': 'python3-pil'}


def _imported_top_level_names(package: str) -> set[str]:
    import ast
    import sys

    names: set[str] = set()
    for source in (REPO_ROOT / 'src' / package / package).glob('*.py'):
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return {name for name in names
            if name not in sys.stdlib_module_names and name not in ('__future__', package)}


@pytest.mark.unit
@pytest.mark.parametrize('package', ['wmr_common', 'wmr_sim', 'wmr_control', 'wmr_planner'])
def test_package_xml_declares_every_import(package: str) -> None:
    """rosdep installs what package.xml names: each imported package must be declared."""
    xml = (REPO_ROOT / 'src' / package / 'package.xml').read_text()
    declared = set(re.findall(r'<(?:exec_)?depend>([^<]+)</(?:exec_)?depend>', xml))
    needed = {ROSDEP_KEYS.get(name, name) for name in _imported_top_level_names(package)}
    assert needed - declared == set(), f'{package}/package.xml lacks {sorted(needed - declared)}'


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
