"""wmr_sim.params, config/thesis_robot.yaml and the sim nodes' parameter declarations."""

from __future__ import annotations

import math
import subprocess
from dataclasses import fields
from pathlib import Path

import pytest
import rclpy
import yaml
from ament_index_python.packages import get_package_share_directory
from conftest import REPO_ROOT
from rclpy.parameter import Parameter

from wmr_sim.graph import executable_path, graph_environment
from wmr_sim.motor_node import MotorNode
from wmr_sim.params import CLOCK_PERIOD, PHYSICS_STEP, THESIS_ROBOT, RobotParams
from wmr_sim.robot_node import RobotNode

SOURCE_YAML = REPO_ROOT / 'src' / 'wmr_sim' / 'config' / 'thesis_robot.yaml'
INSTALLED_YAML = Path(get_package_share_directory('wmr_sim')) / 'config' / 'thesis_robot.yaml'
TIMING = {'physics_step': PHYSICS_STEP, 'clock_period': CLOCK_PERIOD}


def yaml_parameters(path: Path) -> dict:
    return yaml.safe_load(path.read_text())['/**']['ros__parameters']


@pytest.mark.unit
@pytest.mark.parametrize('path', [SOURCE_YAML, INSTALLED_YAML], ids=['source', 'installed'])
def test_yaml_equals_the_dataclass(path: Path) -> None:
    expected = {**THESIS_ROBOT.to_dict(), **TIMING}
    assert yaml_parameters(path) == expected


@pytest.mark.unit
def test_thesis_values() -> None:
    assert THESIS_ROBOT.motor_gain == 0.05 and THESIS_ROBOT.motor_time_constant == 0.00125
    assert THESIS_ROBOT.max_wheel_speed == 6.0  # fig. 3.14
    assert (THESIS_ROBOT.armature_resistance, THESIS_ROBOT.armature_inductance,
            THESIS_ROBOT.rotor_inertia, THESIS_ROBOT.viscous_friction,
            THESIS_ROBOT.torque_constant, THESIS_ROBOT.back_emf_constant) == (
        11.2, 0.1215, 0.02215, 0.002953, 1.28, 1.28)  # thesis line 459
    second = RobotParams(motor_model='second_order')
    assert second.dc_gain == pytest.approx(1.28 / (11.2 * 0.002953 + 1.28 * 1.28))
    assert THESIS_ROBOT.dc_gain == 0.05


