"""The thesis's ACO, as written (section 3.3, eq. 3.31-3.33), to set beside tables 4.7-4.11.

Every iteration ``ants`` ants start at the start cell. At cell i an ant picks the next cell j
among its neighbours N (the 8 neighbours and, as the thesis's list on its line ~824 has it,
the current cell itself; cells outside the map or blocked are not in N, and diagonals do not
cut corners) with probability proportional to eq. 3.31,

    phi_ij = tau_j / sum_{l in N} tau_l + alpha * d_ij,

clipped at 0 (the dot product can be negative), where ``d_ij`` is the dot product of the
unit step i -> j with the unit vector from i to the goal (0 for staying). Ants may revisit
cells. An ant that has not reached the goal after ``max_steps`` steps (staying counts) has
L = infinity and deposits nothing. When the whole colony has finished, the map evaporates and
every successful ant k deposits ``1 / L_k`` [1/m] once on each cell of its tour (eq. 3.32,
3.33). As in the thesis ("the final output (path lengths) based on the last iteration") the
result is the shortest tour of the last iteration, loops included (the best earlier tour if the
last iteration had no successful ant). The parameters the thesis does not state are chosen in
docs/thesis-notes.md. Should the neighbours' pheromone underflow to 0 (a long run with rho
near 1 and a tiny tau0), their pheromone term is taken as uniform, 1 / |N|, its limit for equal
pheromone. The time limit is watched between ants; an iteration it interrupts is dropped.

    python -m wmr_planner.aco_thesis   # one run on the default thesis scenario
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_planner.colony import COST, DX, DY, can_step, roulette, seed_state
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import Cell, PlanningGrid
from wmr_planner.result import CLOCK_EVERY, Budget, PlanResult, spend

__all__ = ['ThesisAcoParams', 'plan']

NAME = 'aco_thesis'


@dataclass(frozen=True)
class ThesisAcoParams:
    """Parameters of the thesis's ACO (node parameters ``aco_thesis.*``).

    Attributes:
        ants: ants per iteration (m of eq. 3.32).
        max_iterations: colony iterations; the thesis runs them all.
        alpha: scale of the global (goal direction) term of eq. 3.31.
        rho: pheromone forgetting parameter of eq. 3.32, 0 < rho < 1.
        tau0: initial pheromone on every cell.
        max_steps: steps an ant may take ("50 or 100 steps, for example").
        include_current_cell: the neighbour list contains the current cell (thesis line ~824).
    """

    ants: int = 20
    max_iterations: int = 100
    alpha: float = 0.1
    rho: float = 0.1
    tau0: float = 0.1
    max_steps: int = 100
    include_current_cell: bool = True

    def __post_init__(self) -> None:
        checks = [
            (self.ants >= 1, f'ants must be >= 1, got {self.ants}'),
            (self.max_iterations >= 1, f'max_iterations must be >= 1, got {self.max_iterations}'),
            (0.0 <= self.alpha <= 100.0, f'alpha must be in [0, 100], got {self.alpha}'),
            (0.0 < self.rho < 1.0, f'rho must be in (0, 1), got {self.rho}'),
            (self.tau0 > 0.0, f'tau0 must be > 0, got {self.tau0}'),
            (1 <= self.max_steps <= 1_000_000,
             f'max_steps must be in 1..1e6, got {self.max_steps}'),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


@njit(cache=True, nogil=True)
def _thesis_walk(free, width, height, start, goal, tau, alpha, max_steps, stay, rng, tour):
    """One ant (eq. 3.31). Returns (cell count, length [cells]); count 0 = goal not reached."""
    phi = np.empty(9)
    gx, gy = goal % width, goal // width
    tour[0] = start
    n = 1
    length = 0.0
    c = start
    for _step in range(max_steps):
        cx, cy = c % width, c // width
        ux, uy = gx - cx, gy - cy
        norm = np.sqrt(ux * ux + uy * uy)
        ux, uy = ux / norm, uy / norm
        local = 0.0  # sum of tau over N
        members = 0  # |N|
        for k in range(8):
            phi[k] = -1.0  # marks "not in N"
            if can_step(free, width, height, cx, cy, DX[k], DY[k]):
                phi[k] = 0.0
                local += tau[(cy + DY[k]) * width + cx + DX[k]]
                members += 1
        phi[8] = -1.0
        if stay:
            phi[8] = 0.0
            local += tau[c]
            members += 1
        total = 0.0
        for k in range(9):
            if phi[k] < 0.0:
                phi[k] = 0.0
                continue
            cell = c if k == 8 else (cy + DY[k]) * width + cx + DX[k]
            share = tau[cell] / local if local > 0.0 else 1.0 / members
            if k == 8:
                value = share  # staying: zero step, zero dot product
            else:
                dot = (DX[k] * ux + DY[k] * uy) / COST[k]
                value = share + alpha * dot  # eq. 3.31
            phi[k] = max(value, 0.0)
            total += phi[k]
        if total <= 0.0:
            return 0, np.inf  # walled in: no admissible move
        chosen = roulette(phi, total, rng)
        if chosen == 8:
            continue  # stayed: a step spent, no length, nothing appended
        c = (cy + DY[chosen]) * width + cx + DX[chosen]
        length += COST[chosen]
        tour[n] = c
        n += 1
        if c == goal:
            return n, length
    return 0, np.inf


@njit(cache=True, nogil=True)
def _thesis_iteration(free, width, height, start, goal, tau, alpha, rho, resolution, ants,
                      max_steps, stay, rng, tour, best_tour, deposits, stamp, first_ant_id,
                      work, deadline):
    """All ants, then eq. 3.32 (evaporation) and eq. 3.33 (deposit 1/L, L in metres).

    Each ant's deposits are summed in ``deposits`` as it finishes (the ants all read the
    pheromone of the iteration's start, so deposits wait for the colony), and only the
    iteration's shortest tour is kept: memory O(cells + max_steps), whatever ``ants``.
    Returns (whether the clock passed ``deadline`` before the last ant: then the pheromone is
    untouched, the best tour's cell count (0: no ant reached the goal), its length [m])."""
    best_n, best_length = 0, np.inf
    touched = 0
    for ant in range(ants):
        n, length = _thesis_walk(free, width, height, start, goal, tau, alpha, max_steps,
                                 stay, rng, tour)
        if n > 0:
            length *= resolution
            deposit = 1.0 / length
            ant_id = first_ant_id + ant
            for k in range(n):
                cell = tour[k]
                if stamp[cell] != ant_id:  # once per cell of the tour
                    stamp[cell] = ant_id
                    deposits[cell] += deposit
            touched += n
            if length < best_length:  # the first of equally short tours, as argmin
                best_n, best_length = n, length
                best_tour[:n] = tour[:n]
        if spend(work, 9 * max_steps, deadline) and ant + 1 < ants:
            for k in range(deposits.size):
                deposits[k] = 0.0
            return True, best_n, best_length
    for k in range(tau.size):
        tau[k] = tau[k] * (1.0 - rho) + deposits[k]
        deposits[k] = 0.0
    return False, best_n, best_length


def plan(grid: PlanningGrid, start: Cell, goal: Cell, *, params: ThesisAcoParams | None = None,
         seed: int = 0, budget: Budget | None = None) -> PlanResult:
    """Run the thesis's colony for ``max_iterations`` (or until the budget ends).

    Raises:
        NoValidPath: no ant reached the goal within ``max_steps`` in any iteration.
        PlannerTimedOut: the budget ran out before any ant reached the goal.
    """
    params = params or ThesisAcoParams()
    budget = budget or Budget()
    width, height = grid.width, grid.height
    if start == goal:
        return PlanResult(NAME, np.array([start]), 0.0, 0, budget.elapsed(), 'max_iterations',
                          np.full((height, width), params.tau0), ())
    free = grid.free_mask
    start_index, goal_index = start[1] * width + start[0], goal[1] * width + goal[0]
    tau = np.full(width * height, params.tau0)
    rng = seed_state(seed)
    tour = np.empty(params.max_steps + 1, dtype=np.int64)
    iteration_tour = np.empty(params.max_steps + 1, dtype=np.int64)
    deposits = np.zeros(width * height)
    stamp = np.zeros(width * height, dtype=np.int64)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)  # the first check reads the clock
    best_length, best_tour = np.inf, None  # best so far
    last_length, last_tour = np.inf, None  # best of the latest iteration
    history: list[float] = []
    stop_reason = 'max_iterations'
    iterations = 0
    for iteration in range(params.max_iterations):
        reason = budget.exhausted()
        if reason:
            stop_reason = reason
            break
        out_of_time, n, length = _thesis_iteration(
            free, width, height, start_index, goal_index, tau, params.alpha, params.rho,
            grid.resolution, params.ants, params.max_steps, params.include_current_cell, rng,
            tour, iteration_tour, deposits, stamp, iteration * params.ants + 1, work,
            budget.deadline)
        if out_of_time:
            stop_reason = 'time_limit'
            break
        iterations += 1
        last_length, last_tour = np.inf, None
        if n > 0:
            last_length, last_tour = float(length), iteration_tour[:n].copy()
            if last_length < best_length:
                best_length, best_tour = last_length, last_tour
        history.append(best_length)
    if last_tour is None:
        last_length, last_tour = best_length, best_tour
    if last_tour is None:
        if stop_reason != 'max_iterations':
            raise PlannerTimedOut(f'thesis ACO {stop_reason.replace("_", " ")} after '
                                  f'{iterations} iterations before any ant reached the goal')
        raise NoValidPath(f'no ant reached the goal within max_steps={params.max_steps} steps '
                          f'in {iterations} iterations of {params.ants} ants')
    return PlanResult(NAME, grid.flat_to_cells(last_tour), last_length, iterations,
                      budget.elapsed(), stop_reason, tau.reshape(height, width).copy(),
                      tuple(history))


if __name__ == '__main__':
    from wmr_planner.maps import THESIS_ROBOT_RADIUS, thesis_scenario

    scenario = thesis_scenario()
    planning_grid = PlanningGrid(scenario.occupancy, robot_radius=THESIS_ROBOT_RADIUS)
    result = plan(planning_grid, planning_grid.world_to_cell(*scenario.start),
                  planning_grid.world_to_cell(*scenario.goal), seed=1)
    print(f'thesis ACO: {result.length:.4f} m in {len(result.cells)} cells '
          f'(best over all iterations {min(result.best_lengths):.4f} m), '
          f'{result.planning_time * 1e3:.1f} ms')
