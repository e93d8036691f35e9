"""A*: exact shortest 8-connected grid path, the optimality reference for the ACO planners.

Octile heuristic (admissible and consistent for moves of cost 1 and sqrt(2)), diagonal moves
only when both orthogonal neighbours are free (no corner cutting), as in :mod:`grid`. Ties on
f are broken towards the goal (smaller h), then by the smaller cell index, which does not
change the optimal length.

The open list holds *jump points* only (jump point search: Harabor and Grastien, "Online Graph
Pruning for Pathfinding on Grid Maps", AAAI 2011, with the no-corner-cutting pruning of their
"Improving Jump Point Search", ICAPS 2014). On a grid where every move costs its length, many
optimal paths are symmetric (the same moves in another order); JPS keeps one, "diagonal moves
first": from an expanded cell it scans straight and diagonal lines without queuing the cells
it passes, and stops only where a path must turn (a *forced* neighbour: a cell beside the line
whose diagonal shortcut an obstacle blocks) or at the goal. The path found is an exact
8-connected optimum, as plain A*'s; it expands 1-3 orders of magnitude fewer cells on open
maps (Nav2's warehouse: about a thousand jump points where A* expands 10^5-10^6 cells).

The straight scans are looked up, not walked (JPS+, from the 2014 paper): for every cell and
each of the four straight directions the map gives how far the next jump point or the wall is
(:func:`jump_distances`, built once per map in O(cells), 8 bytes per cell; 2 more with int32
distances on maps over 32767 cells a side). Only the goal, which changes per request, is
checked along each line. A diagonal scan then costs O(its length), where walking every
straight line from every diagonal cell costs O(area) in an open hall.

The search is a numba kernel over arrays (cost so far, parent, state per cell; a binary heap
of (f, h, cell) for the open list, with lazy deletion): 13 bytes per map cell and 32 per open
entry, allocated per request but only the state zeroed, so the memory a request touches grows
with the cells it reaches, not with the map. It runs in slices
(:data:`~wmr_planner.result.SLICE`) so the budget's stop callable is polled, and a line scan
stops at the deadline.

    python -m wmr_planner.astar   # plans on the default thesis scenario and prints the path
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_planner.colony import DX, DY
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import Cell, PlanningGrid, octile_distance
from wmr_planner.result import CLOCK_EVERY, Budget, PlanResult, spend
from wmr_planner.search import HEAP_ENTRY, heap_pop, heap_push, octile_to

__all__ = ['STRAIGHT', 'AstarParams', 'jump_distances', 'plan']

NAME = 'astar'

# kernel states
_SEARCHING, _FOUND, _EXHAUSTED, _LIMIT, _DEADLINE = 0, 1, 2, 3, 4
# cell states
_OPEN, _CLOSED = 1, 2
# a line scan that ran past the deadline
_PAST_DEADLINE = -2


@dataclass(frozen=True)
class AstarParams:
    """max_iterations: most jump points expanded before giving up (None = no limit)."""

    max_iterations: int | None = None


@njit(cache=True, nogil=True, inline='always')
def _is_free(free, width, height, x, y) -> bool:
    return 0 <= x < width and 0 <= y < height and free[y * width + x] != 0


@njit(cache=True, nogil=True)
def _forced_side(free, width, height, x, y, dx, dy, side) -> bool:
    """Moving straight by (dx, dy) into (x, y): the cell beside it on ``side`` (+1 or -1 across
    the move) is free while the cell beside the one behind is not, so no diagonal from behind
    reaches it: it is a forced neighbour, reached from here. (:func:`_sweep` makes the same
    test on whole rows, unrolled.)"""
    if dx != 0:
        return (_is_free(free, width, height, x, y + side)
                and not _is_free(free, width, height, x - dx, y + side))
    return (_is_free(free, width, height, x + side, y)
            and not _is_free(free, width, height, x + side, y - dy))


# the four straight directions of a jump distance table, in its row order
STRAIGHT = ((1, 0), (-1, 0), (0, 1), (0, -1))


@njit(cache=True, nogil=True)
def _sweep(free, width, height, direction, dx, dy, table, line, slice_end, work) -> int:
    """Fill ``table[direction]`` for the lines (rows) from ``line`` until the slice ends;
    returns the next line. table[c] = k > 0: moving (dx, dy) from cell c, the k-th cell is the
    first jump point (a forced neighbour, :func:`_forced_side`); k <= 0: -k free cells,
    then a blocked cell or the edge, no jump point. Each cell's value is its next cell's plus
    one, so a row is swept against the direction (x) or the rows are taken in the order their
    next rows are done (y)."""
    out = table[direction]
    while line < height:
        y = line if dy <= 0 else height - 1 - line  # (x) any order; (y) row y + dy is done
        row = y * width
        if dx != 0:
            for step in range(width):
                x = width - 1 - step if dx > 0 else step
                nx = x + dx
                if nx < 0 or nx >= width or free[row + nx] == 0:
                    out[row + x] = 0
                    continue
                # entering nx along the row: a side cell free beside nx but blocked beside x
                forced = False
                if y + 1 < height:
                    forced = free[row + width + nx] != 0 and free[row + width + x] == 0
                if not forced and y > 0:
                    forced = free[row - width + nx] != 0 and free[row - width + x] == 0
                if forced:
                    out[row + x] = 1
                else:
                    ahead = out[row + nx]
                    out[row + x] = ahead + 1 if ahead > 0 else ahead - 1
        else:
            ny = y + dy
            next_row = ny * width
            inside = 0 <= ny < height
            for x in range(width):
                if not inside or free[next_row + x] == 0:
                    out[row + x] = 0
                    continue
                forced = False
                if x + 1 < width:
                    forced = free[next_row + x + 1] != 0 and free[row + x + 1] == 0
                if not forced and x > 0:
                    forced = free[next_row + x - 1] != 0 and free[row + x - 1] == 0
                if forced:
                    out[row + x] = 1
                else:
                    ahead = out[next_row + x]
                    out[row + x] = ahead + 1 if ahead > 0 else ahead - 1
        line += 1
        if spend(work, width, slice_end):
            return line
    return line


def jump_distances(grid: PlanningGrid, budget: Budget | None = None) -> np.ndarray:
    """(4, cells) per straight direction of :data:`STRAIGHT` and cell, the distance to the next
    jump point (> 0) or minus the free run to the wall (<= 0); built once per grid (kept with
    it) in slices under ``budget``.

    Raises:
        PlannerTimedOut: ``budget`` ran out (nothing is kept; the next call starts again).
    """
    return grid.derived('jump_distances', lambda: _build_jump_distances(grid, budget or Budget()),
                        budget)


def _build_jump_distances(grid: PlanningGrid, budget: Budget) -> np.ndarray:
    width, height = grid.width, grid.height
    kind = np.int16 if max(width, height) < np.iinfo(np.int16).max else np.int32
    table = np.empty((len(STRAIGHT), width * height), dtype=kind)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    for direction, (dx, dy) in enumerate(STRAIGHT):
        line = 0
        while line < height:
            line = _sweep(grid.free_mask, width, height, direction, dx, dy, table, line,
                          budget.slice_end(), work)
            budget.check('finding the jump points of the map')
    table.setflags(write=False)
    return table


@njit(cache=True, nogil=True)
def _jump_straight(table, width, x, y, dx, dy, goal) -> int:
    """From (x, y) along the straight direction (dx, dy): the first jump point (the goal, or a
    cell with a forced neighbour), or -1 where a blocked cell or the map's edge comes first."""
    direction = (0 if dx > 0 else 1) if dx != 0 else (2 if dy > 0 else 3)
    ahead = table[direction, y * width + x]
    reach = ahead if ahead > 0 else -ahead  # cells that may be entered along the line
    gx, gy = goal % width, goal // width
    if dx != 0:
        if gy == y and 0 < (gx - x) * dx <= reach:
            return goal
    elif gx == x and 0 < (gy - y) * dy <= reach:
        return goal
    if ahead > 0:
        return (y + dy * ahead) * width + x + dx * ahead
    return -1


