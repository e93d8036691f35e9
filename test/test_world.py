"""The world node's parameters and start-up, in-process (no other process).

The scan, contact and scenario behaviour as messages is in test_world_graph.py; the cores in
test_lidar.py, test_contact.py and test_scenario.py.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
import rclpy
from rclpy.parameter import Parameter

from wmr_common.errors import StartupError
from wmr_sim.lidar import LidarParams
from wmr_sim.parameters import WORLD_PARAMETERS, lidar_params
from wmr_sim.world_node import WorldNode

pytestmark = pytest.mark.unit


def test_the_lidar_parameters_default_to_the_cores_defaults() -> None:
    values = WORLD_PARAMETERS.defaults()
    assert lidar_params(values) == LidarParams()
    for field in dataclasses.fields(LidarParams):
        assert values[f'lidar.{field.name}'] == getattr(LidarParams(), field.name)
    assert WORLD_PARAMETERS.check(values) is None


def test_a_lidar_that_covers_more_than_a_turn_is_refused() -> None:
    values = {**WORLD_PARAMETERS.defaults(), 'lidar.beams': 361}
    assert '2 pi' in WORLD_PARAMETERS.check(values)
    values = {**WORLD_PARAMETERS.defaults(), 'lidar.range_min': 20.0}
    assert 'range_min < range_max' in WORLD_PARAMETERS.check(values)


def test_a_scan_frame_that_is_no_frame_id_is_refused() -> None:
    assert WORLD_PARAMETERS.check({**WORLD_PARAMETERS.defaults(),
                                   'scan_frame': 'r1/base_link'}) is None
    assert 'scan_frame must be a frame id' in WORLD_PARAMETERS.check(
        {**WORLD_PARAMETERS.defaults(), 'scan_frame': 'base link'})


@pytest.fixture
def context(ros_domain: int):
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    yield context
    rclpy.try_shutdown(context=context)


def test_the_thesis_map_is_the_planners(context) -> None:
    from wmr_planner.maps import thesis_scenario

    node = WorldNode(context=context, parameter_overrides=[Parameter('obstacles', value=7),
                                                           Parameter('scenario_seed', value=4)])
    try:
        expected = thesis_scenario(7, 4).occupancy
        assert (node.lidar.blocked == (expected.data >= 65)).all()
        assert node.lidar.origin == expected.origin == (0.5, 0.5)
        assert len(node.scenario) == 0
        assert node.scan_period_ns == 100_000_000
    finally:
        node.destroy_node()


def test_a_missing_map_or_scenario_is_a_startup_error(context, tmp_path) -> None:
    with pytest.raises(StartupError, match='map_yaml'):
        WorldNode(context=context, parameter_overrides=[
            Parameter('map_yaml', value=str(tmp_path / 'none.yaml'))])
    with pytest.raises(StartupError, match=r'none\.yaml'):
        WorldNode(context=context, parameter_overrides=[
            Parameter('scenario', value=str(tmp_path / 'none.yaml'))])
    with pytest.raises(StartupError, match='lidar.noise_std'):
        WorldNode(context=context, parameter_overrides=[
            Parameter('lidar.noise_std', value=-1.0)])
    assert math.isfinite(WORLD_PARAMETERS['lidar.angle_min'].default)
