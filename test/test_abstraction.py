"""wmr_planner.abstraction: the cluster graph against networkx on small maps.

Arc costs are checked against networkx's Dijkstra on the cluster's own cells (the same
8-connected, no-corner-cutting graph built independently in support.references.networkx_grid),
connectivity and graph distances against the whole grid's.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from wmr_planner.abstraction import cluster_graph, insert_endpoints, refine
from wmr_planner.errors import PlannerTimedOut
from wmr_planner.grid import PlanningGrid, path_length
from wmr_planner.maps import office_floor
from wmr_planner.result import Budget

from support.references import networkx_grid

pytestmark = pytest.mark.unit


def random_grid(seed: int, shape=(37, 45), density: float = 0.25) -> PlanningGrid:
    rng = np.random.default_rng(seed)
    lethal = rng.random(shape) < density * rng.uniform(0.3, 1.0)
    return PlanningGrid.from_lethal(lethal, resolution=0.1)


def graph_distance(graph, endpoints) -> tuple[float, np.ndarray]:
    """Shortest start-goal distance over the graph with its endpoints (scipy), and the tour."""
    n = graph.nodes
    tails = np.repeat(np.arange(n), np.diff(graph.arc_first))
    goal_arcs = np.nonzero(np.isfinite(endpoints.goal_cost))[0]
    rows = np.concatenate([tails, np.full(endpoints.start_to.size, n), goal_arcs])
    cols = np.concatenate([graph.arc_to, endpoints.start_to, np.full(goal_arcs.size, n + 1)])
    weights = np.concatenate([graph.arc_cost, endpoints.start_cost,
                              endpoints.goal_cost[goal_arcs]])
    if math.isfinite(endpoints.direct_cost):
        rows, cols = np.append(rows, n), np.append(cols, n + 1)
        weights = np.append(weights, endpoints.direct_cost)
    # zero-cost arcs (start on a node) would vanish from a sparse matrix: nudge them up
    matrix = csr_matrix((np.maximum(weights, 1e-12), (rows, cols)), shape=(n + 2, n + 2))
    distance, predecessors = dijkstra(matrix, indices=n, return_predecessors=True)
    if not math.isfinite(distance[n + 1]):
        return math.inf, np.empty(0, dtype=np.int64)
    tour = [n + 1]
    while tour[-1] != n:
        tour.append(predecessors[tour[-1]])
    return float(distance[n + 1]), np.array(tour[::-1], dtype=np.int64)


@pytest.mark.parametrize('seed', range(6))
def test_arc_costs_are_exact_shortest_paths_inside_the_cluster(seed: int) -> None:
    assert_exact_arcs(random_grid(seed), 8)


def serpentine_grid(size: int) -> PlanningGrid:
    """Three clusters side by side; the middle one is a serpentine (walls on every other
    column, open at alternate ends), so the way between its left and right entrances is about
    size^2 / 2 cells long, far beyond the few cluster widths a straight crossing costs."""
    lethal = np.zeros((size, 3 * size), dtype=bool)
    for column in range(1, size - 1, 2):
        lethal[:, size + column] = True
        lethal[0 if column % 4 == 1 else size - 1, size + column] = False
    return PlanningGrid.from_lethal(lethal)


def test_arc_costs_are_exact_in_a_cluster_whose_paths_wind() -> None:
    grid = serpentine_grid(16)
    graph = cluster_graph(grid, 16)
    assert graph.arc_cost.max() > 3 * 16 + 3  # longer than a bucket queue sized by the side
    assert_exact_arcs(grid, 16)


def assert_exact_arcs(grid: PlanningGrid, size: int) -> None:
    graph = cluster_graph(grid, size)
    whole = networkx_grid(grid.blocked)
    for u in range(graph.nodes):
        ux, uy = int(graph.node_cell[u] % grid.width), int(graph.node_cell[u] // grid.width)
        for a in range(graph.arc_first[u], graph.arc_first[u + 1]):
            v = graph.arc_to[a]
            vx, vy = int(graph.node_cell[v] % grid.width), int(graph.node_cell[v] // grid.width)
            assert graph.arc_tail[a] == u and graph.arc_to[graph.arc_reverse[a]] == u
            assert graph.arc_cost[graph.arc_reverse[a]] == graph.arc_cost[a]
            if graph.node_cluster[u] != graph.node_cluster[v]:  # a transition: one step across
                assert abs(ux - vx) + abs(uy - vy) == 1 and graph.arc_cost[a] == 1.0
                assert (ux // size, uy // size) != (vx // size, vy // size)
                continue
            x0, y0 = ux // size * size, uy // size * size
            inside = whole.subgraph([(x, y) for (x, y) in whole.nodes
                                     if x0 <= x < x0 + size and y0 <= y < y0 + size])
            expected = nx.dijkstra_path_length(inside, (ux, uy), (vx, vy))
            assert graph.arc_cost[a] == pytest.approx(expected, abs=1e-9)
        # no arc is missing: every other node of the cluster reachable inside it has one
        cluster = graph.node_cluster[u]
        x0, y0 = ux // size * size, uy // size * size
        inside = whole.subgraph([(x, y) for (x, y) in whole.nodes
                                 if x0 <= x < x0 + size and y0 <= y < y0 + size])
        reachable = nx.node_connected_component(inside, (ux, uy))
        linked = {int(graph.arc_to[a]) for a in range(graph.arc_first[u], graph.arc_first[u + 1])}
        for v in range(graph.cluster_first[cluster], graph.cluster_first[cluster + 1]):
            vx, vy = int(graph.node_cell[v] % grid.width), int(graph.node_cell[v] // grid.width)
            if v != u:
                assert (v in linked) == ((vx, vy) in reachable)


@pytest.mark.parametrize('seed', range(8))
def test_connected_exactly_when_the_grid_is_and_never_shorter(seed: int) -> None:
    """Every grid path crosses borders through entrances, so the graph joins two cells exactly
    when the grid does; a graph path is a grid path, so it is never shorter than the optimum,
    and its refinement is a valid grid path of the graph's length."""
    grid = random_grid(100 + seed, shape=(41, 53), density=0.35)
    graph = cluster_graph(grid, 6 + seed % 4)
    whole = networkx_grid(grid.blocked)
    rng = np.random.default_rng(seed)
    free = np.argwhere(~grid.blocked)
    checked = connected = 0
    for _ in range(25):
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        start, goal = sy * grid.width + sx, gy * grid.width + gx
        endpoints = insert_endpoints(grid, graph, int(start), int(goal))
        cost, tour = graph_distance(graph, endpoints)
        joined = nx.has_path(whole, (sx, sy), (gx, gy))
        assert math.isfinite(cost) == joined
        checked += 1
        if not joined:
            continue
        connected += 1
        optimum = nx.dijkstra_path_length(whole, (sx, sy), (gx, gy))
        assert cost >= optimum - 1e-9
        cells = refine(grid, graph, endpoints, tour)
        xy = grid.flat_to_cells(cells)
        assert tuple(xy[0]) == (sx, sy) and tuple(xy[-1]) == (gx, gy)
        steps = np.abs(np.diff(xy, axis=0))
        assert steps.max(initial=1) == 1
        assert not grid.blocked[xy[:, 1], xy[:, 0]].any()
        for (x0, y0), (x1, y1) in zip(xy[:-1], xy[1:]):
            if x0 != x1 and y0 != y1:
                assert not grid.blocked[y0, x1] and not grid.blocked[y1, x0], 'corner cut'
        assert path_length(xy) == pytest.approx(cost, abs=1e-9)
    assert checked == 25 and connected >= 10


