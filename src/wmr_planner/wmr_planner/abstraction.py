"""The cluster graph of a map: a sparse graph of its free space for the colony to walk on.

After HPA* (Botea, Mueller & Schaeffer, "Near optimal hierarchical path-finding", 2004): the
map is cut into square clusters of ``cluster_size`` cells. Where two side-by-side clusters both
have free cells along their shared border, each maximal run of such cell pairs is an
*entrance*; a few of its pairs (both ends and the middle of a long run, the middle of a short
one) become *transitions*: a node on each side, joined by an arc of one straight move. Inside
every cluster each pair of its nodes that can reach each other without leaving the cluster is
joined by an arc whose cost is the exact shortest 8-connected path between them inside the
cluster (Dijkstra over the cluster's cells; the octile distance when the cluster has no
blocked cell). Every grid path between two free cells crosses borders through entrances, so
start and goal are connected in the graph exactly when they are connected on the grid; a
graph path is at most a few cells per border crossed longer than the grid optimum, and the
grid path it stands for is recovered cluster by cluster (:func:`refine`).

Built once per map (and cluster size) by :func:`cluster_graph`, in slices under a budget and
kept with the :class:`~wmr_planner.grid.PlanningGrid`. Its size grows with the map's area
divided by the cluster area times the transitions per cluster (about 8); building it costs
about (transitions per cluster) x (cells of clusters with obstacles) cell expansions.

A request inserts its start and goal (:func:`insert_endpoints`: a Dijkstra inside their
clusters, O(cluster_size^2)), so per-request memory is the graph's size, never the map's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from wmr_planner.colony import segment_is_free
from wmr_planner.grid import SQRT2, PlanningGrid
from wmr_planner.result import CLOCK_EVERY, Budget, spend
from wmr_planner.search import (
    BUCKETS,
    HEAP_ENTRY,
    box_dijkstra,
    box_search,
    heap_pop,
    heap_push,
)

__all__ = ['ClusterGraph', 'Endpoints', 'cluster_graph', 'insert_endpoints', 'refine']

# An entrance of at most this many cell pairs gets one transition (its middle), a longer one
# three (both ends and the middle): Botea et al. use the ends of long entrances; the middle as
# well halves the detour of a path that crosses a wide opening straight.
SHORT_ENTRANCE = 6


@dataclass(frozen=True, eq=False)
class ClusterGraph:
    """The cluster graph of one grid (see the module docstring). Costs are in cells.

    Attributes:
        cluster_size: cells per cluster side.
        width, height: the map's size [cells].
        columns, rows: clusters per map row and column.
        node_cell: (N,) flat map cell ``iy * width + ix`` of every node.
        node_cluster: (N,) cluster ``cy * columns + cx`` of every node.
        cluster_first: (columns * rows + 1,) nodes of cluster c are ``cluster_first[c]`` up
            to ``cluster_first[c + 1]`` (nodes are numbered cluster by cluster).
        arc_first: (N + 1,) arcs leaving node u are ``arc_first[u]`` up to ``arc_first[u + 1]``.
        arc_to: (E,) the node each arc leads to.
        arc_cost: (E,) [cells] exact grid cost of each arc.
        arc_tail: (E,) the node each arc leaves.
        arc_reverse: (E,) the arc from ``arc_to`` back to the arc's tail (same cost).
        max_degree: most arcs leaving one node.
        node_region: (N,) the region of each node: the nodes of one cluster that reach each
            other inside it (they are joined pairwise by arcs).
        region_x, region_y: [cells] mean position of each region's nodes.
        region_first, region_to, region_cost: the coarse graph of regions (CSR): regions of
            side-by-side clusters joined by a transition, cost [cells] the octile distance
            between their mean positions. The colony's heuristic is measured on it.
        build_time: [s] wall time the build took.
    """

    cluster_size: int
    width: int
    height: int
    columns: int
    rows: int
    node_cell: np.ndarray
    node_cluster: np.ndarray
    cluster_first: np.ndarray
    arc_first: np.ndarray
    arc_to: np.ndarray
    arc_cost: np.ndarray
    arc_tail: np.ndarray
    arc_reverse: np.ndarray
    max_degree: int
    node_region: np.ndarray
    region_x: np.ndarray
    region_y: np.ndarray
    region_first: np.ndarray
    region_to: np.ndarray
    region_cost: np.ndarray
    build_time: float

    @property
    def regions(self) -> int:
        return int(self.region_x.size)

    @property
    def nodes(self) -> int:
        return int(self.node_cell.size)

    @property
    def arcs(self) -> int:
        return int(self.arc_to.size)

    def cluster_of(self, cell: int) -> int:
        """Cluster index of a flat map cell."""
        return (cell // self.width // self.cluster_size) * self.columns + \
            (cell % self.width) // self.cluster_size

    def box(self, cluster: int) -> tuple[int, int, int, int]:
        """(x0, y0, box width, box height) [cells] of a cluster."""
        cx, cy = cluster % self.columns, cluster // self.columns
        x0, y0 = cx * self.cluster_size, cy * self.cluster_size
        return (x0, y0, min(self.cluster_size, self.width - x0),
                min(self.cluster_size, self.height - y0))


# --- building ---------------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _add_transitions(out, count, run_first, run_last, fixed, along_x, across, step):
    """Transitions of the entrance whose pairs run from ``run_first`` to ``run_last`` along the
    border; each pair is (cell, cell + step) across it. Returns the new count."""
    length = run_last - run_first + 1
    middle = (run_first + run_last) // 2
    picks = (middle, middle, middle) if length <= SHORT_ENTRANCE else (run_first, middle,
                                                                       run_last)
    last_pick = -1
    for pick in picks:
        if pick == last_pick:
            continue
        last_pick = pick
        cell = fixed * across + pick if along_x else pick * across + fixed
        out[count, 0] = cell
        out[count, 1] = cell + step
        count += 1
    return count


@njit(cache=True, nogil=True)
def _transitions(free, width, height, size, columns, rows):
    """(M, 2) cell pairs (one on each side of a cluster border) of every transition."""
    # at most 3 transitions per entrance, and an entrance has at least one pair
    out = np.empty((3 * ((columns - 1) * height + (rows - 1) * width) + 1, 2), dtype=np.int64)
    count = 0
    # vertical borders: between x = x1 (left cluster) and x1 + 1 (right cluster)
    for cx in range(columns - 1):
        x1 = (cx + 1) * size - 1
        for cy in range(rows):
            y_end = min((cy + 1) * size, height)
            run = -1
            for y in range(cy * size, y_end + 1):
                open_pair = y < y_end and free[y * width + x1] and free[y * width + x1 + 1]
                if open_pair and run < 0:
                    run = y
                elif not open_pair and run >= 0:
                    count = _add_transitions(out, count, run, y - 1, x1, False, width, 1)
                    run = -1
    # horizontal borders: between y = y1 (lower cluster) and y1 + 1 (upper cluster)
    for cy in range(rows - 1):
        y1 = (cy + 1) * size - 1
        for cx in range(columns):
            x_end = min((cx + 1) * size, width)
            run = -1
            for x in range(cx * size, x_end + 1):
                open_pair = x < x_end and free[y1 * width + x] and free[(y1 + 1) * width + x]
                if open_pair and run < 0:
                    run = x
                elif not open_pair and run >= 0:
                    count = _add_transitions(out, count, run, x - 1, y1, True, width, width)
                    run = -1
    return out[:count]


@njit(cache=True, nogil=True)
def _blocked_clusters(free, width, height, size, columns, rows, row, blocked, slice_end,
                      work) -> int:
    """Count blocked cells per cluster for map rows from ``row``; returns the next row."""
    while row < height:
        cy = row // size
        for x in range(width):
            if not free[row * width + x]:
                blocked[cy * columns + x // size] += 1
        row += 1
        if spend(work, width, slice_end):
            break
    return row


@njit(cache=True, nogil=True)
def _label_box(free, width, x0, y0, box_width, box_height, labels, queue) -> None:
    """4-connected regions of the box's free cells (reachability without corner cutting) into
    ``labels`` (box-local index; -1 for blocked cells)."""
    cells = box_width * box_height
    for k in range(cells):
        labels[k] = -1
    label = 0
    for seed in range(cells):
        if labels[seed] >= 0 or not free[(seed // box_width + y0) * width + seed % box_width + x0]:
            continue
        labels[seed] = label
        head, tail = 0, 1
        queue[0] = seed
        while head < tail:
            k = queue[head]
            head += 1
            lx, ly = k % box_width, k // box_width
            for step in range(4):
                nx = lx + (1 if step == 0 else -1 if step == 1 else 0)
                ny = ly + (1 if step == 2 else -1 if step == 3 else 0)
                if 0 <= nx < box_width and 0 <= ny < box_height:
                    n = ny * box_width + nx
                    if labels[n] < 0 and free[(ny + y0) * width + nx + x0]:
                        labels[n] = label
                        queue[tail] = n
                        tail += 1
        label += 1


@njit(cache=True, nogil=True)
def _intra_arcs(free, width, height, size, columns, node_cell, cluster_first, blocked,
                cluster, arc_from, arc_to, arc_cost, count, g_cost, closed, is_target, labels,
                queue, bucket_head, entry_cell, entry_next, slice_end, work):
    """Arcs between the nodes of each cluster from ``cluster`` on (both directions, exact
    in-cluster cost). Returns (next cluster, arc count).

    The cost of a pair is the octile distance when one of the octile-optimal straight segments
    between them is free (it lies in their bounding box, so in the cluster, and nothing is
    shorter). Only when none is, the cluster's regions are labelled (once): a pair in two
    regions gets no arc, one in the same region its Dijkstra distance inside the cluster,
    searched once per node for all of its pairs that need it."""
    clusters = cluster_first.size - 1
    while cluster < clusters:
        first, last = cluster_first[cluster], cluster_first[cluster + 1]
        cx, cy = cluster % columns, cluster // columns
        x0, y0 = cx * size, cy * size
        box_width, box_height = min(size, width - x0), min(size, height - y0)
        labelled = False
        for u in range(first, last - 1):
            a = node_cell[u]
            ux, uy = a % width, a // width
            local_u = (uy - y0) * box_width + ux - x0
            targets = 0
            for v in range(u + 1, last):
                b = node_cell[v]
                dx, dy = abs(b % width - ux), abs(b // width - uy)
                octile = max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)
                if blocked[cluster] > 0:
                    work[0] += 3 * (max(dx, dy) + 1)
                    if not (segment_is_free(free, width, height, a, b, 0) or
                            segment_is_free(free, width, height, a, b, 1) or
                            segment_is_free(free, width, height, a, b, 2)):
                        if not labelled:
                            _label_box(free, width, x0, y0, box_width, box_height, labels,
                                       queue)
                            work[0] += box_width * box_height
                            labelled = True
                        local_v = (b // width - y0) * box_width + b % width - x0
                        if labels[local_v] == labels[local_u]:
                            is_target[local_v] = 1
                            targets += 1
                        continue
                arc_from[count], arc_to[count], arc_cost[count] = u, v, octile
                arc_from[count + 1], arc_to[count + 1], arc_cost[count + 1] = v, u, octile
                count += 2
            if targets == 0:
                continue
            expanded = box_dijkstra(free, width, x0, y0, box_width, box_height, a, is_target,
                                    targets, g_cost, closed, bucket_head, entry_cell,
                                    entry_next)
            work[0] += 8 * expanded
            for v in range(u + 1, last):
                b = node_cell[v]
                local_v = (b // width - y0) * box_width + b % width - x0
                if is_target[local_v]:
                    is_target[local_v] = 0
                    cost = g_cost[local_v]  # settled: same region
                    arc_from[count], arc_to[count], arc_cost[count] = u, v, cost
                    arc_from[count + 1], arc_to[count + 1], arc_cost[count + 1] = v, u, cost
                    count += 2
        cluster += 1
        if spend(work, 1, slice_end):
            break
    return cluster, count


def cluster_graph(grid: PlanningGrid, cluster_size: int,
                  budget: Budget | None = None) -> ClusterGraph:
    """The grid's cluster graph, built once per grid and cluster size (kept with the grid).

    Raises:
        PlannerTimedOut: ``budget`` ran out (nothing is kept; the next call starts again).
    """
    if cluster_size < 2:
        raise ValueError(f'cluster_size must be >= 2 cells, got {cluster_size}')
    return grid.derived(('cluster_graph', int(cluster_size)),
                        lambda: _build(grid, int(cluster_size), budget or Budget()), budget)


def _build(grid: PlanningGrid, size: int, budget: Budget) -> ClusterGraph:
    began = time.perf_counter()
    width, height = grid.width, grid.height
    free = grid.free_mask
    columns, rows = -(-width // size), -(-height // size)
    work = np.full(1, CLOCK_EVERY, dtype=np.int64)
    doing = 'building the cluster graph of the map'
    blocked = np.zeros(columns * rows, dtype=np.int64)
    row = 0
    while row < height:
        row = _blocked_clusters(free, width, height, size, columns, rows, row, blocked,
                                budget.slice_end(), work)
        budget.check(doing)
    pairs = _transitions(free, width, height, size, columns, rows)
    budget.check(doing)
    # nodes: the distinct cells of all transitions, numbered cluster by cluster
    cells = np.unique(pairs.ravel())
    clusters_of = (cells // width // size) * columns + (cells % width) // size
    order = np.argsort(clusters_of, kind='stable')
    node_cell, node_cluster = cells[order], clusters_of[order].astype(np.int32)
    cluster_first = np.searchsorted(node_cluster, np.arange(columns * rows + 1)).astype(np.int64)
    node_of_cell = np.empty(cells.size, dtype=np.int64)
    node_of_cell[order] = np.arange(cells.size)
    tails = node_of_cell[np.searchsorted(cells, pairs[:, 0])]
    heads = node_of_cell[np.searchsorted(cells, pairs[:, 1])]
    per_cluster = np.diff(cluster_first)
    capacity = int((per_cluster * (per_cluster - 1)).sum())
    arc_from = np.empty(capacity, dtype=np.int64)
    arc_to = np.empty(capacity, dtype=np.int64)
    arc_cost = np.empty(capacity)
    scratch = size * size
    g_cost, closed = np.empty(scratch), np.empty(scratch, dtype=np.uint8)
    is_target = np.zeros(scratch, dtype=np.uint8)
    labels, queue = np.empty(scratch, dtype=np.int64), np.empty(scratch, dtype=np.int64)
    bucket_head = np.empty(BUCKETS, dtype=np.int64)
    entry_cell, entry_next = np.empty(8 * scratch + 1, dtype=np.int64), \
        np.empty(8 * scratch + 1, dtype=np.int64)
    cluster, count = 0, 0
    while cluster < columns * rows:
        cluster, count = _intra_arcs(free, width, height, size, columns, node_cell,
                                     cluster_first, blocked, cluster, arc_from, arc_to, arc_cost,
                                     count, g_cost, closed, is_target, labels, queue,
                                     bucket_head, entry_cell, entry_next, budget.slice_end(),
                                     work)
        budget.check(doing)
    tail = np.concatenate([arc_from[:count], tails, heads])
    head = np.concatenate([arc_to[:count], heads, tails])
    cost = np.concatenate([arc_cost[:count], np.ones(2 * len(tails))])
    # distinct arcs (a cell on two borders can make the same pair twice), grouped by tail
    key = tail * cells.size + head
    key, first_of_key = np.unique(key, return_index=True)
    tail, head, cost = tail[first_of_key], head[first_of_key], cost[first_of_key]
    arc_first = np.searchsorted(tail, np.arange(cells.size + 1)).astype(np.int64)
    arc_reverse = np.searchsorted(key, head * cells.size + tail).astype(np.int64)
    degree = np.diff(arc_first)
    regions = _regions(node_cell, node_cluster, tail, head, cost, width)
    budget.check(doing)
    return ClusterGraph(size, width, height, columns, rows, node_cell, node_cluster,
                        cluster_first, arc_first, head.astype(np.int64), cost,
                        tail.astype(np.int64), arc_reverse,
                        int(degree.max()) if degree.size else 0, *regions,
                        time.perf_counter() - began)


def _regions(node_cell, node_cluster, tail, head, cost, width):
    """(node_region, region_x, region_y, region_first, region_to, region_cost): the nodes of a
    cluster that reach each other inside it form a clique of arcs, so a node's region is the
    smallest node id among itself and its in-cluster neighbours."""
    nodes = node_cell.size
    inside = node_cluster[tail] == node_cluster[head]
    smallest = np.arange(nodes)
    np.minimum.at(smallest, tail[inside], head[inside])
    labels, node_region = np.unique(smallest, return_inverse=True)
    count = labels.size
    xs = (node_cell % width).astype(float)
    ys = (node_cell // width).astype(float)
    members = np.bincount(node_region, minlength=count)
    region_x = np.bincount(node_region, xs, minlength=count) / members
    region_y = np.bincount(node_region, ys, minlength=count) / members
    across = ~inside
    pairs = np.unique(node_region[tail[across]] * count + node_region[head[across]])
    a, b = pairs // count, pairs % count
    dx, dy = np.abs(region_x[a] - region_x[b]), np.abs(region_y[a] - region_y[b])
    region_cost = np.maximum(dx, dy) + (SQRT2 - 1.0) * np.minimum(dx, dy)
    region_first = np.searchsorted(a, np.arange(count + 1)).astype(np.int64)
    return (node_region.astype(np.int64), region_x, region_y, region_first, b.astype(np.int64),
            region_cost)


@njit(cache=True, nogil=True)
def coarse_distance(region_first, region_to, region_cost, seeds, seed_cost, heap):
    """[cells] Dijkstra distance over the region graph from the ``seeds`` regions (starting at
    ``seed_cost``) to every region (inf: not reached)."""
    count = region_first.size - 1
    distance = np.full(count, np.inf)
    size = 0
    for k in range(seeds.size):
        if seed_cost[k] < distance[seeds[k]]:
            distance[seeds[k]] = seed_cost[k]
            heap, size = heap_push(heap, size, seed_cost[k], 0.0, seeds[k])
    done = np.zeros(count, dtype=np.uint8)
    while size > 0:
        r = heap_pop(heap, size)
        size -= 1
        if done[r]:
            continue
        done[r] = 1
        for k in range(region_first[r], region_first[r + 1]):
            s = region_to[k]
            d = distance[r] + region_cost[k]
            if d < distance[s]:
                distance[s] = d
                heap, size = heap_push(heap, size, d, 0.0, s)
    return distance


# --- a request's start and goal -----------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Endpoints:
    """A request's start and goal joined to the graph (node ids N = start, N + 1 = goal).

    Attributes:
        start_cell, goal_cell: flat map cells.
        start, goal: their node ids, N and N + 1 for a graph of N nodes.
        start_to: nodes of the start's cluster it reaches inside the cluster.
        start_cost: [cells] exact in-cluster cost to each of them.
        goal_cost: (N,) [cells] in-cluster cost from each node to the goal (inf: no arc).
        direct_cost: [cells] start to goal inside one cluster (inf: not in one, or cut off).
    """

    start_cell: int
    goal_cell: int
    start: int
    goal: int
    start_to: np.ndarray
    start_cost: np.ndarray
    goal_cost: np.ndarray
    direct_cost: float


@njit(cache=True, nogil=True)
def _costs_from(free, width, x0, y0, box_width, box_height, source, node_cell, first, last,
                extra, g_cost, parent, closed, is_target, heap):
    """In-cluster costs from ``source`` to nodes first..last-1 and to cell ``extra`` (-1:
    none): (costs (inf where unreachable), cost to extra, heap)."""
    for k in range(box_width * box_height):
        is_target[k] = 0
    targets = 0
    for v in range(first, last):
        local = (node_cell[v] // width - y0) * box_width + node_cell[v] % width - x0
        if is_target[local] == 0:
            is_target[local] = 1
            targets += 1
    if extra >= 0:
        local = (extra // width - y0) * box_width + extra % width - x0
        if is_target[local] == 0:
            is_target[local] = 1
            targets += 1
    heap, _expanded = box_search(free, width, x0, y0, box_width, box_height, source, -1,
                                 is_target, targets, g_cost, parent, closed, heap)
    costs = np.full(last - first, np.inf)
    for v in range(first, last):
        local = (node_cell[v] // width - y0) * box_width + node_cell[v] % width - x0
        if closed[local]:
            costs[v - first] = g_cost[local]
    to_extra = np.inf
    if extra >= 0:
        local = (extra // width - y0) * box_width + extra % width - x0
        if closed[local]:
            to_extra = g_cost[local]
    return costs, to_extra, heap


def insert_endpoints(grid: PlanningGrid, graph: ClusterGraph, start: int,
                     goal: int) -> Endpoints:
    """Join flat cells ``start`` and ``goal`` to the graph through their clusters."""
    size = graph.cluster_size
    scratch = size * size
    g_cost, parent = np.empty(scratch), np.empty(scratch, dtype=np.int64)
    closed, is_target = np.empty(scratch, dtype=np.uint8), np.empty(scratch, dtype=np.uint8)
    heap = np.empty(HEAP_ENTRY * 4 * scratch)
    start_cluster, goal_cluster = graph.cluster_of(start), graph.cluster_of(goal)
    first, last = graph.cluster_first[start_cluster], graph.cluster_first[start_cluster + 1]
    costs, direct, heap = _costs_from(
        grid.free_mask, graph.width, *graph.box(start_cluster), start, graph.node_cell, first,
        last, goal if goal_cluster == start_cluster else -1, g_cost, parent, closed, is_target,
        heap)
    reached = np.isfinite(costs)
    start_to = np.arange(first, last, dtype=np.int64)[reached]
    first, last = graph.cluster_first[goal_cluster], graph.cluster_first[goal_cluster + 1]
    to_goal, _none, heap = _costs_from(grid.free_mask, graph.width, *graph.box(goal_cluster),
                                       goal, graph.node_cell, first, last, -1, g_cost, parent,
                                       closed, is_target, heap)
    goal_cost = np.full(graph.nodes, np.inf)
    goal_cost[first:last] = to_goal  # in-cluster costs are symmetric
    return Endpoints(int(start), int(goal), graph.nodes, graph.nodes + 1, start_to,
                     costs[reached], goal_cost, float(direct))


# --- back to the grid ---------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _box_path(free, width, x0, y0, box_width, box_height, source, goal, g_cost, parent, closed,
              is_target, heap, out, m):
    """Append the cells after ``source`` of the in-box A* path to ``goal`` to out[m:]."""
    if source == goal:
        return m, heap
    heap, _expanded = box_search(free, width, x0, y0, box_width, box_height, source, goal,
                                 is_target, 0, g_cost, parent, closed, heap)
    local = (goal // width - y0) * box_width + goal % width - x0
    count = 0
    k = local
    while parent[k] >= 0:
        count += 1
        k = parent[k]
    k = local
    for step in range(count - 1, -1, -1):
        out[m + step] = (k // box_width + y0) * width + k % box_width + x0
        k = parent[k]
    return m + count, heap


def refine(grid: PlanningGrid, graph: ClusterGraph, endpoints: Endpoints,
           tour: np.ndarray) -> np.ndarray:
    """The flat grid cells of a graph tour (node ids, start first, goal last): each arc inside
    a cluster becomes that cluster's shortest path (an in-cluster A*, the arc's exact cost),
    each arc across a border the step between its two cells."""
    cells = np.concatenate([graph.node_cell, [endpoints.start_cell, endpoints.goal_cell]])[tour]
    scratch = graph.cluster_size ** 2
    g_cost, parent = np.empty(scratch), np.empty(scratch, dtype=np.int64)
    closed, is_target = np.empty(scratch, dtype=np.uint8), np.zeros(scratch, dtype=np.uint8)
    heap = np.empty(HEAP_ENTRY * 4 * scratch)
    buffer = np.empty(2 * scratch, dtype=np.int64)
    pieces = [cells[:1]]
    for k in range(1, len(cells)):
        a, b = int(cells[k - 1]), int(cells[k])
        cluster = graph.cluster_of(a)
        if cluster != graph.cluster_of(b):
            pieces.append(cells[k:k + 1])
            continue
        m, heap = _box_path(grid.free_mask, graph.width, *graph.box(cluster), a, b, g_cost,
                            parent, closed, is_target, heap, buffer, 0)
        pieces.append(buffer[:m].copy())
    return np.concatenate(pieces)
