"""Kernels every ant colony of wmr_planner shares (numba, no ROS import).

* a seeded xorshift64* generator and the roulette wheel, so a seed gives the same colony on
  every machine and thread;
* the 8-connected moves of :data:`wmr_planner.grid.MOTIONS` without corner cutting;
* the tour local search of :mod:`wmr_planner.aco`: the shortest path through a tour's cells
  using octile segments between them, by dynamic programming, then loop removal;
* the MAX-MIN pheromone update (eq. 3.32 evaporation, eq. 3.33 deposit 1/L, MMAS bounds);
* :class:`ColonyProgress`: the best-so-far length, stall count and history of a MAX-MIN
  colony, and why it stops.

:mod:`wmr_planner.aco` (the grid colony), :mod:`wmr_planner.aco_graph` (the colony on the
map's cluster graph) and :mod:`wmr_planner.aco_thesis` import them from here. Cells are flat
row-major indices ``iy * width + ix``; ``free`` is :attr:`PlanningGrid.free_mask`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wmr_planner.errors import PlannerTimedOut
from wmr_planner.grid import MOTIONS, SQRT2, Cell
from wmr_planner.result import Budget, spend

__all__ = [
    'COST',
    'ColonyProgress',
    'DX',
    'DY',
    'can_step',
    'distance_to_goal',
    'octile_flat',
    'remove_loops',
    'remove_loops_sorted',
    'roulette',
    'seed_state',
    'segment_emit',
    'segment_is_free',
    'shorten',
    'shorten_emit',
    'shorten_rows',
    'tour_length',
    'uniform',
    'update_pheromone',
]

_EPS = 1e-9


# --- random numbers: xorshift64* (Vigna 2016), explicit state, identical in every thread ---

@njit(cache=True, nogil=True)
def uniform(state: np.ndarray) -> float:
    """Next float in [0, 1) from the uint64 state array (advanced in place)."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    return float((x * np.uint64(2685821657736338717)) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def roulette(weights: np.ndarray, total: float, rng: np.ndarray) -> int:
    """Index k drawn with probability weights[k] / total (weights >= 0, total their sum > 0)."""
    pick = uniform(rng) * total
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


# --- grid moves ---------------------------------------------------------------------------

# grid.MOTIONS as contiguous columns for the kernels (same order, so a seed's plan is fixed)
DX = np.ascontiguousarray(MOTIONS[:, 0], dtype=np.int64)
DY = np.ascontiguousarray(MOTIONS[:, 1], dtype=np.int64)
COST = np.ascontiguousarray(MOTIONS[:, 2], dtype=np.float64)


@njit(cache=True, nogil=True)
def can_step(free, width, height, ix, iy, dx, dy) -> bool:
    """Move (dx, dy) from (ix, iy) stays in the map, lands on a free cell, cuts no corner."""
    nx, ny = ix + dx, iy + dy
    if nx < 0 or nx >= width or ny < 0 or ny >= height or not free[ny * width + nx]:
        return False
    if dx != 0 and dy != 0:
        return bool(free[iy * width + nx]) and bool(free[ny * width + ix])
    return True


@njit(cache=True, nogil=True)
def tour_length(tour, n, width) -> float:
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
def segment_step(k, major, minor, form) -> bool:
    """Whether step k of an octile segment with ``minor`` diagonals in ``major`` steps is
    diagonal: form 0 diagonals first, 1 straights first, 2 Bresenham (spread evenly)."""
    if form == 0:
        return k < minor
    if form == 1:
        return k >= major - minor
    return (2 * (k + 1) * minor + major) // (2 * major) > (2 * k * minor + major) // (2 * major)


@njit(cache=True, nogil=True)
def segment_shape(width, a, b):
    """(sx, sy, major, minor, x_major) of the octile segment a -> b (flat cells): the step
    signs, the steps (major) and diagonals among them (minor), whether x is the long axis."""
    ax, ay, bx, by = a % width, a // width, b % width, b // width
    sx, sy = (1 if bx > ax else -1 if bx < ax else 0), (1 if by > ay else -1 if by < ay else 0)
    adx, ady = abs(bx - ax), abs(by - ay)
    return sx, sy, max(adx, ady), min(adx, ady), adx >= ady


@njit(cache=True, nogil=True)
def segment_move(k, form, sx, sy, major, minor, x_major):
    """The move (dx, dy) of step k of a segment of :func:`segment_shape` in ``form``."""
    if segment_step(k, major, minor, form):
        return sx, sy
    if x_major:
        return sx, 0
    return 0, sy


@njit(cache=True, nogil=True)
def segment_is_free(free, width, height, a, b, form) -> bool:
    sx, sy, major, minor, x_major = segment_shape(width, a, b)
    x, y = a % width, a // width
    for k in range(major):
        dx, dy = segment_move(k, form, sx, sy, major, minor, x_major)
        if not can_step(free, width, height, x, y, dx, dy):
            return False
        x += dx
        y += dy
    return True


@njit(cache=True, nogil=True)
def segment_emit(width, a, b, form, out, m) -> int:
    """Append the cells of segment a -> b (without a) to out[m:]; return the new count."""
    sx, sy, major, minor, x_major = segment_shape(width, a, b)
    x, y = a % width, a // width
    for k in range(major):
        dx, dy = segment_move(k, form, sx, sy, major, minor, x_major)
        x += dx
        y += dy
        out[m] = y * width + x
        m += 1
    return m


