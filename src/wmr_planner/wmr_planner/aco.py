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

from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import MOTIONS, SQRT2, Cell, PlanningGrid, octile_distance
from wmr_planner.result import CLOCK_EVERY, Budget, PlanResult, spend

__all__ = ['AcoParams', 'HEURISTICS', 'plan']

NAME = 'aco'
HEURISTICS = ('octile', 'euclidean')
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
            (self.heuristic in HEURISTICS,
             f"heuristic must be one of {', '.join(HEURISTICS)}, got '{self.heuristic}'"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


# --- random numbers: xorshift64* (Vigna 2016), explicit state, identical in every thread ---

@njit(cache=True, nogil=True)
def _uniform(state: np.ndarray) -> float:
    """Next float in [0, 1) from the uint64 state array (advanced in place)."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def _roulette(weights: np.ndarray, total: float, rng: np.ndarray) -> int:
    """Index k drawn with probability weights[k] / total (weights >= 0, total their sum > 0)."""
    pick = _uniform(rng) * total
    chosen = -1
    for k in range(weights.size):
        if weights[k] > 0.0:
            chosen = k
            pick -= weights[k]
            if pick < 0.0:
                break
    return chosen


def seed_state(seed: int) -> np.ndarray:
    """A non-zero xorshift state from any integer seed (numpy's SeedSequence hashing)."""
    state = np.random.SeedSequence(int(seed)).generate_state(1, dtype=np.uint64)
    if state[0] == 0:
        state[0] = np.uint64(0x9E3779B97F4A7C15)
    return state


def distance_to_goal(width: int, height: int, goal: Cell, heuristic: str) -> np.ndarray:
    """Flat [cells] obstacle-unaware distance from every cell to the goal."""
    ix, iy = np.meshgrid(np.arange(width), np.arange(height))
    dx, dy = np.abs(ix - goal[0]), np.abs(iy - goal[1])
    if heuristic == 'euclidean':
        return np.hypot(dx, dy).ravel().astype(np.float64)
    return (np.maximum(dx, dy) + (SQRT2 - 1.0) * np.minimum(dx, dy)).ravel().astype(np.float64)


# --- grid helpers shared with aco_thesis -------------------------------------------------

# grid.MOTIONS as contiguous columns for the kernels (same order, so a seed's plan is fixed)
_DX = np.ascontiguousarray(MOTIONS[:, 0], dtype=np.int64)
_DY = np.ascontiguousarray(MOTIONS[:, 1], dtype=np.int64)
_COST = np.ascontiguousarray(MOTIONS[:, 2], dtype=np.float64)


@njit(cache=True, nogil=True)
def _can_step(free, width, height, ix, iy, dx, dy) -> bool:
    """Move (dx, dy) from (ix, iy) stays in the map, lands on a free cell, cuts no corner."""
    nx, ny = ix + dx, iy + dy
    if nx < 0 or nx >= width or ny < 0 or ny >= height or not free[ny * width + nx]:
        return False
    if dx != 0 and dy != 0:
        return bool(free[iy * width + nx]) and bool(free[ny * width + ix])
    return True


@njit(cache=True, nogil=True)
def _tour_length(tour, n, width) -> float:
    """[cells] length of the first n cells of a tour of flat indices."""
    length = 0.0
    for k in range(1, n):
        a, b = tour[k - 1], tour[k]
        if abs(a % width - b % width) + abs(a // width - b // width) == 2:
            length += SQRT2
        else:
            length += 1.0
    return length


# --- local search: octile segments over the tour, by dynamic programming -----------------

@njit(cache=True, nogil=True)
def _segment_step(k, major, minor, form) -> bool:
    """Whether step k of an octile segment with ``minor`` diagonals in ``major`` steps is
    diagonal: form 0 diagonals first, 1 straights first, 2 Bresenham (spread evenly)."""
    if form == 0:
        return k < minor
    if form == 1:
        return k >= major - minor
    return (2 * (k + 1) * minor + major) // (2 * major) > (2 * k * minor + major) // (2 * major)


@njit(cache=True, nogil=True)
def _segment_is_free(free, width, height, a, b, form) -> bool:
    ax, ay, bx, by = a % width, a // width, b % width, b // width
    sx, sy = (1 if bx > ax else -1 if bx < ax else 0), (1 if by > ay else -1 if by < ay else 0)
    adx, ady = abs(bx - ax), abs(by - ay)
    major, minor = max(adx, ady), min(adx, ady)
    x_major = adx >= ady
    x, y = ax, ay
    for k in range(major):
        if _segment_step(k, major, minor, form):
            dx, dy = sx, sy
        elif x_major:
            dx, dy = sx, 0
        else:
            dx, dy = 0, sy
        if not _can_step(free, width, height, x, y, dx, dy):
            return False
        x += dx
        y += dy
    return True


@njit(cache=True, nogil=True)
def _segment_emit(width, a, b, form, out, m) -> int:
    """Append the cells of segment a -> b (without a) to out[m:]; return the new count."""
    ax, ay, bx, by = a % width, a // width, b % width, b // width
    sx, sy = (1 if bx > ax else -1 if bx < ax else 0), (1 if by > ay else -1 if by < ay else 0)
    adx, ady = abs(bx - ax), abs(by - ay)
    major, minor = max(adx, ady), min(adx, ady)
    x_major = adx >= ady
    x, y = ax, ay
    for k in range(major):
        if _segment_step(k, major, minor, form):
            x += sx
            y += sy
        elif x_major:
            x += sx
        else:
            y += sy
        out[m] = y * width + x
        m += 1
    return m


@njit(cache=True, nogil=True)
def _octile(a, b, width) -> float:
    adx, ady = abs(a % width - b % width), abs(a // width - b // width)
    return max(adx, ady) + (SQRT2 - 1.0) * min(adx, ady)


@njit(cache=True, nogil=True)
def _remove_loops(tour, n, where) -> int:
    """Cut every loop out of tour[:n] in place (``where`` is scratch, one slot per cell)."""
    m = 0
    for k in range(n):
        cell = tour[k]
        p = where[cell]
        if 0 <= p < m and tour[p] == cell:
            m = p + 1
        else:
            tour[m] = cell
            where[cell] = m
            m += 1
    return m


@njit(cache=True, nogil=True)
def _shorten(tour, n, free, width, height, best, prev, form, out, where, work,
             deadline) -> int:
    """Shortest path through tour[:n] using octile segments between its cells; in place.

    Returns the new cell count, or -1 (tour untouched) when the clock passes ``deadline``."""
    best[0] = 0.0
    prev[0] = -1
    for j in range(1, n):
        best[j] = best[j - 1] + _octile(tour[j - 1], tour[j], width)
        prev[j] = j - 1
        form[j] = -1
        units = j
        for i in range(j - 1):
            d = _octile(tour[i], tour[j], width)
            if best[i] + d >= best[j] - _EPS:
                continue
            for f in range(3):
                units += int(d) + 1  # a segment check walks at most d cells
                if _segment_is_free(free, width, height, tour[i], tour[j], f):
                    best[j] = best[i] + d
                    prev[j] = i
                    form[j] = f
                    break
        if spend(work, units, deadline):
            return -1
    # walk back to collect the chosen breakpoints, then emit forwards
    count = 0
    j = n - 1
    while j >= 0:
        best[count] = j  # reuse as a breakpoint stack (indices are exact in float64)
        count += 1
        j = prev[j]
    m = 1
    out[0] = tour[0]
    for k in range(count - 1, 0, -1):
        i, j = int(best[k]), int(best[k - 1])
        if form[j] < 0:
            out[m] = tour[j]
            m += 1
        else:
            m = _segment_emit(width, tour[i], tour[j], form[j], out, m)
    m = _remove_loops(out, m, where)
    for k in range(m):
        tour[k] = out[k]
    return m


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
            if not _can_step(free, width, height, cx, cy, _DX[k], _DY[k]):
                continue
            nxt = (cy + _DY[k]) * width + cx + _DX[k]
            if stamp[nxt] == ant_id:
                continue
            detour = max(_COST[k] + h[nxt] - h[c], 0.0)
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
        chosen = _roulette(weights, total, rng)
        nxt = (cy + _DY[chosen]) * width + cx + _DX[chosen]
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
                length_before = _tour_length(tour, n, width)
                shortened = _shorten(tour, n, free, width, height, best, prev, form, out,
                                     where, work, deadline)
                if shortened < 0:
                    out_of_time = True
                    break
                n = shortened
                if n == before and _tour_length(tour, n, width) >= length_before - _EPS:
                    break
        length = _tour_length(tour, n, width)
        if length < best_length - _EPS:
            best_length = length
            best_n = n
            for k in range(n):
                iteration_best[k] = tour[k]
        if out_of_time:
            break
    return best_length, best_n, out_of_time


@njit(cache=True, nogil=True)
def _update_pheromone(tau, rho, tour, n, length, tau_ratio):
    """Eq. 3.32 evaporation, eq. 3.33 deposit 1/L on the best tour, MMAS clamping."""
    tau_max = 1.0 / (rho * length)
    tau_min = tau_max / tau_ratio
    for k in range(tau.size):
        tau[k] *= 1.0 - rho
    deposit = 1.0 / length
    for k in range(n):
        tau[tour[k]] += deposit
    for k in range(tau.size):
        if tau[k] > tau_max:
            tau[k] = tau_max
        elif tau[k] < tau_min:
            tau[k] = tau_min


def plan(grid: PlanningGrid, start: Cell, goal: Cell, *, params: AcoParams | None = None,
         seed: int = 0, budget: Budget | None = None) -> PlanResult:
    """Colony search from cell ``start`` to cell ``goal`` (both free and connected).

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
    cells = width * height
    free = grid.free_mask
    start_index, goal_index = start[1] * width + start[0], goal[1] * width + goal[0]
    h = distance_to_goal(width, height, goal, params.heuristic)
    tau = np.ones(cells)
    rng = seed_state(seed)
    stamp = np.zeros(cells, dtype=np.int64)
    tour = np.empty(cells + 1, dtype=np.int64)
    iteration_best = np.empty(cells + 1, dtype=np.int64)
    best_tour = np.empty(0, dtype=np.int64)
    scratch = (np.empty(cells + 1), np.empty(cells + 1, dtype=np.int64),
               np.empty(cells + 1, dtype=np.int64), np.empty(2 * cells + 2, dtype=np.int64),
               np.full(cells, -1, dtype=np.int64))
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)  # the first check reads the clock
    lower_bound = octile_distance(start, goal)
    best_length = np.inf
    history: list[float] = []
    stall = 0
    stop_reason = 'max_iterations'
    iterations = 0
    for iteration in range(params.max_iterations):
        reason = budget.exhausted()
        if reason:
            stop_reason = reason
            break
        length, n, out_of_time = _colony_iteration(
            free, width, height, start_index, goal_index, h, tau, params.alpha, params.beta,
            params.ants, params.local_search, rng, stamp, iteration * params.ants + 1,
            tour, iteration_best, *scratch, work, budget.deadline)
        iterations += 1
        if n == 0 and not np.isfinite(best_length):
            raise NoValidPath(f'no ant of {params.ants} reached the goal: the goal is not '
                              'reachable from the start')
        if length < best_length - _EPS:
            best_length = length
            best_tour = iteration_best[:n].copy()
            stall = 0
        else:
            stall += 1
        if iteration == 0:
            tau[:] = 1.0 / (params.rho * best_length)  # MMAS: start at tau_max
        _update_pheromone(tau, params.rho, best_tour, len(best_tour), best_length,
                          params.tau_ratio)
        history.append(best_length * grid.resolution)
        if best_length <= lower_bound + _EPS:
            stop_reason = 'lower_bound'
            break
        if stall >= params.stall_iterations:
            stop_reason = 'converged'
            break
        if out_of_time:
            stop_reason = 'time_limit'
            break
    if not np.isfinite(best_length):
        raise PlannerTimedOut(f'ACO {stop_reason.replace("_", " ")} after {iterations} '
                              f'iterations ({budget.elapsed():.3f} s) before any ant reached '
                              'the goal')
    return PlanResult(NAME, grid.flat_to_cells(best_tour), best_length * grid.resolution,
                      iterations, budget.elapsed(), stop_reason,
                      tau.reshape(height, width).copy(), tuple(history))


if __name__ == '__main__':
    from wmr_planner.config import DEFAULT_ROBOT_RADIUS
    from wmr_planner.maps import thesis_scenario

    scenario = thesis_scenario()
    planning_grid = PlanningGrid(scenario.occupancy, robot_radius=DEFAULT_ROBOT_RADIUS)
    result = plan(planning_grid, planning_grid.world_to_cell(*scenario.start),
                  planning_grid.world_to_cell(*scenario.goal), seed=1)
    print(f'ACO: {result.length:.4f} m in {len(result.cells)} cells, {result.iterations} '
          f'iterations ({result.stop_reason}), {result.planning_time * 1e3:.2f} ms')
