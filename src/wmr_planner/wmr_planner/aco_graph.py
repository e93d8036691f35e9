"""The colony on a map's cluster graph: how ``aco`` plans on maps too large to walk cell by cell.

The same MAX-MIN ant system as :mod:`wmr_planner.aco`, on the nodes and arcs of the map's
:class:`~wmr_planner.abstraction.ClusterGraph` (doors between clusters, exact costs inside
them) instead of the grid's cells, with the request's start and goal joined to it:

1. **Transition**: from node u an ant moves along an arc to an unvisited node v with
   probability proportional to ``tau[arc] ** alpha * (1 / (1 + detour / unit)) ** beta``,
   where ``detour = cost(arc) + h(v) - h(u) >= 0`` [cells], ``unit`` a quarter of the cluster
   side (:data:`DETOUR_UNIT`) and ``h`` the octile (or Euclidean) distance to the goal, blind
   to obstacles: the heuristic says where the goal is, not how to get there, so the colony
   decides the route. Detours are counted in the graph's own unit, not in cells: in cells, a
   3 cm map made every detour 30 times "longer" than a 1 m one, and the ants so greedy that
   they all took the first route the heuristic liked (on 30 far pairs of the 16M floor the
   colony ended at the graph's optimum on 21, 0.16 % above it on average; with the unit on
   22, 0.07 %; a whole cluster side explores as well but walks longer). Pheromone lies on
   arcs (Dorigo's S-ACO).
2. **No revisits, dead ends**: as on the grid, a walk is a randomised depth-first search that
   steps back out of dead ends and reaches the goal whenever it is reachable.
3. **Local search, by every ant** (as in MAX-MIN with 2-opt or 3-opt on the TSP, Stuetzle
   and Hoos 2000): the tour is shortened by dynamic programming over its nodes (any stretch
   replaced by a direct arc between two of its nodes where the graph has one), then replaced
   by the shortest path through its corridor, the clusters it visits and their neighbours
   (:func:`_corridor_search`). The corridor is the tour's own neighbourhood, about 3 % of the
   16M floor's clusters for a 200 m trip (6 % at most), so which way round a block of rooms
   the plan goes is still the ants' choice: a way no ant walks near is never searched. On
   that way the ant's tour is judged at its best, not by its wiggles: with only the colony's
   best tour searched (each iteration), the ants that had found a better way were outranked
   by the best tour's straightened neighbours, and the colony ended at the graph's optimum on
   29 of 40 far pairs of the floor (0.084 % above it on average); with every tour searched on
   35 (0.032 %), in about twice the time per iteration but fewer iterations
   (``graph_stall_iterations``, 8, against the grid colony's 15).

After the ants, the arcs evaporate (eq. 3.32), the best-so-far tour deposits ``1 / L`` on its
arcs (eq. 3.33), and values are clamped to the MMAS bounds; the colony stops as the grid one
does (stall after ``graph_stall_iterations``, max_iterations, budget). The best tour is then
refined to the grid: each arc becomes its exact path inside its cluster, and the cell path gets
the grid colony's local search (octile segments by dynamic programming), which straightens the
detours the graph's few crossing points per border force. The kernels use the seeded
xorshift64* generator of :mod:`wmr_planner.colony`, so a seed gives the same plan.

Per request this allocates the graph's size (pheromone per arc, a heuristic and a stamp per
node) and the path's, never an array over the map's cells.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from wmr_planner.abstraction import (
    ClusterGraph,
    Endpoints,
    coarse_distance,
    insert_endpoints,
    refine,
)
from wmr_planner.colony import (
    ColonyProgress,
    remove_loops_sorted,
    roulette,
    seed_state,
    shorten_emit,
    shorten_rows,
)
from wmr_planner.errors import NoValidPath
from wmr_planner.grid import SQRT2, PlanningGrid, octile_distance, path_length
from wmr_planner.pheromone import Trail
from wmr_planner.result import CLOCK_EVERY, Budget, PlanResult, past, spend
from wmr_planner.search import HEAP_ENTRY, heap_pop, heap_push

__all__ = ['colony_plan']

_EPS = 1e-9
# The refined path's local search joins cells at most this many clusters apart along it: the
# detours the graph forces are at its border crossings, a cluster or two long.
REFINE_WINDOW = 4
# what _iteration returns
_ITERATED, _SLICED, _OUT_OF_TIME = 0, 1, 2
# An ant's detour from the heuristic's pull is counted in this share of a cluster side.
DETOUR_UNIT = 0.25
# The least share of a request's time limit the colony leaves for what follows it
# (refinement, local search, smoothing), so that the request as a whole keeps to its budget.
FINISH_RESERVE = 0.2


@njit(cache=True, nogil=True)
def _arc_target(a, arcs, starts, nodes, arc_to, start_to, goal):
    """Node an arc leads to. Arc ids: [0, arcs) the graph's; [arcs, arcs + starts) from the
    start; [arcs + starts, arcs + starts + nodes) from node k to the goal; the last one the
    direct start-goal arc."""
    if a < arcs:
        return arc_to[a]
    if a < arcs + starts:
        return start_to[a - arcs]
    return goal


@njit(cache=True, nogil=True)
def _arcs_from(u, arc_first, arcs, starts):
    """(first, last): the slots of the arcs leaving node u are first..last, the last one for
    u's arc to the goal (see :func:`_arc_in_slot`); the start node's are its own arcs."""
    if u == arc_first.size - 1:  # the start
        return arcs, arcs + starts
    return arc_first[u], arc_first[u + 1]


@njit(cache=True, nogil=True)
def _arc_in_slot(slot, last, u, arcs, starts, nodes, goal_cost, direct_cost) -> int:
    """The arc id in ``slot`` of node u's slots (:func:`_arcs_from`): the slot itself, but in
    the last one u's arc to the goal, -1 when there is none."""
    if slot != last:
        return slot
    if u == nodes:  # the start: the direct start-goal arc
        return arcs + starts + nodes if np.isfinite(direct_cost) else -1
    return arcs + starts + u if np.isfinite(goal_cost[u]) else -1


