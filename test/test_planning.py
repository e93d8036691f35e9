"""wmr_planner.planning: every planner's plan is valid; failures are checked up front."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_planner.errors import (
    GoalOccupied,
    GoalOutsideMap,
    InvalidPlanner,
    NoValidPath,
    PlannerError,
    StartOccupied,
    StartOutsideMap,
)
from wmr_planner.grid import PlanningGrid, path_length
from wmr_planner.maps import thesis_scenario
from wmr_planner.planning import PLANNERS, plan_path
from wmr_planner.result import Budget

from support.planning import assert_valid_grid_path, sampled_clearance

pytestmark = pytest.mark.unit


@pytest.mark.parametrize('planner', sorted(PLANNERS))
def test_every_planner_gives_valid_paths_on_200_random_maps(planner: str) -> None:
    rng = np.random.default_rng(1)
    planned = 0
    for case in range(200):
        width, height = (int(v) for v in rng.integers(8, 17, size=2))
        lethal = rng.random((height, width)) < rng.uniform(0.05, 0.3)
        grid = PlanningGrid.from_lethal(lethal, resolution=0.5, origin=(-2.0, 1.0),
                                        robot_radius=float(rng.choice([0.0, 0.2, 0.3])))
        free = np.argwhere(~grid.blocked)
        if len(free) < 2:
            continue
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        start, goal = (int(sx), int(sy)), (int(gx), int(gy))
        if not grid.connected(start, goal):
            continue
        try:
            plan = plan_path(grid, grid.cell_to_world(start), grid.cell_to_world(goal),
                             planner=planner, seed=case)
        except NoValidPath:
            # the thesis's ants may all exceed their step limit; the others always succeed
            assert planner == 'aco_thesis'
            continue
        assert_valid_grid_path(grid, plan.result.cells, start, goal)
        assert plan.raw_length == pytest.approx(path_length(plan.result.cells) * 0.5)
        assert plan.length == pytest.approx(
            sum(math.dist(a, b) for a, b in zip(plan.points[:-1], plan.points[1:])))
        assert plan.length <= plan.raw_length + 1e-9
        for a, b in zip(plan.points[:-1], plan.points[1:]):
            clearance, hits = sampled_clearance(grid, a, b, samples=100)
            assert not hits and clearance >= grid.robot_radius - 1e-6
        planned += 1
    assert planned >= 140


def test_points_start_and_end_at_the_exact_poses() -> None:
    grid = PlanningGrid(thesis_scenario(5, 1).occupancy, robot_radius=0.4)
    plan = plan_path(grid, (1.2, 0.9), (19.8, 20.3), planner='astar')
    np.testing.assert_allclose(plan.points[0], (1.2, 0.9))
    np.testing.assert_allclose(plan.points[-1], (19.8, 20.3))
    np.testing.assert_allclose(plan.raw_points[1], (1.0, 1.0))  # then the start cell's centre
    raw = plan_path(grid, (1.0, 1.0), (20.0, 20.0), planner='astar', smooth_path=False)
    assert len(raw.points) == len(raw.result.cells)  # exact poses at centres are not repeated
    assert raw.length == pytest.approx(raw.raw_length)


def test_smoothing_off_and_turning_points_only() -> None:
    grid = PlanningGrid(thesis_scenario(5, 1).occupancy, robot_radius=0.4)
    full = plan_path(grid, (1, 1), (20, 20), planner='astar')
    corners = plan_path(grid, (1, 1), (20, 20), planner='astar', shortcut=False)
    raw = plan_path(grid, (1, 1), (20, 20), planner='astar', smooth_path=False)
    assert len(full.points) < len(corners.points) < len(raw.points)
    assert corners.length == pytest.approx(raw.length)  # same path, fewer points
    assert full.length < corners.length


@pytest.mark.parametrize('start,goal,error,match', [
    ((math.nan, 1.0), (20.0, 20.0), StartOutsideMap, r'start \(nan, 1.0\) is not a finite'),
    ((1.0, 1.0), (20.0, math.inf), GoalOutsideMap, r'goal \(20.0, inf\) is not a finite'),
    ((0.4, 1.0), (20.0, 20.0), StartOutsideMap, r'outside the map, which spans x \[0.500'),
    ((1.0, 1.0), (20.0, 20.6), GoalOutsideMap, r'goal \(20.000, 20.600\) m is outside'),
])
def test_poses_outside_the_map(start, goal, error, match) -> None:
    grid = PlanningGrid(thesis_scenario(5, 1).occupancy, robot_radius=0.4)
    with pytest.raises(error, match=match):
        plan_path(grid, start, goal)


def test_occupied_and_inflated_start_and_goal() -> None:
    lethal = np.zeros((10, 10), dtype=bool)
    lethal[5, 5] = True
    grid = PlanningGrid.from_lethal(lethal, resolution=0.1, robot_radius=0.06)
    with pytest.raises(StartOccupied, match=r'cell \(5, 5\), which is an obstacle'):
        plan_path(grid, (0.55, 0.55), (0.05, 0.05))
    with pytest.raises(GoalOccupied, match=r'within robot_radius=0.06 m of an obstacle'):
        plan_path(grid, (0.05, 0.05), (0.45, 0.55))


def test_unknown_planner() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((3, 3), dtype=bool))
    with pytest.raises(InvalidPlanner, match="unknown planner 'dijkstra'; available: aco, "
                                             "aco_thesis, astar"):
        plan_path(grid, (0.5, 0.5), (2.5, 2.5), planner='dijkstra')


@pytest.mark.parametrize('planner', sorted(PLANNERS))
def test_unreachable_goal_is_found_before_any_search(planner: str) -> None:
    lethal = np.zeros((40, 40), dtype=bool)
    lethal[20, :] = True
    grid = PlanningGrid.from_lethal(lethal)

    def must_not_search() -> bool:
        raise AssertionError('the planner ran although the goal is unreachable')

    grid.prepare()  # the regions, built once per map (the node does it at load)

    with pytest.raises(NoValidPath, match=r'goal cell \(39, 39\) is not connected'):
        plan_path(grid, (0.5, 0.5), (39.5, 39.5), planner=planner,
                  budget=Budget(should_stop=must_not_search))


def test_every_error_is_a_planner_error_with_its_code() -> None:
    codes = {StartOutsideMap: 203, GoalOutsideMap: 204, StartOccupied: 205, GoalOccupied: 206,
             NoValidPath: 208, InvalidPlanner: 201}
    for cls, code in codes.items():
        assert issubclass(cls, PlannerError) and cls.code == code


def test_start_equals_goal_cell() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((3, 3), dtype=bool))
    for planner in PLANNERS:
        plan = plan_path(grid, (1.2, 1.2), (1.7, 1.6), planner=planner)
        assert plan.raw_length == 0.0
        np.testing.assert_allclose(plan.points, [(1.2, 1.2), (1.7, 1.6)])