@pytest.mark.unit
@pytest.mark.parametrize('changes,match', [
    ({'wheel_radius': -0.1}, 'wheel_radius must be > 0'),
    ({'wheel_separation': float('nan')}, 'wheel_separation'),
    ({'motor_time_constant': math.inf}, 'motor_time_constant must be finite'),
    ({'motor_model': 'third_order'}, 'motor_model must be one of'),
    ({'max_wheel_speed': '6'}, 'max_wheel_speed must be a number'),
])
def test_bad_values_are_rejected_with_the_field_name(changes: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RobotParams(**changes)


@pytest.mark.unit
def test_from_mapping_takes_known_keys_and_converts_integers() -> None:
    params = RobotParams.from_mapping({'wheel_radius': 1, 'real_time_factor': 3.0})
    assert params.wheel_radius == 1.0 and isinstance(params.wheel_radius, float)
    assert params.wheel_separation == THESIS_ROBOT.wheel_separation


@pytest.fixture
def context(ros_domain: int):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _values(node) -> dict:
    names = node.list_parameters([], 0).names
    return {name: node.get_parameter(name).value for name in names
            if name not in ('use_sim_time', 'start_type_description_service')}


@pytest.mark.unit
@pytest.mark.parametrize('node_class,kwargs', [
    (MotorNode, {'parameter_overrides': [Parameter('side', value='left')]}),
    (RobotNode, {}),
])
def test_node_defaults_equal_the_dataclass(context, node_class, kwargs: dict) -> None:
    node = node_class(context=context, **kwargs)
    try:
        values = _values(node)
        robot_fields = {item.name for item in fields(RobotParams)}
        shared = set(values) & robot_fields
        assert {'wheel_radius', 'max_wheel_speed'} <= shared
        for name in shared:
            assert values[name] == getattr(THESIS_ROBOT, name), name
        for name in set(values) & set(TIMING):
            assert values[name] == TIMING[name], name
        for name in values:  # declared once, with a description (units) and a range
            descriptor = node.describe_parameter(name)
            assert descriptor.description, name
            if isinstance(values[name], float):
                assert descriptor.floating_point_range, name
    finally:
        node.destroy_node()


@pytest.mark.unit
def test_robot_declares_the_parameters_other_tools_rely_on(context) -> None:
    node = RobotNode(context=context)
    try:
        assert {'wheel_separation', 'wheel_radius', 'max_wheel_speed', 'real_time_factor', 'x',
                'y', 'theta', 'publish_rate'} <= set(_values(node))
        assert node.get_parameter('publish_rate').value == 50.0
        assert node.get_parameter('real_time_factor').value == 1.0
    finally:
        node.destroy_node()


@pytest.mark.unit
def test_params_file_is_loaded(context) -> None:
    node = MotorNode(context=context, cli_args=[
        '--ros-args', '--params-file', str(INSTALLED_YAML), '-r', '__node:=motor_right'])
    try:
        assert node.side == 'right'
        assert node.params == THESIS_ROBOT
        assert node.get_parameter('max_voltage').value == math.inf
    finally:
        node.destroy_node()


@pytest.mark.unit
@pytest.mark.parametrize('name,value,reason', [
    ('cmd_timeout', float('nan'), 'cmd_timeout'),
    ('cmd_timeout', -1.0, 'cmd_timeout'),
    ('max_wheel_speed', 0.0, 'max_wheel_speed'),
    ('wheel_radius', 0.2, 'read-only'),
    ('side', 'right', 'read-only'),
])
def test_motor_rejects_bad_parameter_changes_with_a_reason(context, name, value, reason) -> None:
    node = MotorNode(context=context, parameter_overrides=[Parameter('side', value='left')])
    try:
        before = node.get_parameter(name).value
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful
        assert reason in result.reason
        assert node.get_parameter(name).value == before
    finally:
        node.destroy_node()


@pytest.mark.unit
def test_motor_accepts_good_parameter_changes(context) -> None:
    node = MotorNode(context=context, parameter_overrides=[Parameter('side', value='left')])
    try:
        results = node.set_parameters([Parameter('cmd_timeout', value=2.0),
                                       Parameter('max_wheel_speed', value=3.0)])
        assert all(result.successful for result in results)
        assert node.ticker.schedule.cmd_timeout_ns == 2_000_000_000
        assert node.params.max_wheel_speed == 3.0
    finally:
        node.destroy_node()


@pytest.mark.unit
@pytest.mark.parametrize('name,value', [('real_time_factor', -1.0), ('publish_rate', 0.0),
                                        ('real_time_factor', float('nan')), ('x', 1.0)])
def test_robot_rejects_bad_parameter_changes(context, name, value) -> None:
    node = RobotNode(context=context)
    try:
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and result.reason
    finally:
        node.destroy_node()


@pytest.mark.graph
@pytest.mark.parametrize('executable,arguments,message', [
    ('motor', ['-r', '__node:=motor_up'], "set parameter side to 'left' or 'right'"),
    ('motor', ['-p', 'side:=middle'], "side must be 'left' or 'right'"),
    ('robot', ['-p', 'wheel_radius:=-1.0'], 'wheel_radius'),
    ('robot', ['-p', 'clock_period:=0.0'], 'clock_period'),
])
def test_bad_start_up_parameters_exit_with_a_clear_message(ros_domain, executable, arguments,
                                                           message) -> None:
    command = [str(executable_path('wmr_sim', executable)), '--ros-args', *arguments]
    result = subprocess.run(command, env=graph_environment(ros_domain), capture_output=True,
                            text=True, timeout=120)
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert 'cannot start' in output and message in output
    assert 'Traceback' not in output
