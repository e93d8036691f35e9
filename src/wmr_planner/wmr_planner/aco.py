"""The default ACO: a MAX-MIN ant system with backtracking ants and path local search.

What a practitioner would ship on an occupancy grid (Stuetzle & Hoos' MMAS, with the local
search every competitive ACO uses), keeping the thesis's ingredients: pheromone on grid cells
(eq. 3.32's evaporation, eq. 3.33's 1/L deposit) and an obstacle-unaware pull towards the goal.

Each colony iteration, every ant walks from the start:

1. **Transition** (Ant System form, obstacle-unaware heuristic): from cell c an ant moves to a
   free, unvisited 8-neighbour n (no corner cutting) with probability proportional to
   ``tau[n] ** alpha * eta(c, n) ** beta`` where ``eta = 1 / (1 + detour)`` and
   ``detour = step_cost + h(n) - h(c) >= 0`` [cells]: how much longer the best conceivable
   path gets by taking this step, with ``h`` the octile (default) or Euclidean distance to the
   goal, blind to obstacles. A step straight at the goal has detour 0.
2. **No revisits, dead ends**: an ant never re-enters a cell it visited; stuck, it steps back
   (the dead end stays marked), so a walk is a randomised depth-first search and reaches the
   goal whenever it is reachable.
3. **Local search**: the walk is shortened by dynamic programming over its cells, replacing any
   stretch by one of three octile-optimal straight-ish segments (diagonals first, straights
   first, Bresenham) when that segment is free, then removing loops.

After the ants, pheromone evaporates (eq. 3.32, ``rho``) and the best-so-far tour deposits
``1 / L`` (eq. 3.33) on its cells; values are clamped to ``[tau_max / tau_ratio, tau_max]``
with ``tau_max = 1 / (rho * L_best)`` (MMAS). The colony stops when the best length has not
improved for ``stall_iterations`` iterations, when it equals the obstacle-free octile lower
bound (provably optimal), at ``max_iterations``, or when the budget runs out (then the best
tour so far is returned). The time limit is also watched inside an iteration, between ants and
within the local search (an ant whose local search runs out of time keeps its tour as it is),
so one long iteration on a large map cannot overrun it; the stop callable is polled between
iterations. The ant loop is compiled with numba and uses its own seeded
xorshift64* generator, so a seed gives the same plan on every machine and thread.

    python -m wmr_planner.aco   # plans on the default thesis scenario and prints the result
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_planner.abstraction import cluster_graph
from wmr_planner.aco_graph import colony_plan
from wmr_planner.colony import (
    COST,
    DX,
    DY,
    ColonyProgress,
    can_step,
    distance_to_goal,
    roulette,
    seed_state,
    shorten,
    tour_length,
    update_pheromone,
)
from wmr_planner.errors import NoValidPath
from wmr_planner.grid import Cell, PlanningGrid, octile_distance
from wmr_planner.pheromone import Trail
from wmr_planner.result import CLOCK_EVERY, Budget, PlanResult, spend

__all__ = ['AcoParams', 'HEURISTICS', 'plan']

NAME = 'aco'
HEURISTICS = ('octile', 'euclidean')
GRAPH_HEURISTICS = ('coarse', 'octile', 'euclidean')
_EPS = 1e-9


@dataclass(frozen=True)
class AcoParams:
    """Colony parameters (the node's ``aco.*`` parameters).

    Attributes:
        ants: ants per iteration.
        max_iterations: most colony iterations.
        alpha: pheromone exponent.
        beta: heuristic exponent.
        rho: evaporation rate per iteration, 0 < rho < 1 (eq. 3.32).
        tau_ratio: tau_max / tau_min (MMAS bounds).
        stall_iterations: stop after this many iterations without a shorter tour.
        heuristic: 'octile' or 'euclidean' distance to the goal (obstacle-unaware).
        local_search: shorten every ant's tour before it is ranked.
        max_grid_cells: maps with at most this many cells are walked cell by cell; larger
            ones on their cluster graph (:mod:`wmr_planner.aco_graph`).
        cluster_size: [cells] side of a cluster of the cluster graph.
        graph_heuristic: the ants' distance to the goal on the cluster graph: 'coarse' (over
            the graph of cluster regions, see :mod:`wmr_planner.aco_graph`), or obstacle-blind
            'octile' / 'euclidean'.
        graph_stall_iterations: on the cluster graph, stop after this many iterations without
            a shorter tour: there every ant's tour gets the corridor search, so the colony
            settles in fewer iterations than on the grid.
    """

    ants: int = 12
    max_iterations: int = 200
    alpha: float = 1.0
    beta: float = 3.0
    rho: float = 0.2
    tau_ratio: float = 30.0
    stall_iterations: int = 15
    heuristic: str = 'octile'
    local_search: bool = True
    max_grid_cells: int = 65_536
    cluster_size: int = 32
    graph_heuristic: str = 'coarse'
    graph_stall_iterations: int = 8

    def __post_init__(self) -> None:
        checks = [
            (self.ants >= 1, f'ants must be >= 1, got {self.ants}'),
            (self.max_iterations >= 1, f'max_iterations must be >= 1, got {self.max_iterations}'),
            (0.0 <= self.alpha <= 20.0, f'alpha must be in [0, 20], got {self.alpha}'),
            (0.0 <= self.beta <= 20.0, f'beta must be in [0, 20], got {self.beta}'),
            (0.0 < self.rho < 1.0, f'rho must be in (0, 1), got {self.rho}'),
            (self.tau_ratio >= 1.0, f'tau_ratio must be >= 1, got {self.tau_ratio}'),
            (self.stall_iterations >= 1,
             f'stall_iterations must be >= 1, got {self.stall_iterations}'),
            (self.graph_stall_iterations >= 1,
             f'graph_stall_iterations must be >= 1, got {self.graph_stall_iterations}'),
            (self.heuristic in HEURISTICS,
             f"heuristic must be one of {', '.join(HEURISTICS)}, got '{self.heuristic}'"),
            (self.max_grid_cells >= 0, f'max_grid_cells must be >= 0, got {self.max_grid_cells}'),
            (2 <= self.cluster_size <= 1024,
             f'cluster_size must be in 2..1024, got {self.cluster_size}'),
            (self.graph_heuristic in GRAPH_HEURISTICS,
             f"graph_heuristic must be one of {', '.join(GRAPH_HEURISTICS)}, "
             f"got '{self.graph_heuristic}'"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


# --- the colony ---------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _walk(free, width, height, start, goal, h, tau, alpha, beta, rng, stamp, ant_id,
          tour, work) -> int:
    """One ant's depth-first walk start -> goal into tour; returns its cell count (0 = stuck).

    Adds its steps to the work counter ``work[0]``."""
    weights = np.empty(8)
    tour[0] = start
    n = 1
    stamp[start] = ant_id
    while tour[n - 1] != goal:
        work[0] += 8
        c = tour[n - 1]
        cx, cy = c % width, c // width
        total = 0.0
        for k in range(8):
            weights[k] = 0.0
            if not can_step(free, width, height, cx, cy, DX[k], DY[k]):
                continue
            nxt = (cy + DY[k]) * width + cx + DX[k]
            if stamp[nxt] == ant_id:
                continue
            detour = max(COST[k] + h[nxt] - h[c], 0.0)
            weight = (1.0 / (1.0 + detour)) ** beta
            if alpha != 0.0:
                weight *= tau[nxt] ** alpha
            weights[k] = weight
            total += weight
        if total <= 0.0:
            n -= 1  # dead end: step back, the cell stays marked
            if n == 0:
                return 0
            continue
        chosen = roulette(weights, total, rng)
        nxt = (cy + DY[chosen]) * width + cx + DX[chosen]
        stamp[nxt] = ant_id
        tour[n] = nxt
        n += 1
    return n


@njit(cache=True, nogil=True)
def _colony_iteration(free, width, height, start, goal, h, tau, alpha, beta, ants,
                      local_search, rng, stamp, first_ant_id, tour, iteration_best,
                      best, prev, form, out, where, work, deadline):
    """All ants of one iteration; the shortest tour goes to iteration_best.

    Returns (length [cells] or inf, cell count, whether the clock passed ``deadline``: then
    the ants after the current one did not run)."""
    best_length = np.inf
    best_n = 0
    out_of_time = False
    for ant in range(ants):
        n = _walk(free, width, height, start, goal, h, tau, alpha, beta, rng, stamp,
                  first_ant_id + ant, tour, work)
        out_of_time = spend(work, 0, deadline)
        if n == 0:
            if out_of_time:
                break
            continue
        if local_search and not out_of_time:
            for _pass in range(3):
                before = n
                length_before = tour_length(tour, n, width)
                shortened = shorten(tour, n, free, width, height, best, prev, form, out,
                                     where, work, deadline)
                if shortened < 0:
                    out_of_time = True
                    break
                n = shortened
                if n == before and tour_length(tour, n, width) >= length_before - _EPS:
                    break
        length = tour_length(tour, n, width)
        if length < best_length - _EPS:
            best_length = length
            best_n = n
            for k in range(n):
                iteration_best[k] = tour[k]
        if out_of_time:
            break
    return best_length, best_n, out_of_time



def plan(grid: PlanningGrid, start: Cell, goal: Cell, *, params: AcoParams | None = None,
         seed: int = 0, budget: Budget | None = None, warm_start: Trail | None = None
         ) -> PlanResult:
    """Colony search from cell ``start`` to cell ``goal`` (both free and connected).

    On a map of more than ``params.max_grid_cells`` cells the colony walks the map's cluster
    graph (built once per map and kept with the grid; see :mod:`wmr_planner.aco_graph`),
    else the grid's cells. ``warm_start``: a :class:`~wmr_planner.pheromone.Trail` of an
    earlier colony to start from instead of uniform pheromone (ignored if it does not fit).

    Raises:
        NoValidPath: no ant reached the goal (start and goal not connected).
        PlannerTimedOut: the budget ran out before any ant reached the goal.
    """
    params = params or AcoParams()
    budget = budget or Budget()
    width, height = grid.width, grid.height
    if start == goal:
        return PlanResult(NAME, np.array([start]), 0.0, 0, budget.elapsed(), 'lower_bound',
                          np.zeros((height, width)), ())
    if grid.cells > params.max_grid_cells:
        graph = cluster_graph(grid, params.cluster_size, budget)
        return colony_plan(grid, graph, start, goal, params, seed, budget, NAME, warm_start)
    cells = width * height
    free = grid.free_mask
    start_index, goal_index = start[1] * width + start[0], goal[1] * width + goal[0]
    h = distance_to_goal(width, height, goal, params.heuristic)
    warm = warm_start is not None and warm_start.kind == 'cells' and warm_start.fits(grid)
    tau = warm_start.cell_values() if warm else np.ones(cells)
    rng = seed_state(seed)
    stamp = np.zeros(cells, dtype=np.int64)
    tour = np.empty(cells + 1, dtype=np.int64)
    iteration_best = np.empty(cells + 1, dtype=np.int64)
    best_tour = np.empty(0, dtype=np.int64)
    scratch = (np.empty(cells + 1), np.empty(cells + 1, dtype=np.int64),
               np.empty(cells + 1, dtype=np.int64), np.empty(2 * cells + 2, dtype=np.int64),
               np.full(cells, -1, dtype=np.int64))
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)  # the first check reads the clock
    progress = ColonyProgress(octile_distance(start, goal), params.stall_iterations,
                              grid.resolution)
    for iteration in range(params.max_iterations):
        if progress.stopped(budget.exhausted()):
            break
        length, n, out_of_time = _colony_iteration(
            free, width, height, start_index, goal_index, h, tau, params.alpha, params.beta,
            params.ants, params.local_search, rng, stamp, iteration * params.ants + 1,
            tour, iteration_best, *scratch, work, budget.deadline)
        if n == 0 and not progress.has_tour:
            raise NoValidPath(f'no ant of {params.ants} reached the goal: the goal is not '
                              'reachable from the start')
        if progress.record(length):
            best_tour = iteration_best[:n].copy()
        if iteration == 0 and not warm:
            tau[:] = 1.0 / (params.rho * progress.best_length)  # MMAS: start at tau_max
        update_pheromone(tau, params.rho, best_tour, len(best_tour), progress.best_length,
                         params.tau_ratio)
        if progress.finished(out_of_time):
            break
    if not progress.has_tour:
        raise progress.no_tour_error(budget)
    return PlanResult(NAME, grid.flat_to_cells(best_tour),
                      progress.best_length * grid.resolution, progress.iterations,
                      budget.elapsed(), progress.stop_reason,
                      tau.reshape(height, width).copy(), tuple(progress.history), 1,
                      Trail.of_cells(width, height, start_index, goal_index, tau))


if __name__ == '__main__':
    from wmr_planner.maps import THESIS_ROBOT_RADIUS, thesis_scenario

    scenario = thesis_scenario()
    planning_grid = PlanningGrid(scenario.occupancy, robot_radius=THESIS_ROBOT_RADIUS)
    result = plan(planning_grid, planning_grid.world_to_cell(*scenario.start),
                  planning_grid.world_to_cell(*scenario.goal), seed=1)
    print(f'ACO: {result.length:.4f} m in {len(result.cells)} cells, {result.iterations} '
          f'iterations ({result.stop_reason}), {result.planning_time * 1e3:.2f} ms')
