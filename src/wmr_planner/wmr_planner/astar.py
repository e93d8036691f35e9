"""A*: exact shortest 8-connected grid path, the optimality reference for the ACO planners.

Octile heuristic (admissible and consistent for moves of cost 1 and sqrt(2)), diagonal moves
only when both orthogonal neighbours are free (no corner cutting), as in :mod:`grid`. Ties on
f are broken towards the goal (smaller h), which does not change the optimal length.

    python -m wmr_planner.astar   # plans on the default thesis scenario and prints the path
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import MOTIONS, Cell, PlanningGrid, octile_distance
from wmr_planner.result import Budget, PlanResult

__all__ = ['AstarParams', 'plan']

NAME = 'astar'
_CHECK_EVERY = 256  # expansions between budget checks


@dataclass(frozen=True)
class AstarParams:
    """max_iterations: most node expansions before giving up (None = no limit)."""

    max_iterations: int | None = None


def plan(grid: PlanningGrid, start: Cell, goal: Cell, *, params: AstarParams | None = None,
         seed: int = 0, budget: Budget | None = None) -> PlanResult:
    """Shortest path from cell ``start`` to cell ``goal`` (both free); ``seed`` is unused.

    Raises:
        NoValidPath: the goal is unreachable or ``max_iterations`` expansions were used up.
        PlannerTimedOut: the budget ran out first.
    """
    params = params or AstarParams()
    budget = budget or Budget()
    width, height = grid.width, grid.height
    free = grid.free_mask.tolist()
    start_index, goal_index = start[1] * width + start[0], goal[1] * width + goal[0]
    g_cost = {start_index: 0.0}
    parent = {start_index: -1}
    closed = bytearray(width * height)
    motions = [(int(dx), int(dy), float(cost)) for dx, dy, cost in MOTIONS]
    open_heap = [(octile_distance(start, goal), 0.0, start_index)]
    expansions = 0
    limit = params.max_iterations
    while open_heap:
        _f, h, index = heapq.heappop(open_heap)
        if closed[index]:
            continue
        closed[index] = 1
        if index == goal_index:
            return _result(grid, parent, goal_index, g_cost[goal_index], expansions, budget)
        expansions += 1
        if limit is not None and expansions > limit:
            raise NoValidPath(f'A* used its max_iterations={limit} expansions without '
                              'reaching the goal')
        if expansions % _CHECK_EVERY == 0:
            reason = budget.exhausted()
            if reason:
                raise PlannerTimedOut(f'A* {_REASON[reason]} after {expansions} expansions '
                                      f'({budget.elapsed():.3f} s) before reaching the goal')
        ix, iy = index % width, index // width
        g = g_cost[index]
        for dx, dy, cost in motions:
            nx, ny = ix + dx, iy + dy
            if not (0 <= nx < width and 0 <= ny < height):
                continue
            neighbour = ny * width + nx
            if closed[neighbour] or not free[neighbour]:
                continue
            if dx and dy and not (free[iy * width + nx] and free[ny * width + ix]):
                continue  # no corner cutting
            tentative = g + cost
            if tentative < g_cost.get(neighbour, math.inf):
                g_cost[neighbour] = tentative
                parent[neighbour] = index
                h = octile_distance((nx, ny), goal)
                heapq.heappush(open_heap, (tentative + h, h, neighbour))
    raise NoValidPath(f'A* exhausted the reachable cells ({expansions} expansions): '
                      'the goal is not reachable from the start')


_REASON = {'time_limit': 'ran out of time', 'stopped': 'was stopped'}


def _result(grid: PlanningGrid, parent: dict[int, int], goal_index: int, length_cells: float,
            expansions: int, budget: Budget) -> PlanResult:
    path = []
    index = goal_index
    while index != -1:
        path.append((index % grid.width, index // grid.width))
        index = parent[index]
    cells = np.array(path[::-1], dtype=np.int64)
    return PlanResult(NAME, cells, length_cells * grid.resolution, expansions,
                      budget.elapsed(), 'goal')


if __name__ == '__main__':
    from wmr_planner.maps import THESIS_ROBOT_RADIUS, thesis_scenario

    scenario = thesis_scenario()
    planning_grid = PlanningGrid(scenario.occupancy, robot_radius=THESIS_ROBOT_RADIUS)
    result = plan(planning_grid, planning_grid.world_to_cell(*scenario.start),
                  planning_grid.world_to_cell(*scenario.goal))
    print(f'A*: {result.length:.4f} m in {len(result.cells)} cells, '
          f'{result.iterations} expansions, {result.planning_time * 1e3:.2f} ms')