def test_regions_are_the_nodes_that_reach_each_other_inside_a_cluster() -> None:
    grid = random_grid(7, density=0.4)
    graph = cluster_graph(grid, 8)
    tails = graph.arc_tail
    inside = graph.node_cluster[tails] == graph.node_cluster[graph.arc_to]
    # an arc inside a cluster joins one region; across a border, two regions the coarse
    # graph joins
    assert (graph.node_region[tails[inside]] == graph.node_region[graph.arc_to[inside]]).all()
    coarse = {(int(a), int(b)) for a in range(graph.regions)
              for b in graph.region_to[graph.region_first[a]:graph.region_first[a + 1]]}
    for t, h in zip(tails[~inside], graph.arc_to[~inside]):
        assert (int(graph.node_region[t]), int(graph.node_region[h])) in coarse
    # nodes of one region are all in one cluster
    for region in range(graph.regions):
        assert np.unique(graph.node_cluster[graph.node_region == region]).size == 1


def test_near_optimal_on_an_office_floor() -> None:
    """A small instance of the benchmark floor: graph distances within a few percent of the
    grid optimum (the forced crossing points cost a few cells per border)."""
    grid = PlanningGrid(office_floor(30.0, 20.0, 0.1, seed=3), robot_radius=0.22)
    graph = cluster_graph(grid, 16)
    rng = np.random.default_rng(3)
    free = np.argwhere(~grid.blocked)
    labels = grid.components
    ratios = []
    whole = None
    while len(ratios) < 6:
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        if labels[sy, sx] != labels[gy, gx] or math.hypot(sx - gx, sy - gy) < 150:
            continue
        whole = whole or networkx_grid(grid.blocked)
        optimum = nx.astar_path_length(whole, (sx, sy), (gx, gy),
                                       heuristic=lambda a, b: math.dist(a, b))
        endpoints = insert_endpoints(grid, graph, sy * grid.width + sx, gy * grid.width + gx)
        cost, _tour = graph_distance(graph, endpoints)
        ratios.append(cost / optimum)
    assert min(ratios) >= 1.0 - 1e-9 and max(ratios) <= 1.05


def test_building_runs_under_the_budget_and_is_kept() -> None:
    grid = PlanningGrid(office_floor(40.0, 40.0, 0.1, seed=1), robot_radius=0.2)
    with pytest.raises(PlannerTimedOut, match='building the cluster graph of the map'):
        cluster_graph(grid, 16, Budget(time_limit=0.0))
    with pytest.raises(PlannerTimedOut, match='was stopped'):
        cluster_graph(grid, 16, Budget(should_stop=lambda: True))
    graph = cluster_graph(grid, 16)
    assert cluster_graph(grid, 16) is graph  # built once per grid and cluster size
    assert cluster_graph(grid, 20) is not graph
    with pytest.raises(ValueError, match='cluster_size must be >= 2'):
        cluster_graph(grid, 1)
