"""The mission end to end (scripts/mission.py): outcomes, bad requests, seeded runs.

Each case runs the real mission runner as a subprocess, which starts the whole graph
(motors, robot, controller, planner, recorder) as separate processes. Expected outcomes
come from independent truth: reachability is decided by networkx on the planner's own
inflated grid, obstacle cells by the scenario generator.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import yaml
from conftest import REPO_ROOT

from wmr_control.laws import LAW_NAMES
from wmr_planner.config import DEFAULT_ROBOT_RADIUS
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import thesis_scenario
from wmr_sim.bag import BagReader

from support.foxglove import layout_frames, layout_paths, load_layout, path_problem
from support.missions import assert_reached
from support.references import networkx_grid

pytestmark = pytest.mark.graph

MISSION = REPO_ROOT / 'scripts' / 'mission.py'


def run_mission(domain: int, out: Path, *args: str, timeout: float = 240.0):
    """Run the mission; return (exit code, stdout, summary dict or None)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    result = subprocess.run([sys.executable, str(MISSION), '--out', str(out), *args],
                            env=env, capture_output=True, text=True, timeout=timeout)
    summary_path = out / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
    return result.returncode, result.stdout + result.stderr, summary


def reachable(grid: PlanningGrid, start: tuple[float, float], goal: tuple[float, float]) -> bool:
    """Independent check: networkx connectivity over free cells, 8-connected, no corner cutting."""
    graph = networkx_grid(np.asarray(grid.blocked))
    a, b = grid.world_to_cell(*start), grid.world_to_cell(*goal)
    return a in graph and b in graph and nx.has_path(graph, a, b)


def test_default_mission_reaches_the_goal(ros_domain: int, tmp_path: Path) -> None:
    code, output, summary = run_mission(ros_domain, tmp_path / 'run')
    assert_reached(code, output, summary)
    assert summary['law'] == 'f3mpi' and summary['planner'] == 'aco'
    assert (summary['obstacles'], summary['seed'], summary['goal']) == (5, 1, [20.0, 20.0])
    # the plan is at least as long as the straight line, and the raw ACO grid path is at
    # least the 8-connected optimum A* found on the same map
    assert summary['plan_length'] >= math.dist((1, 1), (20, 20)) - 1e-9
    assert summary['raw_length'] >= summary['optimal_length'] - 1e-9
    plots = sorted(Path(summary['plots']).glob('*.png'))
    assert len(plots) >= 4 and all(p.stat().st_size > 10_000 for p in plots)
    assert (Path(summary['bag']) / 'metadata.yaml').is_file()
    for key in ('reached', 'reach_time', 'plan_length', 'optimal_length', 'planning_time',
                'min_clearance', 'bag', 'plots'):
        assert key in summary
    for text in ('REACHED', 'plan length', '8-connected optimum', 'planning time',
                 'reach time', 'min clearance', 'wall time', 'bag', 'plots'):
        assert text in output
    assert_the_foxglove_layout_opens_the_bag(Path(summary['bag']))


def assert_the_foxglove_layout_opens_the_bag(bag: Path) -> None:
    """docs/foxglove-layout.json names only topics the bag has (with messages), fields their
    recorded types have, and frames its tf carries."""
    reader = BagReader(bag)
    layout = load_layout(REPO_ROOT / 'docs' / 'foxglove-layout.json')
    for topic, fields in layout_paths(layout).items():
        assert topic in reader.topics and reader.topics[topic].message_count > 0, topic
        for field in fields:
            assert path_problem(reader.topics[topic].type, field) is None, (topic, field)
    frames = set()
    for message in reader.messages(['/tf', '/tf_static']):
        for transform in reader.decode(message).transforms:
            frames |= {transform.header.frame_id, transform.child_frame_id}
    assert layout_frames(layout) <= frames == {'map', 'odom', 'base_link'}


def _occupied_cell_centre(obstacles: int, seed: int) -> tuple[float, float]:
    scenario = thesis_scenario(obstacles, seed)
    lethal = np.asarray(PlanningGrid(scenario.occupancy).lethal)
    iy, ix = np.argwhere(lethal)[0]
    return scenario.occupancy.cell_to_world((int(ix), int(iy)))


def _map_yaml(directory: Path, name: str, walled_goal: bool) -> Path:
    """A 20 x 20 map (1 m cells, thesis coordinates), free, or with the goal corner walled off."""
    size = 20
    image = np.full((size, size), 254, dtype=np.uint8)  # image row 0 is the top (y = 20)
    if walled_goal:
        for k in range(14, size):
            image[size - 1 - 14, k] = 0  # grid row 14 (y = 15): wall from x = 15 to 20
            image[size - 1 - k, 14] = 0  # grid column 14 (x = 15): wall from y = 15 to 20
    (directory / f'{name}.pgm').write_bytes(b'P5\n%d %d\n255\n' % (size, size) + image.tobytes())
    yaml_path = directory / f'{name}.yaml'
    yaml_path.write_text(f'image: {name}.pgm\nresolution: 1.0\norigin: [0.5, 0.5, 0.0]\n'
                         'negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\nmode: trinary\n')
    return yaml_path