@njit(cache=True, nogil=True)
def _arc_cost(a, arcs, starts, nodes, arc_cost, start_cost, goal_cost, direct_cost):
    if a < arcs:
        return arc_cost[a]
    if a < arcs + starts:
        return start_cost[a - arcs]
    if a < arcs + starts + nodes:
        return goal_cost[a - arcs - starts]
    return direct_cost


@njit(cache=True, nogil=True)
def _tour_cost(tour_arc, n, arcs, starts, nodes, arc_cost, start_cost, goal_cost,
               direct_cost) -> float:
    """[cells] the cost of a tour's arcs."""
    length = 0.0
    for k in range(1, n):
        length += _arc_cost(tour_arc[k], arcs, starts, nodes, arc_cost, start_cost, goal_cost,
                            direct_cost)
    return length


@njit(cache=True, nogil=True)
def _walk(arc_first, arc_to, arc_cost, start_to, start_cost, goal_cost, direct_cost, h, tau,
          alpha, beta, detour_scale, rng, stamp, ant_id, tour_node, tour_arc, weights, options,
          work, deadline) -> int:
    """One ant's depth-first walk from the start node to the goal node; returns the tour's
    node count (0: stuck; -1: the clock passed ``deadline`` on the way: one walk on a large
    graph can wander for tens of milliseconds). tour_arc[k] is the arc taken into
    tour_node[k]."""
    nodes = arc_first.size - 1
    arcs, starts = arc_to.size, start_to.size
    start, goal = nodes, nodes + 1
    tour_node[0] = start
    tour_arc[0] = -1
    stamp[start] = ant_id
    n = 1
    while tour_node[n - 1] != goal:
        u = tour_node[n - 1]
        count = 0
        total = 0.0
        first, last = _arcs_from(u, arc_first, arcs, starts)
        for slot in range(first, last + 1):
            a = _arc_in_slot(slot, last, u, arcs, starts, nodes, goal_cost, direct_cost)
            if a < 0:
                continue
            v = _arc_target(a, arcs, starts, nodes, arc_to, start_to, goal)
            if stamp[v] == ant_id:
                continue
            cost = _arc_cost(a, arcs, starts, nodes, arc_cost, start_cost, goal_cost,
                             direct_cost)
            detour = max(cost + h[v] - h[u], 0.0)
            weight = (1.0 / (1.0 + detour / detour_scale)) ** beta
            if alpha != 0.0:
                weight *= tau[a] ** alpha
            weights[count] = weight
            options[count] = a
            total += weight
            count += 1
        # a step weighs its options (a power each, ~30 ns) and draws one
        if spend(work, 16 * (count + 1), deadline):
            return -1
        if total <= 0.0:
            n -= 1  # dead end: step back, the node stays marked
            if n == 0:
                return 0
            continue
        chosen = options[roulette(weights[:count], total, rng)]
        v = _arc_target(chosen, arcs, starts, nodes, arc_to, start_to, goal)
        stamp[v] = ant_id
        tour_node[n] = v
        tour_arc[n] = chosen
        n += 1
    return n


