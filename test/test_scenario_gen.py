"""wmr_sim.scenario_gen: seeded scenarios and the shipped thesis-map examples.

The generator's promises are checked independently of its own code: timing against a
robot driving at the stated speed (sampled here), geometry with shapely, connectivity with
networkx on the cells shapely finds free, the written map through Nav2's loader.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import shapely
from conftest import REPO_ROOT
from shapely.geometry import LineString, Point

from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import load_map_yaml, thesis_scenario
from wmr_planner.planning import plan_path
from wmr_sim.scenario import load_scenario
from wmr_sim.scenario_gen import (
    WALKER_MAX_SPEED,
    RouteTimer,
    blocker_on_route,
    door_on_route,
    generate,
    main,
    thesis_examples,
    walker_across_route,
)

SEEDS = range(20)  # the 20 scenarios of issue 12's graph tests
SPEED = 6.0  # [m/s] the thesis robot's wheel speed limit, the generator's default
ROBOT_RADIUS = 0.3


@pytest.fixture(scope='module')
def scenarios():
    return {seed: generate(seed) for seed in SEEDS}


def route_samples(route: np.ndarray, spacing: float = 0.05):
    """Points along the route every ``spacing`` m or less and their arc lengths."""
    pieces = []
    for a, b in zip(route[:-1], route[1:]):
        count = max(int(np.ceil(np.hypot(*(b - a)) / spacing)), 1)
        pieces.append(a + (np.arange(count) / count)[:, None] * (b - a))
    points = np.vstack(pieces + [route[-1:]])
    arcs = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))))
    return points, arcs


def free_cells_joined(blocked, resolution, origin, discs, start, goal, clearance) -> bool:
    """Whether start and goal join through cells whose squares keep ``clearance`` [m] from
    every box cell and disc (shapely distances, networkx components, 4-connected)."""
    height, width = blocked.shape
    rows, cols = np.nonzero(blocked)
    shapes = [shapely.box(origin[0] + c * resolution, origin[1] + r * resolution,
                          origin[0] + (c + 1) * resolution, origin[1] + (r + 1) * resolution)
              for r, c in zip(rows, cols)]
    shapes += [Point(x, y).buffer(radius, quad_segs=64) for x, y, radius in discs]
    world = shapely.union_all(shapes)
    iy, ix = np.mgrid[0:height, 0:width]
    centres = shapely.points(origin[0] + (ix.ravel() + 0.5) * resolution,
                             origin[1] + (iy.ravel() + 0.5) * resolution)
    free = (shapely.distance(centres, world) >= clearance).reshape(height, width)
    graph = nx.grid_2d_graph(width, height)
    graph.remove_nodes_from([(x, y) for y, x in zip(*np.nonzero(~free))])
    a = (int((start[0] - origin[0]) // resolution), int((start[1] - origin[1]) // resolution))
    b = (int((goal[0] - origin[0]) // resolution), int((goal[1] - origin[1]) // resolution))
    return a in graph and b in graph and nx.has_path(graph, a, b)


@pytest.mark.unit
def test_the_same_seed_gives_the_same_scenario_and_others_differ(tmp_path):
    first = generate(4).write(tmp_path / 'a')
    again = generate(4).write(tmp_path / 'b')
    other = generate(5).write(tmp_path / 'c')
    for key in ('map', 'scenario'):
        assert first[key].read_text() == again[key].read_text()
    assert (tmp_path / 'a' / 'map.pgm').read_bytes() == (tmp_path / 'b' / 'map.pgm').read_bytes()
    assert first['scenario'].read_text() != other['scenario'].read_text()


@pytest.mark.unit
def test_written_files_load_as_the_generated_map_and_scenario(scenarios, tmp_path):
    generated = scenarios[3]
    paths = generated.write(tmp_path)
    occupancy = load_map_yaml(paths['map'])  # Nav2 map_server semantics
    assert np.array_equal(occupancy.data >= 65, generated.map.blocked)
    assert (occupancy.resolution, occupancy.origin) == (0.5, (0.0, 0.0))
    loaded = load_scenario(paths['scenario'])
    assert len(loaded) == 3
    for a, b in zip(loaded.obstacles, generated.scenario.obstacles, strict=True):
        assert (a.radius, a.appear, a.vanish) == (b.radius, b.appear, b.vanish)
        np.testing.assert_array_equal(a.path, b.path)
    assert 'seed 3' in paths['scenario'].read_text().splitlines()[0]


@pytest.mark.unit
def test_twenty_seeds_each_hold_a_door_a_blocker_and_a_walker(scenarios):
    for seed, generated in scenarios.items():
        assert generated.roles == ('door', 'blocker', 'walker'), seed
        assert generated.map.blocked.any() and len(generated.map.boxes) == 16
        door, blocker, walker = generated.scenario.obstacles
        route = LineString(generated.route)
        assert math.isfinite(door.vanish) and door.appear == 0.0  # a door that opens
        assert route.distance(Point(door.path[0, 1:])) < 1e-9  # on the route
        assert blocker.appear > 0.0 and blocker.vanish == math.inf
        assert route.distance(Point(blocker.path[0, 1:])) < 1e-9
        assert 0.0 < walker.max_speed <= WALKER_MAX_SPEED + 1e-12
        assert LineString(walker.path[:, 1:]).crosses(route)  # from one side to the other


@pytest.mark.unit
def test_the_blocker_appears_with_room_to_stop(scenarios):
    # no robot from the start at <= 6 m/s (any path) is within 4 m of its edge at appear
    for seed, generated in scenarios.items():
        blocker = generated.scenario.obstacles[1]
        reach = SPEED * blocker.appear  # the farthest a robot can be from the start by then
        edge = math.dist(generated.start, blocker.path[0, 1:]) - blocker.radius
        assert edge - reach >= 4.0 - 1e-9, seed
        # ... and it is ahead of the robot then: most of the route to it is still to drive
        assert reach < edge


@pytest.mark.unit
def test_the_walker_is_out_of_the_way_before_a_robot_on_the_route_gets_there(scenarios):
    # wherever a robot driving the route at <= 6 m/s can be at time t (arc length <= 6 t),
    # the walker is not within 0.3 + 0.3 m of it
    for seed, generated in scenarios.items():
        walker = generated.scenario.obstacles[2]
        points, arcs = route_samples(generated.route)
        for t in np.arange(0.0, walker.path[-1, 0] + 5.0, 0.05):
            centre = np.array(walker.centre(t))
            near = np.hypot(*(points - centre).T) < walker.radius + ROBOT_RADIUS
            reachable = arcs <= SPEED * t
            assert not np.any(near & reachable), (seed, t)


@pytest.mark.unit
def test_start_and_goal_stay_joined_with_the_door_and_the_blocker_in_place(scenarios):
    for seed, generated in list(scenarios.items())[:6]:  # shapely + networkx are slow-ish
        door, blocker, _walker = generated.scenario.obstacles
        discs = [(*door.path[0, 1:], door.radius), (*blocker.path[0, 1:], blocker.radius)]
        assert free_cells_joined(generated.map.blocked, 0.5, (0.0, 0.0), discs,
                                 generated.start, generated.goal, ROBOT_RADIUS), seed


@pytest.mark.unit
def test_obstacles_keep_clear_of_start_goal_and_boxes(scenarios):
    for seed, generated in scenarios.items():
        squares = shapely.union_all([shapely.box(*b) for b in generated.map.boxes])
        for obstacle in generated.scenario.obstacles:
            for t in np.linspace(0.0, obstacle.path[-1, 0], 20):
                centre = Point(obstacle.centre(t))
                assert centre.distance(squares) >= obstacle.radius, seed
                for end in (generated.start, generated.goal):
                    assert centre.distance(Point(end)) > obstacle.radius + ROBOT_RADIUS, seed


@pytest.mark.unit
def test_single_obstacles_by_hand():
    # a straight route of 70 m along the x axis, a robot at 6 m/s
    timer = RouteTimer(np.array([[0.0, 0.0], [70.0, 0.0]]), 6.0)
    blocker = blocker_on_route(timer, 20.0, 1.0, warning_distance=4.0)
    assert blocker.appear == pytest.approx((20.0 - 1.0 - 4.0) / 6.0)  # 2.5 s
    door = door_on_route(timer, 12.0, 0.5, opens_after=2.0)
    assert door.vanish == pytest.approx((12.0 - 0.5 - 0.3) / 6.0 + 2.0)
    walker = walker_across_route(timer, 60.0, speed=0.5, approach=2.0, depart=3.0, side=1,
                                 lead=0.5, route_margin=0.4)
    # corridor 0.3 + 0.3 + 0.4 = 1 m; the robot could enter it at (60 - 1) / 6 = 9.83 s; the
    # walker leaves it (y = -1) 0.5 s before, having walked 2 + 1 m from y = +2 at 0.5 m/s,
    # so it set off 6 s earlier, at 3.33 s, and stops 5 m on, at y = -3, 10 s after that
    leaves = 59.0 / 6.0 - 0.5
    np.testing.assert_allclose(walker.path, [[leaves - 6.0, 60.0, 2.0],
                                             [leaves - 6.0 + 10.0, 60.0, -3.0]])
    with pytest.raises(ValueError, match='speed <= 0.5 m/s'):
        walker_across_route(timer, 60.0, speed=0.8)
    with pytest.raises(ValueError, match='too short for a walker'):
        walker_across_route(timer, 1.0, approach=1.0, depart=1.2)  # would end at -0.1 s


@pytest.mark.unit
def test_a_walker_that_would_start_before_zero_starts_part_way():
    timer = RouteTimer(np.array([[0.0, 0.0], [10.0, 0.0]]), 6.0)
    walker = walker_across_route(timer, 8.0, speed=0.5, approach=2.0, depart=3.0, side=-1)
    assert walker.path[0, 0] == 0.0
    # side -1 starts on the right (y < 0) and walks to y = +3 at 0.5 m/s
    (t0, x0, y0), (t1, x1, y1) = walker.path
    assert (x0, x1, y1) == (8.0, 8.0, 3.0) and -2.0 < y0 < 3.0
    assert (y1 - y0) / (t1 - t0) == pytest.approx(0.5)


# --- the shipped examples ------------------------------------------------------------------

SHIPPED = REPO_ROOT / 'data' / 'scenarios'


def default_routes():
    """The thesis map's default route as the mission plans it (ACO, seed 1, robot_radius
    0.4 m). (A*'s jump point search takes another path of the same grid length, 30.385 m, up
    the map's left side, so the shipped examples, placed on the mission's route, are not on
    A*'s.)"""
    thesis = thesis_scenario(5, 1)
    grid = PlanningGrid(thesis.occupancy, 0.4)
    return thesis, [plan_path(grid, thesis.start, thesis.goal, planner='aco', seed=1).points]


@pytest.mark.unit
@pytest.mark.parametrize('name', ['blocker', 'walker', 'door'])
def test_the_shipped_examples_load_and_are_what_the_generator_writes(name):
    # they are placed from today's default route: if the planner changes it, regenerate them
    regenerate = 'run: python -m wmr_sim.scenario_gen thesis-examples data/scenarios'
    scenario = load_scenario(SHIPPED / f'{name}.yaml')
    expected, _header = thesis_examples()[name]
    assert len(scenario) == len(expected), regenerate
    for a, b in zip(scenario.obstacles, expected.obstacles, strict=True):
        assert (a.radius, a.appear, a.vanish) == pytest.approx((b.radius, b.appear, b.vanish)), \
            regenerate
        np.testing.assert_allclose(a.path, b.path, err_msg=regenerate)


@pytest.mark.unit
def test_the_shipped_blocker_and_door_stand_on_the_default_route_and_the_walker_crosses_it():
    _thesis, routes = default_routes()
    blocker = load_scenario(SHIPPED / 'blocker.yaml').obstacles[0]
    door = load_scenario(SHIPPED / 'door.yaml').obstacles[0]
    walker = load_scenario(SHIPPED / 'walker.yaml').obstacles[0]
    for route in routes:
        line = LineString(route)
        assert line.distance(Point(blocker.path[0, 1:])) < blocker.radius - 0.5
        assert line.distance(Point(door.path[0, 1:])) < door.radius - 0.5
        assert LineString(walker.path[:, 1:]).crosses(line)
    assert blocker.appear > 0.0 and walker.max_speed <= WALKER_MAX_SPEED + 1e-9  # rounding


@pytest.mark.unit
def test_the_shipped_door_is_the_only_way_until_it_opens():
    thesis, _routes = default_routes()
    door = load_scenario(SHIPPED / 'door.yaml')
    lethal = thesis.occupancy.data >= 65
    for t, joined in ((0.0, False), (4.99, False), (5.0, True)):
        assert free_cells_joined(lethal, 1.0, (0.5, 0.5), door.live_discs(t), thesis.start,
                                 thesis.goal, ROBOT_RADIUS) is joined, t


@pytest.mark.slow
def test_the_command_line_writes_files(tmp_path):
    done = subprocess.run([sys.executable, '-m', 'wmr_sim.scenario_gen', 'generate', '--seed',
                           '2', str(tmp_path / 'out')], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in (tmp_path / 'out').iterdir()) == \
        ['map.pgm', 'map.yaml', 'scenario.yaml']
    assert load_scenario(tmp_path / 'out' / 'scenario.yaml').max_speed <= WALKER_MAX_SPEED + 1e-9


@pytest.mark.unit
def test_the_command_line_refuses_bad_arguments_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as raised:
        main(['generate', '--seed', 'x', str(tmp_path)])
    assert raised.value.code == 2 and 'invalid int value' in capsys.readouterr().err
    blocked = tmp_path / 'file'
    blocked.write_text('')
    assert main(['thesis-examples', str(blocked / 'sub')]) == 1
    error = capsys.readouterr().err
    assert 'cannot write' in error and len(error.strip().splitlines()) == 1


@pytest.mark.unit
def test_the_examples_readme_names_every_file():
    readme = (SHIPPED / 'README.md').read_text()
    for path in sorted(Path(SHIPPED).glob('*.yaml')):
        assert f'`{path.name}`' in readme