@njit(cache=True, nogil=True)
def _jump_diagonal(free, table, width, height, x, y, dx, dy, goal, work, deadline) -> int:
    """From (x, y) along the diagonal (dx, dy): the first cell that is the goal or from which a
    straight scan along (dx, 0) or (0, dy) finds a jump point; -1 where the diagonal is blocked
    (a diagonal step needs its two orthogonal cells free), _PAST_DEADLINE."""
    while True:
        if not (_is_free(free, width, height, x + dx, y)
                and _is_free(free, width, height, x, y + dy)
                and _is_free(free, width, height, x + dx, y + dy)):
            return -1
        x += dx
        y += dy
        index = y * width + x
        if (index == goal or _jump_straight(table, width, x, y, dx, 0, goal) >= 0
                or _jump_straight(table, width, x, y, 0, dy, goal) >= 0):
            return index
        if spend(work, 8, deadline):  # two table reads, three cell tests: ~30 ns
            return _PAST_DEADLINE


@njit(cache=True, nogil=True)
def _sign(value) -> int:
    return (value > 0) - (value < 0)


@njit(cache=True, nogil=True)
def _successor_directions(free, width, height, x, y, px, py, directions) -> int:
    """Into ``directions`` (8, 2), the directions worth scanning from (x, y) reached from
    (px, py) (JPS pruning; the start, with px < 0, scans all 8); returns their count."""
    if px < 0:
        for k in range(8):
            directions[k, 0], directions[k, 1] = DX[k], DY[k]
        return 8
    dx, dy = _sign(x - px), _sign(y - py)
    if dx != 0 and dy != 0:  # diagonal: its two straight parts and itself, no forced ones
        directions[0, 0], directions[0, 1] = dx, 0
        directions[1, 0], directions[1, 1] = 0, dy
        directions[2, 0], directions[2, 1] = dx, dy
        return 3
    directions[0, 0], directions[0, 1] = dx, dy
    n = 1
    for side in (1, -1):
        # the side cell and the diagonal forward past it, when the corner behind is blocked
        if _forced_side(free, width, height, x, y, dx, dy, side):
            directions[n, 0], directions[n, 1] = (0, side) if dx != 0 else (side, 0)
            directions[n + 1, 0], directions[n + 1, 1] = (dx, side) if dx != 0 else (side, dy)
            n += 2
    return n


