"""wmr_planner.aco (the default ACO): optimality against A*, determinism, budgets, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_planner import aco, astar
from wmr_planner.aco import AcoParams
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import PlanningGrid, octile_distance
from wmr_planner.maps import circle_scenario, thesis_scenario
from wmr_planner.result import Budget

from support.planning import assert_valid_grid_path

pytestmark = pytest.mark.unit

START, GOAL = (0, 0), (19, 19)


def thesis_grid(obstacles: int, seed: int) -> PlanningGrid:
    return PlanningGrid(thesis_scenario(obstacles, seed).occupancy, robot_radius=0.4)


def test_near_optimal_on_thesis_scenarios() -> None:
    ratios = []
    for obstacles in range(1, 11):
        for seed in (1, 2, 3):
            grid = thesis_grid(obstacles, seed)
            optimal = astar.plan(grid, START, GOAL).length
            result = aco.plan(grid, START, GOAL, seed=seed)
            assert result.length >= optimal - 1e-9
            ratios.append(result.length / optimal)
    assert max(ratios) <= 1.03
    assert np.mean(ratios) <= 1.005


def test_near_optimal_on_a_larger_map() -> None:
    scenario = circle_scenario(60, 60, 15, seed=3, start=(1.5, 1.5), goal=(58.5, 58.5),
                               radius_range=(2.0, 5.0))
    grid = PlanningGrid(scenario.occupancy)
    optimal = astar.plan(grid, (1, 1), (58, 58)).length
    result = aco.plan(grid, (1, 1), (58, 58), seed=3)
    assert optimal - 1e-9 <= result.length <= 1.02 * optimal


def test_same_seed_same_plan_different_seed_may_differ() -> None:
    grid = thesis_grid(8, 2)
    params = AcoParams(local_search=False, stall_iterations=3)
    first = aco.plan(grid, START, GOAL, params=params, seed=11)
    again = aco.plan(grid, START, GOAL, params=params, seed=11)
    np.testing.assert_array_equal(first.cells, again.cells)
    np.testing.assert_array_equal(first.pheromone, again.pheromone)
    assert first.best_lengths == again.best_lengths
    others = [aco.plan(grid, START, GOAL, params=params, seed=s) for s in range(12, 20)]
    assert any(o.best_lengths != first.best_lengths for o in others)


def test_length_is_the_grid_path_length() -> None:
    grid = thesis_grid(6, 5)
    result = aco.plan(grid, START, GOAL, seed=1)
    steps = np.diff(result.cells, axis=0)
    assert np.abs(steps).max() == 1 and np.all(np.abs(steps).sum(axis=1) > 0)
    assert result.length == pytest.approx(np.hypot(*steps.T).sum())
    assert len({tuple(c) for c in result.cells}) == len(result.cells)  # no revisits


def test_obstacle_free_map_stops_at_the_octile_lower_bound() -> None:
    grid = PlanningGrid.from_lethal(np.zeros((15, 30), dtype=bool))
    result = aco.plan(grid, (2, 3), (27, 11), seed=4)
    assert result.length == pytest.approx(octile_distance((2, 3), (27, 11)))
    assert result.stop_reason == 'lower_bound' and result.iterations == 1


def test_convergence_stop_and_max_iterations() -> None:
    grid = thesis_grid(10, 1)
    converged = aco.plan(grid, START, GOAL, params=AcoParams(stall_iterations=4), seed=2)
    assert converged.stop_reason == 'converged'  # this map's optimum is above the lower bound
    history = converged.best_lengths
    assert history[-1] == history[-5] and len(history) == converged.iterations
    capped = aco.plan(grid, START, GOAL, params=AcoParams(max_iterations=2, stall_iterations=50),
                      seed=2)
    assert capped.iterations <= 2


def test_pheromone_stays_within_mmas_bounds() -> None:
    grid = thesis_grid(7, 3)
    params = AcoParams(rho=0.3, tau_ratio=10.0, local_search=False)
    result = aco.plan(grid, START, GOAL, params=params, seed=5)
    tau_max = 1.0 / (params.rho * result.length / grid.resolution)
    assert result.pheromone.shape == (20, 20)
    assert result.pheromone.max() <= tau_max * (1 + 1e-9)
    assert result.pheromone.min() >= tau_max / params.tau_ratio * (1 - 1e-9)
    on_tour = result.pheromone[result.cells[:, 1], result.cells[:, 0]]
    assert on_tour.mean() > np.median(result.pheromone)


def test_budget_before_any_tour_is_a_timeout() -> None:
    with pytest.raises(PlannerTimedOut, match='time limit after 0 iterations'):
        aco.plan(thesis_grid(3, 1), START, GOAL, budget=Budget(time_limit=0.0))
    with pytest.raises(PlannerTimedOut, match='stopped after 0 iterations'):
        aco.plan(thesis_grid(3, 1), START, GOAL, budget=Budget(should_stop=lambda: True))


def test_time_limit_is_watched_inside_an_iteration() -> None:
    """Blind ants (alpha = beta = 0) on an empty 300 x 300 map walk tours of ~40000 cells in
    ~15 ms; the local search of one such tour runs ~7 s (it is quadratic in the tour), an
    iteration of 12 ants ~90 s. With a 0.5 s limit the kernel's clock reads end the colony
    inside the first ant's local search, which keeps its tour as walked: far longer than the
    optimum, which a finished local search reaches here (the octile lower bound)."""
    grid = PlanningGrid.from_lethal(np.zeros((300, 300), dtype=bool))
    result = aco.plan(grid, (0, 0), (299, 299),
                      params=AcoParams(alpha=0.0, beta=0.0, max_grid_cells=300 * 300),
                      budget=Budget(time_limit=0.5), seed=1)
    assert result.stop_reason == 'time_limit' and result.iterations == 1
    assert_valid_grid_path(grid, result.cells, (0, 0), (299, 299))
    assert result.length > 2 * octile_distance((0, 0), (299, 299))


def test_stop_callable_after_a_tour_returns_the_best_so_far() -> None:
    calls = []

    def stop_after_two() -> bool:
        calls.append(1)
        return len(calls) > 2

    grid = thesis_grid(9, 4)
    result = aco.plan(grid, START, GOAL, params=AcoParams(stall_iterations=100),
                      budget=Budget(should_stop=stop_after_two), seed=1)
    assert result.stop_reason == 'stopped' and result.iterations == 2


def test_unreachable_goal_is_no_valid_path() -> None:
    lethal = np.zeros((10, 10), dtype=bool)
    lethal[5, :] = True
    grid = PlanningGrid.from_lethal(lethal)
    with pytest.raises(NoValidPath, match='not reachable'):
        aco.plan(grid, (0, 0), (9, 9))


def test_dead_ends_are_backed_out_of() -> None:
    """A cup facing the start: greedy ants walk in, the colony still reaches the goal."""
    lethal = np.zeros((21, 21), dtype=bool)
    lethal[4:17, 14] = True  # back wall of the cup
    lethal[4, 6:15] = True
    lethal[16, 6:15] = True
    grid = PlanningGrid.from_lethal(lethal)
    optimal = astar.plan(grid, (2, 10), (20, 10)).length
    result = aco.plan(grid, (2, 10), (20, 10), seed=3)
    assert optimal - 1e-9 <= result.length <= 1.03 * optimal


@pytest.mark.parametrize('field,value,match', [
    ('ants', 0, 'ants must be >= 1'),
    ('rho', 1.0, r'rho must be in \(0, 1\)'),
    ('rho', 0.0, r'rho must be in \(0, 1\)'),
    ('alpha', -1.0, r'alpha must be in \[0, 20\]'),
    ('heuristic', 'manhattan', 'heuristic must be one of octile, euclidean'),
    ('tau_ratio', 0.5, 'tau_ratio must be >= 1'),
])
def test_bad_parameters_are_rejected_with_a_reason(field, value, match) -> None:
    with pytest.raises(ValueError, match=match):
        AcoParams(**{field: value})


def test_euclidean_heuristic_also_finds_good_paths() -> None:
    grid = thesis_grid(5, 1)
    optimal = astar.plan(grid, START, GOAL).length
    result = aco.plan(grid, START, GOAL, params=AcoParams(heuristic='euclidean'), seed=1)
    assert optimal - 1e-9 <= result.length <= 1.03 * optimal
    assert math.isfinite(result.planning_time)
