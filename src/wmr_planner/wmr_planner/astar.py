"""A*: exact shortest 8-connected grid path, the optimality reference for the ACO planners.

Octile heuristic (admissible and consistent for moves of cost 1 and sqrt(2)), diagonal moves
only when both orthogonal neighbours are free (no corner cutting), as in :mod:`grid`. Ties on
f are broken towards the goal (smaller h), then by the smaller cell index, which does not
change the optimal length.

The search is a numba kernel over arrays (cost so far, parent, state per cell; a binary heap
of (f, h, cell) for the open list, with lazy deletion): 13 bytes per map cell and 32 per open
entry, allocated per request but only the state zeroed, so the memory a request touches (and
its set-up time) grows with the cells it reaches, not with the map. It runs in slices
(:data:`~wmr_planner.result.SLICE`) so the budget's stop callable is polled, and stops at the
deadline.

    python -m wmr_planner.astar   # plans on the default thesis scenario and prints the path
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_planner.colony import COST, DX, DY, can_step
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import Cell, PlanningGrid, octile_distance
from wmr_planner.result import CLOCK_EVERY, Budget, PlanResult, spend
from wmr_planner.search import HEAP_ENTRY, heap_pop, heap_push, octile_to

__all__ = ['AstarParams', 'plan']

NAME = 'astar'

# kernel states
_SEARCHING, _FOUND, _EXHAUSTED, _LIMIT = 0, 1, 2, 3
# cell states
_OPEN, _CLOSED = 1, 2


@dataclass(frozen=True)
class AstarParams:
    """max_iterations: most node expansions before giving up (None = no limit)."""

    max_iterations: int | None = None


@njit(cache=True, nogil=True)
def _search(free, width, height, goal, g_cost, parent, state, heap, size, expansions, limit,
            slice_end, work):
    """Expand until the goal is popped, the open list empties, ``limit`` expansions (-1: no
    limit) are used, or the slice ends. ``state`` per cell: 0 unseen (``g_cost`` and
    ``parent`` undefined), _OPEN, _CLOSED. Returns (state, heap, size, expansions)."""
    gx, gy = goal % width, goal // width
    while size > 0:
        index = heap_pop(heap, size)
        size -= 1
        if state[index] == _CLOSED:
            continue
        state[index] = _CLOSED
        if index == goal:
            return _FOUND, heap, size, expansions
        expansions += 1
        if limit >= 0 and expansions > limit:
            return _LIMIT, heap, size, expansions
        ix, iy = index % width, index // width
        g = g_cost[index]
        for k in range(8):
            if not can_step(free, width, height, ix, iy, DX[k], DY[k]):
                continue
            nx, ny = ix + DX[k], iy + DY[k]
            neighbour = ny * width + nx
            seen = state[neighbour]
            if seen == _CLOSED:
                continue
            tentative = g + COST[k]
            if seen == 0 or tentative < g_cost[neighbour]:
                g_cost[neighbour] = tentative
                parent[neighbour] = index
                state[neighbour] = _OPEN
                h = octile_to(nx, ny, gx, gy)
                heap, size = heap_push(heap, size, tentative + h, h, neighbour)
        if spend(work, 32, slice_end):  # a clock read every 8192 expansions (~5-10 ms)
            return _SEARCHING, heap, size, expansions
    return _EXHAUSTED, heap, size, expansions


@njit(cache=True, nogil=True)
def _trace(parent, start, goal, width):
    """Cells (n, 2) as (ix, iy) from ``start`` to ``goal`` along ``parent``."""
    n = 1
    index = goal
    while index != start:
        index = parent[index]
        n += 1
    cells = np.empty((n, 2), dtype=np.int64)
    index = goal
    for k in range(n - 1, -1, -1):
        cells[k, 0], cells[k, 1] = index % width, index // width
        if k > 0:
            index = parent[index]
    return cells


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
    start_index, goal_index = start[1] * width + start[0], goal[1] * width + goal[0]
    # only ``state`` is initialised (zeros: the operating system hands out zeroed pages as they
    # are first touched), so a request costs the cells it reaches, not the map's size
    g_cost = np.empty(width * height)
    parent = np.empty(width * height, dtype=np.int32)
    cell_state = np.zeros(width * height, dtype=np.uint8)
    g_cost[start_index] = 0.0
    cell_state[start_index] = _OPEN
    heap, size = heap_push(np.empty(HEAP_ENTRY * 1024), 0, octile_distance(start, goal),
                       octile_distance(start, goal), start_index)
    expansions = 0
    limit = -1 if params.max_iterations is None else params.max_iterations
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    state = _SEARCHING
    while state == _SEARCHING:
        reason = budget.exhausted()
        if reason:
            raise PlannerTimedOut(f'A* {_REASON[reason]} after {expansions} expansions '
                                  f'({budget.elapsed():.3f} s) before reaching the goal')
        state, heap, size, expansions = _search(
            grid.free_mask, width, height, goal_index, g_cost, parent, cell_state, heap, size,
            expansions, limit, budget.slice_end(), work)
    if state == _LIMIT:
        raise NoValidPath(f'A* used its max_iterations={limit} expansions without '
                          'reaching the goal')
    if state == _EXHAUSTED:
        raise NoValidPath(f'A* exhausted the reachable cells ({expansions} expansions): '
                          'the goal is not reachable from the start')
    cells = _trace(parent, start_index, goal_index, width)
    return PlanResult(NAME, cells, g_cost[goal_index] * grid.resolution, expansions,
                      budget.elapsed(), 'goal')


_REASON = {'time_limit': 'ran out of time', 'stopped': 'was stopped'}


if __name__ == '__main__':
    from wmr_planner.maps import THESIS_ROBOT_RADIUS, thesis_scenario

    scenario = thesis_scenario()
    planning_grid = PlanningGrid(scenario.occupancy, robot_radius=THESIS_ROBOT_RADIUS)
    result = plan(planning_grid, planning_grid.world_to_cell(*scenario.start),
                  planning_grid.world_to_cell(*scenario.goal))
    print(f'A*: {result.length:.4f} m in {len(result.cells)} cells, '
          f'{result.iterations} expansions, {result.planning_time * 1e3:.2f} ms')