@njit(cache=True, nogil=True)
def _search(free, table, width, height, goal, g_cost, parent, state, heap, size, expansions,
            limit, slice_end, deadline, work):
    """Expand jump points until the goal is popped, the open list empties, ``limit``
    expansions (-1: no limit) are used, the slice ends, or a line scan passes ``deadline``.
    ``state`` per cell: 0 unseen (``g_cost`` and ``parent`` undefined), _OPEN, _CLOSED; the
    start's parent is -1. Returns (state, heap, size, expansions)."""
    gx, gy = goal % width, goal // width
    directions = np.empty((8, 2), dtype=np.int64)  # scratch of _successor_directions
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
        came_from = parent[index]
        px, py = (-1, -1) if came_from < 0 else (came_from % width, came_from // width)
        g = g_cost[index]
        for k in range(_successor_directions(free, width, height, ix, iy, px, py,
                                             directions)):
            dx, dy = directions[k, 0], directions[k, 1]
            if dx != 0 and dy != 0:
                found = _jump_diagonal(free, table, width, height, ix, iy, dx, dy, goal, work,
                                       deadline)
            else:
                found = _jump_straight(table, width, ix, iy, dx, dy, goal)
            if found == _PAST_DEADLINE:
                return _DEADLINE, heap, size, expansions
            if found < 0 or state[found] == _CLOSED:
                continue
            nx, ny = found % width, found // width
            tentative = g + octile_to(ix, iy, nx, ny)
            if state[found] == 0 or tentative < g_cost[found]:
                g_cost[found] = tentative
                parent[found] = index
                state[found] = _OPEN
                h = octile_to(nx, ny, gx, gy)
                heap, size = heap_push(heap, size, tentative + h, h, found)
        # an expansion is up to eight line scans and heap pushes (~1-10 us): a clock read
        # every ~256 of them
        if spend(work, 1024, slice_end):
            return _SEARCHING, heap, size, expansions
    return _EXHAUSTED, heap, size, expansions


@njit(cache=True, nogil=True)
def _trace(parent, start, goal, width):
    """Cells (n, 2) as (ix, iy) from ``start`` to ``goal``: the jump points along ``parent``
    and the cells of the straight or diagonal line between each two."""
    n = 1
    index = goal
    while index != start:
        up = parent[index]
        n += max(abs(index % width - up % width), abs(index // width - up // width))
        index = up
    cells = np.empty((n, 2), dtype=np.int64)
    k = n - 1
    index = goal
    cells[k, 0], cells[k, 1] = index % width, index // width
    while index != start:
        up = parent[index]
        x, y = index % width, index // width
        dx, dy = _sign(up % width - x), _sign(up // width - y)
        while x != up % width or y != up // width:
            x += dx
            y += dy
            k -= 1
            cells[k, 0], cells[k, 1] = x, y
        index = up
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
    table = jump_distances(grid, budget)
    width, height = grid.width, grid.height
    start_index, goal_index = start[1] * width + start[0], goal[1] * width + goal[0]
    # only ``state`` is initialised (zeros: the operating system hands out zeroed pages as they
    # are first touched), so a request costs the cells it reaches, not the map's size
    g_cost = np.empty(width * height)
    parent = np.empty(width * height, dtype=np.int32)
    cell_state = np.zeros(width * height, dtype=np.uint8)
    g_cost[start_index] = 0.0
    parent[start_index] = -1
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
            grid.free_mask, table, width, height, goal_index, g_cost, parent, cell_state, heap,
            size, expansions, limit, budget.slice_end(), budget.deadline, work)
    if state == _DEADLINE:
        raise PlannerTimedOut(f"A* {_REASON['time_limit']} after {expansions} expansions "
                              f'({budget.elapsed():.3f} s) before reaching the goal')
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