@njit(cache=True, nogil=True)
def _shorten_tour(tour_node, tour_arc, n, arc_first, arc_to, arc_cost, arc_reverse,
                  start_arc_of, start_cost, goal_cost, direct_cost, position, position_stamp,
                  ant_id, best, prev, via, out_node, out_arc) -> int:
    """Shortest path through the tour's nodes using the graph's arcs between any two of them
    (dynamic programming along the tour, in place). Returns the new node count."""
    nodes = arc_first.size - 1
    arcs, starts = arc_to.size, start_cost.size
    for k in range(n):
        position[tour_node[k]] = k
        position_stamp[tour_node[k]] = ant_id
    best[0] = 0.0
    prev[0] = -1
    for j in range(1, n):
        v = tour_node[j]
        best[j] = best[j - 1] + _arc_cost(tour_arc[j], arcs, starts, nodes, arc_cost,
                                          start_cost, goal_cost, direct_cost)
        prev[j], via[j] = j - 1, tour_arc[j]
        if v == nodes + 1:  # the goal: from any tour node with an arc to it
            for i in range(j - 1):
                u = tour_node[i]
                if u == nodes:
                    cost, arc = direct_cost, arcs + starts + nodes
                else:
                    cost, arc = goal_cost[u], arcs + starts + u
                if best[i] + cost < best[j] - _EPS:
                    best[j], prev[j], via[j] = best[i] + cost, i, arc
            continue
        for a in range(arc_first[v], arc_first[v + 1]):
            w = arc_to[a]
            if position_stamp[w] != ant_id:
                continue
            i = position[w]
            if i < j - 1 and best[i] + arc_cost[a] < best[j] - _EPS:
                best[j], prev[j], via[j] = best[i] + arc_cost[a], i, arc_reverse[a]
        k = start_arc_of[v]
        if k >= 0 and j > 1 and start_cost[k] < best[j] - _EPS:
            best[j], prev[j], via[j] = start_cost[k], 0, arcs + k
    count = 0
    j = n - 1
    while j >= 0:
        out_node[count], out_arc[count] = tour_node[j], via[j] if j > 0 else -1
        count += 1
        j = prev[j]
    for k in range(count):
        tour_node[k], tour_arc[k] = out_node[count - 1 - k], out_arc[count - 1 - k]
    return count