@njit(cache=True, nogil=True)
def octile_flat(a, b, width) -> float:
    adx, ady = abs(a % width - b % width), abs(a // width - b // width)
    return max(adx, ady) + (SQRT2 - 1.0) * min(adx, ady)


@njit(cache=True, nogil=True)
def remove_loops(tour, n, where) -> int:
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
def remove_loops_sorted(tour, n) -> int:
    """:func:`remove_loops` without a per-cell scratch array: O(n log n) time, O(n) memory.

    From each kept cell the walk jumps to that cell's last visit, which cuts the same loops as
    the incremental version (tested against it); the large-map refinement uses this one so a
    request needs no array over the map's cells."""
    if n == 0:
        return 0
    order = np.argsort(tour[:n], kind='mergesort')
    last = np.empty(n, dtype=np.int64)  # last[k]: position of the last visit of tour[k]
    k = n - 1
    while k >= 0:
        j = k
        while j > 0 and tour[order[j - 1]] == tour[order[k]]:
            j -= 1
        final = order[k]  # stable sort: the largest position of this cell comes last
        for q in range(j, k + 1):
            last[order[q]] = final
        k = j - 1
    m = 0
    k = 0
    while k < n:
        k = last[k]
        tour[m] = tour[k]
        m += 1
        k += 1
    return m


@njit(cache=True, nogil=True)
def shorten_rows(tour, n, free, width, height, best, prev, form, work, slice_end, window,
                 j_from):
    """The dynamic programme of :func:`shorten` for tour cells from ``j_from`` on (1: start),
    until the clock passes ``slice_end``. Returns (the next cell to do, whether the clock
    passed): a caller may resume from there; the programme is done at n."""
    if j_from <= 1:
        best[0] = 0.0
        prev[0] = -1
        j_from = 1
    for j in range(j_from, n):
        best[j] = best[j - 1] + octile_flat(tour[j - 1], tour[j], width)
        prev[j] = j - 1
        form[j] = -1
        units = j
        for i in range(max(0, j - window) if window > 0 else 0, j - 1):
            d = octile_flat(tour[i], tour[j], width)
            if best[i] + d >= best[j] - _EPS:
                continue
            for f in range(3):
                units += int(d) + 1  # a segment check walks at most d cells
                if segment_is_free(free, width, height, tour[i], tour[j], f):
                    best[j] = best[i] + d
                    prev[j] = i
                    form[j] = f
                    break
        if spend(work, units, slice_end):
            return j + 1, True
    return n, False


@njit(cache=True, nogil=True)
def shorten_emit(tour, n, width, best, prev, form, out, where) -> int:
    """The shortened tour of a finished :func:`shorten_rows`, written over ``tour`` (loops
    removed); returns its cell count."""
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
            m = segment_emit(width, tour[i], tour[j], form[j], out, m)
    m = remove_loops(out, m, where) if where.size > 0 else remove_loops_sorted(out, m)
    for k in range(m):
        tour[k] = out[k]
    return m


@njit(cache=True, nogil=True)
def shorten(tour, n, free, width, height, best, prev, form, out, where, work, deadline,
            window=0) -> int:
    """Shortest path through tour[:n] using octile segments between its cells; in place.

    With ``window`` > 0 a segment spans at most that many tour cells (O(n window) instead of
    O(n^2) pairs, for long paths whose detours are local). ``where`` is scratch with one slot
    per map cell for the loop removal, or empty (then loops are removed by sorting).
    Returns the new cell count, or -1 (tour untouched) when the clock passes ``deadline``."""
    _next, out_of_time = shorten_rows(tour, n, free, width, height, best, prev, form, work,
                                      deadline, window, 1)
    if out_of_time:
        return -1
    return shorten_emit(tour, n, width, best, prev, form, out, where)


@njit(cache=True, nogil=True)
def update_pheromone(tau, rho, tour, n, length, tau_ratio):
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


class ColonyProgress:
    """The bookkeeping of a MAX-MIN colony's iterations, the same for the grid and the graph
    colony: the best-so-far tour length [cells], iterations without improvement, the best
    length after each iteration [m], and the stopping rules (lower bound reached, stall,
    budget)."""

    def __init__(self, lower_bound: float, stall_iterations: int, resolution: float) -> None:
        self.lower_bound = lower_bound  # [cells] no tour is shorter (obstacle-free distance)
        self.stall_iterations = stall_iterations
        self.resolution = resolution
        self.best_length = np.inf
        self.stall = 0
        self.iterations = 0
        self.history: list[float] = []
        self.stop_reason = 'max_iterations'

    @property
    def has_tour(self) -> bool:
        return bool(np.isfinite(self.best_length))

    def stopped(self, reason: str | None) -> bool:
        """Whether to stop before an iteration, for ``reason`` (``Budget.exhausted()``)."""
        if reason:
            self.stop_reason = reason
        return bool(reason)

    def record(self, length: float) -> bool:
        """Count an iteration whose best tour is ``length`` [cells] (inf: none); whether it is
        the best so far."""
        self.iterations += 1
        if length < self.best_length - _EPS:
            self.best_length = length
            self.stall = 0
            return True
        self.stall += 1
        return False

    def finished(self, out_of_time: bool) -> bool:
        """After the pheromone update: log the best length and say whether the colony is done
        (at the lower bound, stalled, or out of time)."""
        self.history.append(self.best_length * self.resolution)
        if self.best_length <= self.lower_bound + _EPS:
            self.stop_reason = 'lower_bound'
        elif self.stall >= self.stall_iterations:
            self.stop_reason = 'converged'
        elif out_of_time:
            self.stop_reason = 'time_limit'
        else:
            return False
        return True

    def no_tour_error(self, budget: Budget) -> PlannerTimedOut:
        return PlannerTimedOut(f'ACO {self.stop_reason.replace("_", " ")} after '
                               f'{self.iterations} iterations ({budget.elapsed():.3f} s) '
                               'before any ant reached the goal')
