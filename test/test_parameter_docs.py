"""The parameter tables of README.md and docs/architecture.md are the nodes' own.

Every table between ``<!-- parameter table: NAME -->`` markers must equal what
scripts/parameter_tables.py generates from the nodes' ParameterTables, and every node,
built in this process, must declare exactly its table's parameters with the table's defaults.
So the docs, the declarations and the specs cannot drift apart.
"""

from __future__ import annotations

import importlib.util
import math

import pytest
import rclpy
from conftest import REPO_ROOT
from rclpy.parameter import Parameter

from wmr_common.parameters import ParameterTable
from wmr_control.controller_node import ControllerNode
from wmr_control.parameters import CONTROLLER_PARAMETERS
from wmr_planner.config import PLANNER_PARAMETERS
from wmr_planner.planner_node import PlannerNode
from wmr_sim.motor_node import MotorNode
from wmr_sim.parameters import (
    MOTOR_PARAMETERS,
    RECORD_PARAMETERS,
    REPLAY_PARAMETERS,
    ROBOT_PARAMETERS,
    WORLD_PARAMETERS,
)
from wmr_sim.record_node import RecordNode
from wmr_sim.replay_node import ReplayNode
from wmr_sim.robot_node import RobotNode
from wmr_sim.world_node import WorldNode

from support.bags import write_odometry_bag

pytestmark = pytest.mark.unit

RCLPY_PARAMETERS = {'use_sim_time', 'start_type_description_service'}  # every rclpy node's


def _script():
    spec = importlib.util.spec_from_file_location(
        'parameter_tables', REPO_ROOT / 'scripts' / 'parameter_tables.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_docs_tables_are_generated_from_the_specs() -> None:
    script = _script()
    files = script.rendered_files()
    assert {path.name for path in files} == {'README.md', 'architecture.md'}
    for path, (current, generated) in files.items():
        assert current == generated, (f'{path}: run python scripts/parameter_tables.py')
    assert script.main(['--check']) == 0


def test_a_stale_or_missing_table_is_found(tmp_path) -> None:
    script = _script()
    readme = (REPO_ROOT / 'README.md').read_text()
    stale = readme.replace('| `cmd_timeout` | motor | 0.5 |', '| `cmd_timeout` | motor | 0.7 |')
    assert stale != readme and script.render('sim', stale) == readme
    with pytest.raises(LookupError, match='no "<!-- parameter table: sim -->'):
        script.render('sim', 'no table here')


def test_architecture_doc_lists_every_parameter_with_its_default() -> None:
    """The planner's section has a row per parameter with its default (written here
    independently of the table generator), range or choices and read-only flag; that the
    rows are exactly the generated table is test_parameter_docs'."""
    text = (REPO_ROOT / 'docs' / 'architecture.md').read_text()
    section = text[text.index('### wmr_planner: planner'):]
    section = section[section.index('<!-- parameter table: planner -->'):]
    section = section[:section.index('<!-- end of parameter table -->')]
    for parameter in PLANNER_PARAMETERS:
        default = parameter.default
        shown = (f'`{default}`' if isinstance(default, str) and default else '`""`'
                 if isinstance(default, str) else str(default).lower()
                 if isinstance(default, bool) else str(default))
        assert f'| `{parameter.name}` | ' in section, parameter.name
        row = section[section.index(f'| `{parameter.name}` | '):].split('\n', 1)[0]
        assert f'| {shown} |' in row, (parameter.name, shown, row)
        allowed = row.split(' | ')[4]  # parameter | type | default | unit | range | ...
        if parameter.choices:
            assert allowed == ', '.join(parameter.choices), (parameter.name, row)
        elif parameter.low is None:
            assert allowed == '', (parameter.name, row)
        else:
            low, high = (float(bound) for bound in allowed.strip('[]').split(', '))
            assert (low, high) == (parameter.low, parameter.high), (parameter.name, row)
        assert row.count('| yes |') == parameter.read_only, (parameter.name, row)
    assert section.count('\n| `') == len(PLANNER_PARAMETERS.specs)


@pytest.fixture
def context(ros_domain: int):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _equal(value, default) -> bool:
    if isinstance(default, float) and math.isinf(default):
        return value == default
    if isinstance(default, tuple):
        return tuple(value or ()) == default
    return value == default and type(value) is type(default)


@pytest.mark.parametrize('node_class,table,overrides', [
    (MotorNode, MOTOR_PARAMETERS, {'side': 'left'}),
    (RobotNode, ROBOT_PARAMETERS, {}),
    (ControllerNode, CONTROLLER_PARAMETERS, {}),
    (RecordNode, RECORD_PARAMETERS, {'output': 'BAG'}),
    (ReplayNode, REPLAY_PARAMETERS, {'bag': 'BAG'}),
    (WorldNode, WORLD_PARAMETERS, {}),
    (PlannerNode, PLANNER_PARAMETERS, {'obstacles': 3, 'aco.heuristic': 'euclidean'}),
], ids=['motor', 'robot', 'controller', 'record', 'replay', 'world', 'planner'])
def test_each_node_declares_exactly_its_table(context, tmp_path, node_class,
                                              table: ParameterTable, overrides) -> None:
    if node_class is ReplayNode:
        write_odometry_bag(tmp_path / 'bag')
    values = {name: str(tmp_path / 'bag') if value == 'BAG' else value
              for name, value in overrides.items()}
    node = node_class(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in values.items()])
    try:
        declared = set(node.list_parameters([], 0).names) - RCLPY_PARAMETERS
        assert declared == set(table.names)
        for spec in table:
            parameter = node.get_parameter_or(spec.name)
            expected = values.get(spec.name, spec.default)
            assert _equal(parameter.value, expected), spec.name
            descriptor = node.describe_parameter(spec.name)
            assert descriptor.read_only == spec.read_only, spec.name
            assert descriptor.description.startswith(spec.description), spec.name
            bounds = list(descriptor.floating_point_range) + list(descriptor.integer_range)
            assert [(b.from_value, b.to_value) for b in bounds] == (
                [] if spec.low is None else [(spec.low, spec.high)]), spec.name
    finally:
        if node_class is ReplayNode:
            node.stop()
        node.destroy_node()