@njit(cache=True, nogil=True)
def _iteration(arc_first, arc_to, arc_cost, arc_reverse, start_to, start_cost, start_arc_of,
               goal_cost, direct_cost, h, tau, alpha, beta, detour_scale, ants, local_search, rng,
               stamp, first_ant_id, tour_node, tour_arc, best_node, best_arc, weights, options,
               position, position_stamp, best, prev, via, out_node, out_arc, work, deadline,
               ant, best_length, best_n, slice_end, node_cluster, columns, rows, arc_tail,
               corridor, distance, via_arc, state, heap):
    """The ants of one iteration from ``ant`` on, the iteration's best so far being
    (``best_length`` [cells], ``best_n`` nodes in ``best_node``/``best_arc``). With
    ``local_search`` each ant's tour is shortened along its own nodes, then through its
    corridor (:func:`_corridor_search`, marked with twice the ant's id) before it is ranked.
    Returns (best length or inf, its node count, the next ant, status, the heap): _ITERATED
    when every ant ran, _SLICED when the slice ended first (call again from the next ant),
    _OUT_OF_TIME when the clock passed ``deadline`` (the ants after the current one did not
    run)."""
    nodes = arc_first.size - 1
    arcs, starts = arc_to.size, start_to.size
    while ant < ants:
        ant_id = first_ant_id + ant
        n = _walk(arc_first, arc_to, arc_cost, start_to, start_cost, goal_cost, direct_cost, h,
                  tau, alpha, beta, detour_scale, rng, stamp, ant_id, tour_node, tour_arc, weights,
                  options, work, deadline)
        ant += 1
        if n < 0:
            return best_length, best_n, ant, _OUT_OF_TIME, heap
        if n > 0:
            if local_search:
                n = _shorten_tour(tour_node, tour_arc, n, arc_first, arc_to, arc_cost,
                                  arc_reverse, start_arc_of, start_cost, goal_cost, direct_cost,
                                  position, position_stamp, ant_id, best, prev, via, out_node,
                                  out_arc)
                n, heap = _corridor_search(tour_node, tour_arc, n, node_cluster, columns, rows,
                                           arc_first, arc_to, arc_cost, arc_tail, start_to,
                                           start_cost, goal_cost, direct_cost, corridor,
                                           2 * ant_id, distance, via_arc, state, heap)
                work[0] += 4 * n
            length = _tour_cost(tour_arc, n, arcs, starts, nodes, arc_cost, start_cost,
                                goal_cost, direct_cost)
            if length < best_length - _EPS:
                best_length, best_n = length, n
                for k in range(n):
                    best_node[k], best_arc[k] = tour_node[k], tour_arc[k]
        # an ant's walk on a large graph takes up to milliseconds: the clock is read after each
        if ant < ants and past(min(deadline, slice_end)):
            return best_length, best_n, ant, (_OUT_OF_TIME if past(deadline) else _SLICED), heap
    return best_length, best_n, ant, _ITERATED, heap


@njit(cache=True, nogil=True)
def _arc_tail(a, arcs, starts, nodes, arc_tail):
    """Node an arc leaves (arc ids as in :func:`_arc_target`)."""
    if a < arcs:
        return arc_tail[a]
    if a < arcs + starts or a == arcs + starts + nodes:
        return nodes  # the start
    return a - arcs - starts


@njit(cache=True, nogil=True)
def _corridor_search(tour_node, tour_arc, n, node_cluster, columns, rows, arc_first, arc_to,
                     arc_cost, arc_tail, start_to, start_cost, goal_cost, direct_cost,
                     corridor, mark, distance, via, state, heap):
    """The tour's local search on the graph: the shortest start-goal path over the nodes of the
    clusters the tour visits and of the clusters around those (Dijkstra), written over the
    tour if shorter. ``mark`` (> 0, new on every call) stamps this call's corridor (one slot
    per cluster in ``corridor``) and nodes (``state``: 2 mark reached, 2 mark + 1 settled).
    Returns (the new node count, the heap)."""
    nodes = arc_first.size - 1
    arcs, starts = arc_to.size, start_to.size
    start, goal = nodes, nodes + 1
    for k in range(n):
        v = tour_node[k]
        c = node_cluster[v] if v < nodes else -1
        if v == start and starts > 0:
            c = node_cluster[start_to[0]]
        if c < 0:
            continue
        cx, cy = c % columns, c // columns
        for dy in range(-1, 2):
            for dx in range(-1, 2):
                if 0 <= cx + dx < columns and 0 <= cy + dy < rows:
                    corridor[(cy + dy) * columns + cx + dx] = mark
    reached, settled = 2 * mark, 2 * mark + 1
    distance[start] = 0.0
    via[start] = -1
    state[start] = reached
    heap, size = heap_push(heap, 0, 0.0, 0.0, start)
    while size > 0:
        u = heap_pop(heap, size)
        size -= 1
        if state[u] == settled:
            continue
        state[u] = settled
        if u == goal:
            break
        first, last = _arcs_from(u, arc_first, arcs, starts)
        for slot in range(first, last + 1):
            a = _arc_in_slot(slot, last, u, arcs, starts, nodes, goal_cost, direct_cost)
            if a < 0:
                continue
            v = _arc_target(a, arcs, starts, nodes, arc_to, start_to, goal)
            if (v < nodes and corridor[node_cluster[v]] != mark) or state[v] == settled:
                continue
            d = distance[u] + _arc_cost(a, arcs, starts, nodes, arc_cost, start_cost,
                                        goal_cost, direct_cost)
            if state[v] == reached and d >= distance[v] - _EPS:
                continue
            distance[v], via[v], state[v] = d, a, reached
            heap, size = heap_push(heap, size, d, 0.0, v)
    if state[goal] != settled:
        return n, heap
    old = 0.0
    for k in range(1, n):
        old += _arc_cost(tour_arc[k], arcs, starts, nodes, arc_cost, start_cost, goal_cost,
                         direct_cost)
    if distance[goal] >= old - _EPS:
        return n, heap
    m = 1
    v = goal
    while v != start:
        v = _arc_tail(via[v], arcs, starts, nodes, arc_tail)
        m += 1
    v = goal
    for k in range(m - 1, -1, -1):
        tour_node[k] = v
        tour_arc[k] = via[v] if k > 0 else -1
        if k > 0:
            v = _arc_tail(via[v], arcs, starts, nodes, arc_tail)
    return m, heap


