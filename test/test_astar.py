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


def random_case(rng: np.random.Generator):
    width, height = rng.integers(6, 21, size=2)
    lethal = rng.random((height, width)) < rng.uniform(0.05, 0.4)
    grid = PlanningGrid.from_lethal(lethal)
    free = np.argwhere(~grid.blocked)
    (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
    return grid, (int(sx), int(sy)), (int(gx), int(gy))


def test_astar_equals_networkx_dijkstra_on_200_random_maps() -> None:
    rng = np.random.default_rng(2013)
    solved = unreachable = 0
    for _ in range(200):
        grid, start, goal = random_case(rng)
        graph = networkx_grid(grid.blocked)
        try:
            expected = nx.dijkstra_path_length(graph, start, goal)
        except nx.NetworkXNoPath:
            with pytest.raises(NoValidPath, match='not reachable'):
                astar.plan(grid, start, goal)
            unreachable += 1
            continue
        result = astar.plan(grid, start, goal)
        assert result.length == pytest.approx(expected, abs=1e-9)
        assert_valid_path(grid, result.cells, start, goal)
        assert result.length == pytest.approx(
            sum(math.dist(a, b) for a, b in zip(result.cells[:-1], result.cells[1:])), abs=1e-9)
        solved += 1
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
    with pytest.raises(NoValidPath, match='max_iterations=50 expansions'):
        astar.plan(wall_grid(), (0, 0), (0, 119), params=astar.AstarParams(max_iterations=50))


def test_time_budget_and_stop_callable() -> None:
    with pytest.raises(PlannerTimedOut, match='ran out of time'):
        astar.plan(wall_grid(), (0, 0), (0, 119), budget=Budget(time_limit=0.0))
    with pytest.raises(PlannerTimedOut, match='was stopped'):
        astar.plan(wall_grid(), (0, 0), (0, 119), budget=Budget(should_stop=lambda: True))


def test_start_equals_goal() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((3, 3), dtype=bool))
    result = astar.plan(grid, (1, 1), (1, 1))
    assert result.length == 0.0 and result.cells.tolist() == [[1, 1]]
