"""wmr_planner.aco_thesis: eq. 3.31-3.33 checked on a corridor where the odds are closed-form.

In a 3 x 1 corridor from cell 0 to cell 2, with uniform pheromone, eq. 3.31 gives at the start
(neighbours: east and, per the thesis's list, the current cell) phi_east = 1/2 + alpha and
phi_stay = 1/2; in the middle phi_west = 1/3 - alpha (clipped at 0), phi_stay = 1/3,
phi_east = 1/3 + alpha. With max_steps = 2 an ant succeeds only by east, east. After one
iteration every cell of a successful tour holds (1 - rho) tau0 + k / L (eq. 3.32, 3.33), so
the number k of successful ants is read back from the pheromone and compared with the
binomial expectation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_planner import aco_thesis, astar
from wmr_planner.aco_thesis import ThesisAcoParams
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import thesis_scenario
from wmr_planner.result import Budget

pytestmark = pytest.mark.unit

ANTS = 4000
CORRIDOR = PlanningGrid.from_lethal(np.zeros((1, 3), dtype=bool))


def successful_ants(params: ThesisAcoParams, tour_length: float = 2.0) -> float:
    result = aco_thesis.plan(CORRIDOR, (0, 0), (2, 0), params=params, seed=1)
    goal_pheromone = result.pheromone[0, 2]
    return (goal_pheromone - (1 - params.rho) * params.tau0) * tour_length


def success_probability(alpha: float) -> float:
    at_start = (0.5 + alpha) / (1.0 + alpha)
    west = max(1 / 3 - alpha, 0.0)
    in_middle = (1 / 3 + alpha) / (west + 2 / 3 + alpha)
    return at_start * in_middle


@pytest.mark.parametrize('alpha', [0.0, 0.25, 1.0])
def test_eq_3_31_transition_odds(alpha: float) -> None:
    params = ThesisAcoParams(ants=ANTS, max_iterations=1, alpha=alpha, rho=0.5, tau0=1.0,
                             max_steps=2)
    expected = ANTS * success_probability(alpha)
    sd = math.sqrt(ANTS * success_probability(alpha) * (1 - success_probability(alpha)))
    assert successful_ants(params) == pytest.approx(expected, abs=5 * sd)


def test_without_the_current_cell_ants_never_stay() -> None:
    params = ThesisAcoParams(ants=ANTS, max_iterations=1, alpha=0.0, rho=0.5, tau0=1.0,
                             max_steps=2, include_current_cell=False)
    # start: east only; middle: west or east with 1/2 each
    assert successful_ants(params) == pytest.approx(ANTS / 2, abs=5 * math.sqrt(ANTS / 4))
    certain = ThesisAcoParams(ants=50, max_iterations=1, alpha=0.5, rho=0.5, tau0=1.0,
                              max_steps=2, include_current_cell=False)
    assert successful_ants(certain) == pytest.approx(50)  # phi_west = 1/2 - 0.5 = 0


def test_deposit_is_once_per_cell_of_a_tour_with_loops() -> None:
    """max_steps 4 also admits east-west-east-east (length 4), visiting the start twice."""
    params = ThesisAcoParams(ants=ANTS, max_iterations=1, alpha=0.0, rho=0.5, tau0=1.0,
                             max_steps=4, include_current_cell=False)
    pheromone = aco_thesis.plan(CORRIDOR, (0, 0), (2, 0), params=params, seed=3).pheromone[0]
    # each successful tour holds all three cells, so they received the same deposits
    assert pheromone[0] == pytest.approx(pheromone[2])
    assert pheromone[1] == pytest.approx(pheromone[2])
    # P(EE) = 1/2 deposits 1/2, P(EWEE) = 1/4 deposits 1/4: expected sum ANTS * 5/16
    deposited = pheromone[2] - 0.5
    assert deposited == pytest.approx(ANTS * 5 / 16, rel=0.05)


def test_evaporation_without_success() -> None:
    params = ThesisAcoParams(ants=10, max_iterations=3, rho=0.2, tau0=2.0, max_steps=1)
    with pytest.raises(NoValidPath, match='within max_steps=1 steps in 3 iterations'):
        aco_thesis.plan(CORRIDOR, (0, 0), (2, 0), params=params)


def test_thesis_scenario_tours_are_walks_of_grid_steps() -> None:
    grid = PlanningGrid(thesis_scenario(5, 1).occupancy, robot_radius=0.4)
    result = aco_thesis.plan(grid, (0, 0), (19, 19), seed=7)
    steps = np.diff(result.cells, axis=0)
    assert np.abs(steps).max() == 1 and np.all(np.abs(steps).sum(axis=1) > 0)
    assert not grid.blocked[result.cells[:, 1], result.cells[:, 0]].any()
    diagonal = int(np.count_nonzero(np.abs(steps).sum(axis=1) == 2))
    # lengths are a + b sqrt(2), as every length in tables 4.7 and 4.10
    assert result.length == pytest.approx(len(steps) - diagonal + diagonal * math.sqrt(2))
    assert result.length >= astar.plan(grid, (0, 0), (19, 19)).length - 1e-9
    assert result.iterations == ThesisAcoParams().max_iterations
    # the result is the last iteration's best tour, not necessarily the best ever
    assert result.length >= min(result.best_lengths)


def test_same_seed_same_result() -> None:
    grid = PlanningGrid(thesis_scenario(3, 2).occupancy, robot_radius=0.4)
    a = aco_thesis.plan(grid, (0, 0), (19, 19), seed=5)
    b = aco_thesis.plan(grid, (0, 0), (19, 19), seed=5)
    np.testing.assert_array_equal(a.cells, b.cells)
    assert a.best_lengths == b.best_lengths
    c = aco_thesis.plan(grid, (0, 0), (19, 19), seed=6)
    assert c.best_lengths != a.best_lengths


def test_step_limit_too_short_for_the_map() -> None:
    grid = PlanningGrid(thesis_scenario(1, 1).occupancy, robot_radius=0.4)
    with pytest.raises(NoValidPath, match='max_steps=18'):
        aco_thesis.plan(grid, (0, 0), (19, 19), params=ThesisAcoParams(max_steps=18))


def test_budget() -> None:
    grid = PlanningGrid(thesis_scenario(1, 1).occupancy, robot_radius=0.4)
    with pytest.raises(PlannerTimedOut, match='time limit after 0 iterations'):
        aco_thesis.plan(grid, (0, 0), (19, 19), budget=Budget(time_limit=0.0))


def test_time_limit_is_watched_between_ants() -> None:
    """1000 ants of 100000 steps towards a walled-off goal: one iteration runs ~7 s. With a
    0.2 s limit the kernel's clock reads between ants drop the first iteration unfinished."""
    lethal = np.zeros((10, 10), dtype=bool)
    lethal[5, :] = True
    grid = PlanningGrid.from_lethal(lethal)
    with pytest.raises(PlannerTimedOut, match='time limit after 0 iterations'):
        aco_thesis.plan(grid, (0, 0), (9, 9), params=ThesisAcoParams(ants=1000, max_steps=100_000),
                        budget=Budget(time_limit=0.2))


def test_pheromone_underflow_leaves_the_odds_uniform() -> None:
    """With rho 0.99 and no ant ever within the step limit, every cell's pheromone underflows to
    0 after about 160 iterations; eq. 3.31's normalised share 0 / 0 is then taken as 1 / |N|,
    so the ants keep walking (before: a ZeroDivisionError)."""
    grid = PlanningGrid.from_lethal(np.zeros((12, 12), dtype=bool))
    params = ThesisAcoParams(rho=0.99, tau0=1e-9, max_iterations=400, max_steps=5)
    with pytest.raises(NoValidPath, match='within max_steps=5 steps in 400 iterations'):
        aco_thesis.plan(grid, (0, 6), (11, 6), params=params, seed=1)


@pytest.mark.parametrize('field,value,match', [
    ('ants', 0, 'ants must be >= 1'),
    ('rho', 1.5, r'rho must be in \(0, 1\)'),
    ('tau0', 0.0, 'tau0 must be > 0'),
    ('max_steps', 0, 'max_steps must be in'),
])
def test_bad_parameters(field, value, match) -> None:
    with pytest.raises(ValueError, match=match):
        ThesisAcoParams(**{field: value})
