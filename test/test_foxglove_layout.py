"""docs/foxglove-layout.json is a well-formed Foxglove layout of the mission's topics.

Structure (every arranged panel configured and the other way round) and message paths against
the installed message definitions (each plotted field exists in its topic's type); the mission
test (test_mission.py) checks that a recorded bag has every topic and frame the layout names.
"""

from __future__ import annotations

import pytest
from conftest import REPO_ROOT

from support.foxglove import layout_frames, layout_paths, layout_problems, load_layout, path_problem

pytestmark = pytest.mark.unit

LAYOUT = REPO_ROOT / 'docs' / 'foxglove-layout.json'
# the types of the mission's topics (README, docs/architecture.md "Node graph")
MISSION_TYPES = {
    '/map': 'nav_msgs/msg/OccupancyGrid', '/planner/pheromone': 'nav_msgs/msg/OccupancyGrid',
    '/plan': 'nav_msgs/msg/Path', '/waypoints': 'nav_msgs/msg/Path',
    '/navigator/markers': 'visualization_msgs/msg/MarkerArray',
    '/odom': 'nav_msgs/msg/Odometry', '/wheel_cmd': 'wmr_msgs/msg/WheelSpeeds',
    '/wheel_speeds': 'wmr_msgs/msg/WheelSpeeds',
    '/controller/state': 'wmr_msgs/msg/ControllerState',
}


def test_the_layout_is_well_formed() -> None:
    layout = load_layout(LAYOUT)
    assert layout_problems(layout) == []
    kinds = {panel.split('!')[0] for panel in layout['configById']}
    assert {'3D', 'Plot', 'RawMessages'} <= kinds


def test_it_shows_map_path_markers_and_the_robot_through_tf() -> None:
    layout = load_layout(LAYOUT)
    paths = layout_paths(layout)
    assert {'/map', '/plan', '/navigator/markers'} <= set(paths)
    assert {'map', 'base_link'} <= layout_frames(layout)


def test_every_message_path_exists_in_its_topics_type() -> None:
    for topic, fields in layout_paths(load_layout(LAYOUT)).items():
        assert topic in MISSION_TYPES, f'{topic} is not a mission topic'
        for field in fields:
            assert path_problem(MISSION_TYPES[topic], field) is None, (topic, field)


def test_a_wrong_path_or_panel_is_found() -> None:
    assert 'has no field' in path_problem('wmr_msgs/msg/WheelSpeeds', 'middle')
    assert 'has no field' in path_problem('nav_msgs/msg/Odometry', 'twist.twist.linear.w')
    assert path_problem('nav_msgs/msg/Odometry', 'twist.twist.linear.x') is None
    layout = load_layout(LAYOUT)
    layout['layout'] = {'first': layout['layout'], 'second': 'Plot!ghost', 'direction': 'row'}
    assert layout_problems(layout) == ["panel 'Plot!ghost' is arranged but not configured"]
