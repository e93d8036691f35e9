"""wmr_planner.astar: exact against networkx's Dijkstra and the Moving AI benchmark."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from conftest import REPO_ROOT

from wmr_planner import astar
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import load_movingai_map, load_movingai_scenarios
from wmr_planner.result import Budget

from support.references import networkx_grid

pytestmark = pytest.mark.unit

MOVINGAI = REPO_ROOT / 'data' / 'movingai'


def assert_valid_path(grid: PlanningGrid, cells: np.ndarray, start, goal) -> None:
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    for (x0, y0), (x1, y1) in zip(cells[:-1], cells[1:]):
        assert max(abs(x1 - x0), abs(y1 - y0)) == 1
        assert not grid.blocked[y1, x1]
        if x1 != x0 and y1 != y0:
            assert not grid.blocked[y0, x1] and not grid.blocked[y1, x0]


def with_random_ends(grid: PlanningGrid, rng: np.random.Generator):
    """(grid, start, goal): two free cells drawn at random."""
    free = np.argwhere(~grid.blocked)
    (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
    return grid, (int(sx), int(sy)), (int(gx), int(gy))


def solved_like_networkx(grid: PlanningGrid, start, goal) -> bool:
    """A* gives networkx's Dijkstra length along a valid path, or NoValidPath where networkx
    finds none; whether there was a path."""
    graph = networkx_grid(grid.blocked)
    try:
        expected = nx.dijkstra_path_length(graph, start, goal)
    except nx.NetworkXNoPath:
        with pytest.raises(NoValidPath, match='not reachable'):
            astar.plan(grid, start, goal)
        return False
    result = astar.plan(grid, start, goal)
    assert result.length == pytest.approx(expected, abs=1e-9), (start, goal)
    assert_valid_path(grid, result.cells, start, goal)
    assert result.length == pytest.approx(
        sum(math.dist(a, b) for a, b in zip(result.cells[:-1], result.cells[1:])), abs=1e-9)
    return True


def random_case(rng: np.random.Generator):
    width, height = rng.integers(6, 21, size=2)
    lethal = rng.random((height, width)) < rng.uniform(0.05, 0.4)
    return with_random_ends(PlanningGrid.from_lethal(lethal), rng)


def test_astar_equals_networkx_dijkstra_on_200_random_maps() -> None:
    rng = np.random.default_rng(2013)
    solved = unreachable = 0
    for _ in range(200):
        if solved_like_networkx(*random_case(rng)):
            solved += 1
        else:
            unreachable += 1
    assert solved > 150 and unreachable > 0  # both branches exercised


def test_astar_reproduces_every_movingai_optimal_length() -> None:
    grid = PlanningGrid(load_movingai_map(MOVINGAI / 'random-32-32-20.map'))
    scenarios = load_movingai_scenarios(MOVINGAI / 'random-32-32-20-random-1.scen')
    assert len(scenarios) == 409
    for scenario in scenarios:
        result = astar.plan(grid, scenario.start, scenario.goal)
        assert result.length == pytest.approx(scenario.optimal_length, abs=1e-4), scenario
        assert_valid_path(grid, result.cells, scenario.start, scenario.goal)


def test_resolution_scales_the_length() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((4, 6), dtype=bool), resolution=0.25)
    result = astar.plan(grid, (0, 0), (5, 3))
    assert result.length == pytest.approx(0.25 * (2 + 3 * math.sqrt(2)))
    assert result.stop_reason == 'goal' and result.pheromone is None


def wall_grid(size: int = 120) -> PlanningGrid:
    """A wall across the map with a gap at the far end: A* must expand most cells."""
    lethal = np.zeros((size, size), dtype=bool)
    lethal[size // 2, :-2] = True
    return PlanningGrid.from_lethal(lethal)


def test_max_iterations_limits_expansions() -> None:
    needed = astar.plan(wall_grid(), (0, 0), (0, 119)).iterations
    assert needed >= 2
    with pytest.raises(NoValidPath, match=f'max_iterations={needed - 1} expansions'):
        astar.plan(wall_grid(), (0, 0), (0, 119),
                   params=astar.AstarParams(max_iterations=needed - 1))
    result = astar.plan(wall_grid(), (0, 0), (0, 119),
                        params=astar.AstarParams(max_iterations=needed))
    assert result.iterations == needed


def test_time_budget_and_stop_callable() -> None:
    with pytest.raises(PlannerTimedOut, match='ran out of time'):
        astar.plan(wall_grid(), (0, 0), (0, 119), budget=Budget(time_limit=0.0))
    with pytest.raises(PlannerTimedOut, match='was stopped'):
        astar.plan(wall_grid(), (0, 0), (0, 119), budget=Budget(should_stop=lambda: True))


def test_start_equals_goal() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((3, 3), dtype=bool))
    result = astar.plan(grid, (1, 1), (1, 1))
    assert result.length == 0.0 and result.cells.tolist() == [[1, 1]]


def rooms_case(rng: np.random.Generator):
    """A floor of rooms (walls with door gaps), furniture blocks and open halls: the long
    straight and diagonal runs that jump point search scans, with forced neighbours at every
    door and block corner."""
    size = int(rng.integers(30, 61))
    lethal = np.zeros((size, size), dtype=bool)
    room = int(rng.integers(8, 16))
    for wall in range(room, size, room):
        lethal[wall, :] = True
        lethal[:, wall] = True
        for door in range(0, size, room):
            width = int(rng.integers(1, 4))
            at = door + int(rng.integers(1, max(room - width, 2)))
            lethal[wall, at:at + width] = False
            at = door + int(rng.integers(1, max(room - width, 2)))
            lethal[at:at + width, wall] = False
    for _ in range(int(rng.integers(0, 12))):
        x, y = rng.integers(0, size, 2)
        w, h = rng.integers(1, 5, 2)
        lethal[y:y + h, x:x + w] = True
    return with_random_ends(PlanningGrid.from_lethal(lethal), rng)


def test_jump_point_search_equals_networkx_dijkstra_on_rooms_and_halls() -> None:
    rng = np.random.default_rng(11)
    solved = sum(solved_like_networkx(*rooms_case(rng)) for _ in range(120))
    assert solved > 80


def walked_distance(free: np.ndarray, x: int, y: int, dx: int, dy: int) -> int:
    """The jump distance by walking the line cell by cell (the definition the table stores):
    k > 0 at the first cell entered with a free side cell whose cell behind is blocked,
    else minus the free cells before the wall."""
    height, width = free.shape

    def is_free(cx, cy):
        return 0 <= cx < width and 0 <= cy < height and free[cy, cx]

    steps = 0
    while is_free(x + dx, y + dy):
        x, y = x + dx, y + dy
        steps += 1
        sides = ((0, 1), (0, -1)) if dx else ((1, 0), (-1, 0))
        if any(is_free(x + sx, y + sy) and not is_free(x + sx - dx, y + sy - dy)
               for sx, sy in sides):
            return steps
    return -steps


def test_jump_distances_equal_a_walk_along_every_line() -> None:
    rng = np.random.default_rng(5)
    for _ in range(6):
        grid, _, _ = rooms_case(rng)
        table = astar.jump_distances(grid)
        free = ~grid.blocked
        for direction, (dx, dy) in enumerate(astar.STRAIGHT):
            expected = [walked_distance(free, x, y, dx, dy)
                        for y in range(grid.height) for x in range(grid.width)]
            got = table[direction].reshape(grid.height, grid.width)
            assert np.array_equal(got[free], np.array(expected).reshape(got.shape)[free])
        assert astar.jump_distances(grid) is table  # built once per grid
        changed = PlanningGrid.from_lethal(~free | np.eye(grid.height, grid.width, dtype=bool))
        assert astar.jump_distances(changed) is not table


def test_a_budget_spent_on_the_jump_distances_times_out() -> None:
    with pytest.raises(PlannerTimedOut, match='jump points of the map ran out of time'):
        astar.plan(wall_grid(), (0, 0), (0, 119), budget=Budget(time_limit=0.0))