def test_mission_on_a_map_without_obstacles(ros_domain: int, tmp_path: Path) -> None:
    """Nothing to collide with: min clearance is null, and the goal is reached all the same."""
    map_yaml = _map_yaml(tmp_path, 'free', walled_goal=False)
    code, output, summary = run_mission(ros_domain, tmp_path / 'run', '--map', str(map_yaml),
                                        '--no-plots')
    assert code == 0, output[-4000:]
    assert summary['reached'] and summary['error'] is None and summary['min_clearance'] is None
    # an empty map: plan, grid path and optimum are all the straight diagonal
    assert summary['plan_length'] == pytest.approx(19 * math.sqrt(2), abs=1e-6)
    assert summary['optimal_length'] == pytest.approx(19 * math.sqrt(2), abs=1e-6)


@pytest.mark.parametrize('case', ['goal_in_obstacle', 'goal_outside_map', 'goal_unreachable',
                                  'goal_nan'])
def test_bad_requests_are_reported(case: str, ros_domain: int, tmp_path: Path) -> None:
    if case == 'goal_in_obstacle':
        x, y = _occupied_cell_centre(5, 1)
        args, status, expected = ['--goal', str(x), str(y)], 4, 'GOAL_OCCUPIED (206)'
    elif case == 'goal_outside_map':
        args, status, expected = ['--goal', '50', '50'], 4, 'GOAL_OUTSIDE_MAP (204)'
    elif case == 'goal_unreachable':
        map_yaml = _map_yaml(tmp_path, 'walled', walled_goal=True)
        args, status, expected = ['--map', str(map_yaml)], 4, 'NO_VALID_PATH (208)'
    else:
        args, status, expected = ['--goal', 'nan', '5'], 4, 'INVALID_GOAL (9010)'
    code, output, summary = run_mission(ros_domain, tmp_path / 'run', *args, '--no-plots')
    assert code == status, output[-4000:]
    assert expected in output and 'FAILED' in output
    assert summary['reached'] is False and expected in summary['error']
    assert 'Traceback' not in output
    if case != 'goal_nan':  # the navigator keeps the planner's code and reason
        assert 'the navigator: ' in summary['error'] and 'the planner: ' in summary['error']


def test_a_namespaced_mission_through_cmd_vel(ros_domain: int, tmp_path: Path) -> None:
    """The default mission in /r1, driven through cmd_vel: the same drive (lock-step: the same
    commands at the same ticks), every topic under /r1, its own clock."""
    code, output, summary = run_mission(ros_domain, tmp_path / 'run', '--namespace', '/r1',
                                        '--cmd-vel', '--no-plots')
    assert_reached(code, output, summary)
    assert (summary['namespace'], summary['cmd_vel'], summary['number_of_replans']) == \
        ('/r1', True, 0)
    # the default mission's reach time (README: 5.69 s; graph runs differ by ~0.01 s)
    assert summary['reach_time'] == pytest.approx(5.69, abs=0.05)
    metadata = yaml.safe_load((Path(summary['bag']) / 'metadata.yaml').read_text())
    topics = {entry['topic_metadata']['name']
              for entry in metadata['rosbag2_bagfile_information']['topics_with_message_count']
              if entry['message_count'] > 0}
    assert {'/r1/clock', '/r1/odom', '/r1/cmd_vel', '/r1/wheel_cmd', '/r1/tf',
            '/r1/navigator/markers', '/r1/controller/state'} <= topics
    assert all(topic.startswith('/r1/') for topic in topics), topics
    assert 'goal sent to /r1/navigate_to_pose' in output


def seeded_missions(count: int = 20, seed: int = 2013) -> list[tuple[int, int, str]]:
    """(obstacles 1..10, scenario seed, law) for `count` missions; every law appears."""
    rng = random.Random(seed)
    laws = list(LAW_NAMES)
    rng.shuffle(laws)
    laws += rng.sample(list(LAW_NAMES), count - len(laws))
    return [(rng.randint(1, 10), rng.randrange(1000), law) for law in laws]


@pytest.mark.parametrize('obstacles,seed,law', seeded_missions())
def test_seeded_mission(obstacles: int, seed: int, law: str, ros_domain: int,
                        tmp_path: Path) -> None:
    scenario = thesis_scenario(obstacles, seed)
    grid = PlanningGrid(scenario.occupancy, DEFAULT_ROBOT_RADIUS)
    code, output, summary = run_mission(
        ros_domain, tmp_path / 'run', '--obstacles', str(obstacles), '--seed', str(seed),
        '--law', law, '--no-plots', '--real-time-factor', '6')
    if reachable(grid, scenario.start, scenario.goal):
        assert_reached(code, output, summary)
    else:
        assert code == 4 and 'NO_VALID_PATH' in summary['error'], output[-4000:]
    # never inside an obstacle, whatever the outcome
    assert summary['min_clearance'] is None or summary['min_clearance'] > 0