@njit(cache=True, nogil=True)
def _update_arcs(tau, rho, tour_arc, n, length, tau_ratio) -> None:
    """Eq. 3.32 evaporation of every arc, eq. 3.33 deposit 1/L on the tour's arcs, MMAS."""
    tau_max = 1.0 / (rho * length)
    tau_min = tau_max / tau_ratio
    for k in range(tau.size):
        tau[k] *= 1.0 - rho
    deposit = 1.0 / length
    for k in range(1, n):
        tau[tour_arc[k]] += deposit
    for k in range(tau.size):
        if tau[k] > tau_max:
            tau[k] = tau_max
        elif tau[k] < tau_min:
            tau[k] = tau_min


def _heuristic(graph: ClusterGraph, endpoints: Endpoints, kind: str) -> np.ndarray:
    """[cells] the ants' estimate of every node's (then the start's and goal's) distance to
    the goal.

    'octile' / 'euclidean': blind to obstacles. 'coarse': the distance from the node's region
    to the goal's over the coarse graph of regions (cluster-sized steps between the regions'
    mean positions, see :class:`ClusterGraph`), plus the node's obstacle-blind offset within
    its region; it knows which clusters lead towards the goal, not the exact way through them
    or which of the doors between two clusters is best: that is the colony's to find."""
    cells = np.concatenate([graph.node_cell, [endpoints.start_cell, endpoints.goal_cell]])
    gx, gy = endpoints.goal_cell % graph.width, endpoints.goal_cell // graph.width
    dx = np.abs(cells % graph.width - gx).astype(float)
    dy = np.abs(cells // graph.width - gy).astype(float)
    if kind == 'euclidean':
        return np.hypot(dx, dy)
    blind = np.maximum(dx, dy) + (SQRT2 - 1.0) * np.minimum(dx, dy)
    if kind == 'octile':
        return blind
    near = np.nonzero(np.isfinite(endpoints.goal_cost))[0]
    seeds = graph.node_region[near]
    mean_dx, mean_dy = np.abs(graph.region_x - gx), np.abs(graph.region_y - gy)
    from_mean = np.maximum(mean_dx, mean_dy) + (SQRT2 - 1.0) * np.minimum(mean_dx, mean_dy)
    coarse = coarse_distance(graph.region_first, graph.region_to, graph.region_cost, seeds,
                             from_mean[seeds], np.empty(HEAP_ENTRY * 1024))
    region = graph.node_region
    estimate = blind.copy()
    reached = np.isfinite(coarse[region])
    estimate[:graph.nodes][reached] = (coarse[region] + blind[:graph.nodes] -
                                       from_mean[region])[reached]
    start_region = graph.node_region[endpoints.start_to]
    if start_region.size and np.isfinite(coarse[start_region]).any():
        k = int(np.argmin(coarse[start_region]))
        estimate[graph.nodes] = coarse[start_region[k]] + blind[graph.nodes] - \
            from_mean[start_region[k]]
    estimate[graph.nodes + 1] = 0.0
    return np.maximum(estimate, 0.0)


def colony_plan(grid: PlanningGrid, graph: ClusterGraph, start: tuple[int, int],
                goal: tuple[int, int], params, seed: int, budget: Budget, name: str,
                warm_start=None) -> PlanResult:
    """The colony of the module docstring from cell ``start`` to cell ``goal`` (both free and
    connected), with the :class:`~wmr_planner.aco.AcoParams` ``params``.

    Raises:
        NoValidPath: no ant reached the goal.
        PlannerTimedOut: the budget ran out before any ant reached the goal.
    """
    began = time.perf_counter()
    width = grid.width
    start_cell, goal_cell = start[1] * width + start[0], goal[1] * width + goal[0]
    endpoints = insert_endpoints(grid, graph, start_cell, goal_cell)
    budget.check('joining start and goal to the cluster graph')
    nodes, arcs, starts = graph.nodes, graph.arcs, endpoints.start_to.size
    h = _heuristic(graph, endpoints, params.graph_heuristic)
    start_arc_of = np.full(nodes + 2, -1, dtype=np.int64)
    start_arc_of[endpoints.start_to] = np.arange(starts)
    tau = np.ones(arcs + starts + nodes + 1)
    warm = warm_start is not None and warm_start.fits(graph)
    if warm:
        tau[:] = warm_start.arc_values(graph, endpoints)
    rng = seed_state(seed)
    capacity = nodes + 3
    stamp = np.zeros(nodes + 2, dtype=np.int64)
    position, position_stamp = np.empty(nodes + 2, dtype=np.int64), np.zeros(nodes + 2,
                                                                              dtype=np.int64)
    tour_node, tour_arc = np.empty(capacity, dtype=np.int64), np.empty(capacity, dtype=np.int64)
    best_node, best_arc = np.empty(capacity, dtype=np.int64), np.empty(capacity, dtype=np.int64)
    degree = max(graph.max_degree, starts) + 2
    weights, options = np.empty(degree), np.empty(degree, dtype=np.int64)
    best, prev, via = np.empty(capacity), np.empty(capacity, dtype=np.int64), \
        np.empty(capacity, dtype=np.int64)
    out_node, out_arc = np.empty(capacity, dtype=np.int64), np.empty(capacity, dtype=np.int64)
    corridor = np.zeros(graph.columns * graph.rows, dtype=np.int64)
    distance, via_arc = np.empty(nodes + 2), np.empty(nodes + 2, dtype=np.int64)
    state = np.zeros(nodes + 2, dtype=np.int64)
    heap = np.empty(HEAP_ENTRY * 1024)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    best_tour = best_tour_arcs = np.empty(0, dtype=np.int64)
    progress = ColonyProgress(octile_distance(start, goal), params.graph_stall_iterations,
                              grid.resolution)
    # once it has a tour the colony stops early enough for what follows it outside its clock
    # reads (refining the tour to the grid, its local search, the pheromone summary): by
    # FINISH_RESERVE of the time limit, or twice what joining the endpoints and the heuristic
    # took, which grow with the graph and slow down with the machine as those steps do
    # (without a tour the colony may use all of the budget)
    reserve = max(FINISH_RESERVE * budget.time_limit, 2.0 * (time.perf_counter() - began)) \
        if budget.time_limit is not None else 0.0
    reserve_deadline = budget.deadline - reserve
    for iteration in range(params.max_iterations):
        colony_deadline = reserve_deadline if progress.has_tour else budget.deadline
        if progress.stopped(budget.exhausted() or (
                'time_limit' if time.perf_counter() > colony_deadline else None)):
            break
        length, n, ant, status, stop = np.inf, 0, 0, _SLICED, None
        while status == _SLICED and not stop:
            length, n, ant, status, heap = _iteration(
                graph.arc_first, graph.arc_to, graph.arc_cost, graph.arc_reverse,
                endpoints.start_to, endpoints.start_cost, start_arc_of, endpoints.goal_cost,
                endpoints.direct_cost, h, tau, params.alpha, params.beta,
                DETOUR_UNIT * graph.cluster_size, params.ants, params.local_search, rng, stamp,
                iteration * params.ants + 1, tour_node, tour_arc, best_node, best_arc, weights,
                options, position, position_stamp, best, prev, via, out_node, out_arc, work,
                colony_deadline, ant, length, n, budget.slice_end(), graph.node_cluster,
                graph.columns, graph.rows, graph.arc_tail, corridor, distance, via_arc, state,
                heap)
            stop = budget.exhausted()  # the stop callable, between slices
        out_of_time = status != _ITERATED
        if n == 0 and not progress.has_tour:
            if out_of_time:
                progress.record(np.inf)
                progress.stopped('time_limit')
                break
            raise NoValidPath(f'no ant of {params.ants} reached the goal: the goal is not '
                              'reachable from the start')
        if progress.record(length):
            best_tour, best_tour_arcs = best_node[:n].copy(), best_arc[:n].copy()
        if iteration == 0 and not warm:
            tau[:] = 1.0 / (params.rho * progress.best_length)  # MMAS: start at tau_max
        _update_arcs(tau, params.rho, best_tour_arcs, len(best_tour_arcs), progress.best_length,
                     params.tau_ratio)
        if progress.finished(out_of_time) or progress.stopped(stop):
            break
    if not progress.has_tour:
        raise progress.no_tour_error(budget)
    cells = refine(grid, graph, endpoints, best_tour)
    if params.local_search:
        cells = _local_search(grid, cells, budget, REFINE_WINDOW * graph.cluster_size)
    xy = grid.flat_to_cells(cells)
    return PlanResult(name, xy, path_length(xy) * grid.resolution, progress.iterations,
                      budget.elapsed(), progress.stop_reason, _cluster_pheromone(graph, tau),
                      tuple(progress.history), graph.cluster_size,
                      Trail.of_graph(graph, endpoints, tau))


def _local_search(grid: PlanningGrid, cells: np.ndarray, budget: Budget,
                  window: int) -> np.ndarray:
    """The grid colony's tour local search on the refined path (octile segments between its
    cells, by dynamic programming, spanning at most ``window`` cells of the path; until it
    stops improving, at most 4 passes), in slices that poll the budget. A pass the budget
    interrupts leaves the path as it was."""
    tour = np.ascontiguousarray(cells, dtype=np.int64)
    n = tour.size
    m = remove_loops_sorted(tour, n)
    best, prev, form = np.empty(n + 1), np.empty(n + 1, dtype=np.int64), \
        np.empty(n + 1, dtype=np.int64)
    out, where = np.empty(2 * n + 2, dtype=np.int64), np.empty(0, dtype=np.int64)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    for _pass in range(4):
        before = m
        length_before = path_length(grid.flat_to_cells(tour[:m]))
        row = 1
        while row < m:
            if budget.exhausted():
                return tour[:m].copy()
            row, _sliced = shorten_rows(tour, m, grid.free_mask, grid.width, grid.height, best,
                                        prev, form, work, budget.slice_end(), window, row)
        m = shorten_emit(tour, m, grid.width, best, prev, form, out, where)
        if m == before and path_length(grid.flat_to_cells(tour[:m])) >= length_before - _EPS:
            break
    return tour[:m].copy()


@njit(cache=True, nogil=True)
def _largest_per_cluster(arc_first, node_cluster, tau, clusters):
    """The largest ``tau`` on an arc leaving a node of each cluster (0 without one): one pass
    over the arcs, run after the colony stops, so it is compiled (``np.maximum.at`` took 8 ms
    of overrun on the 16M floor's graph)."""
    per_cluster = np.zeros(clusters)
    for node in range(arc_first.size - 1):
        cluster = node_cluster[node]
        for a in range(arc_first[node], arc_first[node + 1]):
            if tau[a] > per_cluster[cluster]:
                per_cluster[cluster] = tau[a]
    return per_cluster


def _cluster_pheromone(graph: ClusterGraph, tau: np.ndarray) -> np.ndarray:
    """(rows, columns) the largest pheromone on an arc leaving a node of each cluster."""
    return _largest_per_cluster(graph.arc_first, graph.node_cluster, tau,
                                graph.columns * graph.rows).reshape(graph.rows, graph.columns)
