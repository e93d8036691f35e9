"""wmr_sim.graph: the command lines NodeGraph builds, namespaces and the clock remap (no process).

Expected arguments are written out as `ros2 run pkg exe --ros-args ...` takes them (rcl's
argument syntax: ``-r __ns:=/r1``, ``-r from:=to``, ``-p name:=yaml``).
"""

from __future__ import annotations

import pytest

from wmr_sim import graph as graph_module
from wmr_sim.graph import NodeGraph, namespaced, ros_arguments, validate_namespace

pytestmark = pytest.mark.unit


def test_ros_arguments_with_a_namespace() -> None:
    assert ros_arguments('robot', {'paused': True, 'x': 1.5}, namespace='/r1',
                         remappings={'/clock': '/r1/clock'}) == [
        '--ros-args', '-r', '__node:=robot', '-r', '__ns:=/r1', '-r', '/clock:=/r1/clock',
        '-p', 'paused:=true', '-p', 'x:=1.5']
    assert ros_arguments() == []


@pytest.mark.parametrize('namespace,expected', [
    ('', ''), ('/', ''), ('/r1', '/r1'), ('/fleet/r_2', '/fleet/r_2')])
def test_valid_namespaces(namespace: str, expected: str) -> None:
    assert validate_namespace(namespace) == expected


@pytest.mark.parametrize('namespace,reason', [
    ('r1', 'must start with /'), ('/1robot', "'1robot' is not a name token"),
    ('/r1/', "'' is not a name token"), ('/r-1', "'r-1' is not a name token")])
def test_invalid_namespaces_are_refused_with_the_reason(namespace: str, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        validate_namespace(namespace)


def test_namespaced_names() -> None:
    assert namespaced('/r1', 'odom') == '/r1/odom'
    assert namespaced('', 'controller/state') == '/controller/state'
    assert namespaced('/r1', '/plan_path') == '/r1/plan_path'


def test_a_namespaced_graph_gives_every_node_its_namespace_and_own_clock(tmp_path,
                                                                         monkeypatch) -> None:
    started: list[list[str]] = []
    monkeypatch.setattr(graph_module, 'executable_path', lambda pkg, exe: f'/x/{pkg}/{exe}')
    monkeypatch.setattr(NodeGraph, 'start_command',
                        lambda self, command, label, cwd=None: started.append(command))
    robot = NodeGraph(tmp_path, domain_id=7, namespace='/r2')
    assert (robot.clock_topic, robot.topic('odom')) == ('/r2/clock', '/r2/odom')
    robot.start('wmr_sim', 'robot', name='robot', remappings={'cmd_vel': 'nav/cmd_vel'})
    assert started[-1] == ['/x/wmr_sim/robot', '--ros-args', '-r', '__node:=robot',
                           '-r', '__ns:=/r2', '-r', '/clock:=/r2/clock',
                           '-r', 'cmd_vel:=nav/cmd_vel']
    shared = NodeGraph(tmp_path, namespace='/r3', clock_topic='/clock')
    shared.start('wmr_sim', 'motor')
    assert started[-1] == ['/x/wmr_sim/motor', '--ros-args', '-r', '__ns:=/r3']
    root = NodeGraph(tmp_path)
    assert (root.clock_topic, root.topic('odom'), root.remappings()) == ('/clock', '/odom', {})
    root.start('wmr_sim', 'motor')
    assert started[-1] == ['/x/wmr_sim/motor']
    with pytest.raises(ValueError, match='must start with /'):
        NodeGraph(tmp_path, namespace='r1')
