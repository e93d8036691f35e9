"""wmr_planner.aco_graph (aco on a map's cluster graph): valid, near the A* optimum, seeded,
budgeted, warm-startable, and per-request memory that does not grow with the map.

The colony is forced onto the graph on small maps with ``max_grid_cells=0``; the optimum is
wmr_planner.astar (itself checked against networkx and Moving AI in test_astar.py).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import tracemalloc

import numpy as np
import pytest

from wmr_planner import aco, astar
from wmr_planner.abstraction import cluster_graph
from wmr_planner.aco import AcoParams
from wmr_planner.errors import NoValidPath, PlannerTimedOut
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import office_floor
from wmr_planner.pheromone import Trail, TrailStore
from wmr_planner.result import Budget

from support.planning import assert_valid_grid_path

GRAPH = AcoParams(max_grid_cells=0, cluster_size=8)


def random_case(rng: np.random.Generator, size: int = 48):
    lethal = rng.random((size, size)) < rng.uniform(0.05, 0.3)
    grid = PlanningGrid.from_lethal(lethal, resolution=0.1)
    free = np.argwhere(~grid.blocked)
    while True:
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        if grid.connected((sx, sy), (gx, gy)) and abs(sx - gx) + abs(sy - gy) > size // 2:
            return grid, (int(sx), int(sy)), (int(gx), int(gy))


@pytest.mark.unit
def test_valid_and_near_optimal_on_random_maps() -> None:
    rng = np.random.default_rng(11)
    ratios = []
    for case in range(40):
        grid, start, goal = random_case(rng)
        result = aco.plan(grid, start, goal, params=GRAPH, seed=case)
        assert_valid_grid_path(grid, result.cells, start, goal)
        assert result.length == pytest.approx(
            np.hypot(*np.diff(result.cells, axis=0).T).sum() * grid.resolution)
        optimum = astar.plan(grid, start, goal).length
        assert result.length >= optimum - 1e-9
        ratios.append(result.length / optimum)
        assert result.pheromone_cell_size == 8
        assert result.pheromone.shape == (6, 6)  # 48 / 8 clusters a side
    assert np.mean(ratios) <= 1.02 and max(ratios) <= 1.10


@pytest.mark.unit
def test_near_optimal_on_a_small_office_floor() -> None:
    """Rooms and doors: the colony must find which doors lead to the goal."""
    grid = PlanningGrid(office_floor(40.0, 30.0, 0.1, seed=2), robot_radius=0.22)
    rng = np.random.default_rng(4)
    labels = grid.components
    free = np.argwhere(labels == np.bincount(labels[labels >= 0]).argmax())
    ratios = []
    while len(ratios) < 5:
        (sy, sx), (gy, gx) = free[rng.integers(0, len(free), 2)]
        if np.hypot(sx - gx, sy - gy) < 200:
            continue
        result = aco.plan(grid, (sx, sy), (gx, gy), params=AcoParams(max_grid_cells=0),
                          seed=len(ratios))
        ratios.append(result.length / astar.plan(grid, (sx, sy), (gx, gy)).length)
    assert min(ratios) >= 1.0 - 1e-9 and np.mean(ratios) <= 1.01 and max(ratios) <= 1.03


@pytest.mark.unit
def test_same_seed_same_plan() -> None:
    grid, start, goal = random_case(np.random.default_rng(3), size=96)
    params = AcoParams(max_grid_cells=0, cluster_size=8, ants=2, local_search=False,
                       graph_stall_iterations=3)
    first = aco.plan(grid, start, goal, params=params, seed=5)
    again = aco.plan(grid, start, goal, params=params, seed=5)
    np.testing.assert_array_equal(first.cells, again.cells)
    assert first.best_lengths == again.best_lengths
    np.testing.assert_array_equal(first.pheromone, again.pheromone)
    others = {aco.plan(grid, start, goal, params=params, seed=s).best_lengths
              for s in range(6, 14)}
    assert len(others | {first.best_lengths}) > 1


@pytest.mark.unit
@pytest.mark.parametrize('stall', [2, 5])
def test_the_graph_colony_stops_after_graph_stall_iterations_without_a_shorter_tour(
        stall: int) -> None:
    """Its own stall count, not the grid colony's stall_iterations (kept at 50 here)."""
    grid, start, goal = random_case(np.random.default_rng(6), size=96)
    params = AcoParams(max_grid_cells=0, cluster_size=8, stall_iterations=50,
                       graph_stall_iterations=stall)
    result = aco.plan(grid, start, goal, params=params, seed=2)
    history = result.best_lengths
    assert result.stop_reason == 'converged'
    assert len(history) == result.iterations > stall
    assert len(set(history[-stall - 1:])) == 1  # the last `stall` iterations found nothing
    assert len(history) == stall + 1 or history[-stall - 2] > history[-1]
    with pytest.raises(ValueError, match='graph_stall_iterations must be >= 1'):
        AcoParams(graph_stall_iterations=0)


@pytest.mark.unit
def test_pheromone_stays_within_mmas_bounds() -> None:
    grid, start, goal = random_case(np.random.default_rng(8))
    params = AcoParams(max_grid_cells=0, cluster_size=8, rho=0.3, tau_ratio=10.0)
    result = aco.plan(grid, start, goal, params=params, seed=1)
    graph = cluster_graph(grid, 8)
    tau = result.trail.values
    best_cells = result.best_lengths[-1] / grid.resolution
    tau_max = 1.0 / (params.rho * best_cells)
    assert tau.size > graph.arcs
    assert tau.max() <= tau_max * (1 + 1e-9) and tau.min() >= tau_max / 10.0 * (1 - 1e-9)


@pytest.mark.unit
def test_unreachable_budget_and_stop() -> None:
    lethal = np.zeros((40, 40), dtype=bool)
    lethal[20, :] = True
    grid = PlanningGrid.from_lethal(lethal)
    with pytest.raises(NoValidPath, match='not reachable'):
        aco.plan(grid, (0, 0), (39, 39), params=GRAPH)
    grid, start, goal = random_case(np.random.default_rng(5))
    cluster_graph(grid, 8)  # the map's graph exists: only the request's own work is timed
    with pytest.raises(PlannerTimedOut, match='ran out of time|time limit after 0 iterations'):
        aco.plan(grid, start, goal, params=GRAPH, budget=Budget(time_limit=0.0))
    calls = []

    def stop_after_two() -> bool:
        calls.append(1)
        return len(calls) > 2

    result = aco.plan(grid, start, goal, params=AcoParams(max_grid_cells=0, cluster_size=8,
                                                          graph_stall_iterations=100),
                      budget=Budget(should_stop=stop_after_two), seed=1)
    # the callable is also polled while the endpoints join the graph: one or two iterations
    assert result.stop_reason == 'stopped' and 1 <= result.iterations <= 2
    assert_valid_grid_path(grid, result.cells, start, goal)


@pytest.mark.unit
def test_warm_start_on_the_same_and_on_a_changed_map() -> None:
    """A trail from an earlier colony starts the next one: same map, same graph arcs; after the
    map changed, every arc joining the same two cells keeps its pheromone, new arcs start at
    the trail's tau_max. A warm colony's first tour is no longer than a cold one's."""
    grid = PlanningGrid(office_floor(30.0, 20.0, 0.1, seed=5), robot_radius=0.2)
    start, goal = (20, 20), (280, 180)
    params = AcoParams(max_grid_cells=0, cluster_size=16)
    cold = aco.plan(grid, start, goal, params=params, seed=3)
    trail = cold.trail
    assert isinstance(trail, Trail) and trail.kind == 'arcs'
    warm = aco.plan(grid, start, goal, params=params, seed=3, warm_start=trail)
    assert warm.best_lengths[0] <= cold.best_lengths[0] + 1e-9
    assert_valid_grid_path(grid, warm.cells, start, goal)

    changed = grid.occupancy.data.copy()
    changed[95:105, 140:160] = 100  # a crate appears
    moved = PlanningGrid(type(grid.occupancy)(changed, grid.resolution, grid.occupancy.origin),
                         robot_radius=0.2)
    old_graph, new_graph = cluster_graph(grid, 16), cluster_graph(moved, 16)
    replanned = aco.plan(moved, start, goal, params=params, seed=3, warm_start=trail)
    assert_valid_grid_path(moved, replanned.cells, start, goal)
    # arcs of the new graph found in the old one carry the old pheromone
    from wmr_planner.abstraction import insert_endpoints

    endpoints = insert_endpoints(moved, new_graph, start[1] * moved.width + start[0],
                                 goal[1] * moved.width + goal[0])
    values = trail.arc_values(new_graph, endpoints)
    old_keys = {(int(old_graph.node_cell[t]), int(old_graph.node_cell[h])): trail.values[a]
                for a, (t, h) in enumerate(zip(old_graph.arc_tail, old_graph.arc_to))}
    matched = 0
    for a, (t, h) in enumerate(zip(new_graph.arc_tail, new_graph.arc_to)):
        key = (int(new_graph.node_cell[t]), int(new_graph.node_cell[h]))
        if key in old_keys:
            assert values[a] == old_keys[key]
            matched += 1
        else:
            assert values[a] == trail.tau_max
    assert matched > 0.8 * new_graph.arcs
    # a cell trail does not fit a graph colony (and the other way round): a cold start
    assert not Trail.of_cells(grid.width, grid.height, 0, 1, np.ones(grid.cells)).fits(new_graph)


@pytest.mark.unit
def test_trail_store_keeps_the_latest_per_goal_and_is_bounded() -> None:
    store = TrailStore(capacity=2)
    trails = [Trail.of_cells(4, 4, 0, goal, np.full(16, float(goal))) for goal in (1, 2, 3)]
    for trail in trails:
        store.put(trail)
    assert len(store) == 2 and store.get(1) is None and store.get(3) is trails[2]
    store.put(Trail.of_cells(4, 4, 0, 3, np.zeros(16)))
    assert store.get(3).values.max() == 0.0


@pytest.mark.unit
def test_per_request_memory_does_not_grow_with_the_map() -> None:
    """After the map is prepared, a request allocates in proportion to the abstract graph
    (nodes, arcs: about 1/14 of the cells here) and the path, not to the map: a few bytes per
    map cell where the grid colony needs about 100 and a single float per cell would be 8."""
    grid = PlanningGrid(office_floor(60.0, 40.0, 0.04, seed=1), robot_radius=0.2)
    graph = cluster_graph(grid, 32)  # per-map work, done at load
    labels = grid.components
    free = np.argwhere(labels == np.bincount(labels[labels >= 0]).argmax())
    start, goal = tuple(free[0][::-1]), tuple(free[-1][::-1])
    tracemalloc.start()
    result = aco.plan(grid, start, goal, params=AcoParams(max_grid_cells=0), seed=1)
    _current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(result.cells) > 1000
    assert peak < 48 * (graph.nodes + graph.arcs) + 1024 * len(result.cells), peak
    assert peak < 4 * grid.cells, f'{peak} bytes for a map of {grid.cells} cells'


@pytest.mark.slow  # an interpreter of its own, for a clean peak RSS
def test_four_concurrent_requests_on_a_large_map_stay_within_memory() -> None:
    """The process's peak RSS (ru_maxrss) after the map is ready, then after four concurrent
    aco requests on a 9M-cell floor: the requests add a few tens of MB, where four grid
    colonies would add about 3.6 GB."""
    code = textwrap.dedent('''
        import resource, threading
        import numpy as np
        from wmr_planner.aco import AcoParams
        from wmr_planner.grid import PlanningGrid
        from wmr_planner.maps import office_floor
        from wmr_planner.planning import plan_path, prepare, warm_up
        warm_up()
        grid = PlanningGrid(office_floor(150.0, 150.0, 0.05, seed=2), robot_radius=0.22)
        prepare(grid)
        labels = grid.components
        free = np.argwhere(labels == np.bincount(labels[labels >= 0]).argmax())
        rng = np.random.default_rng(0)
        cell = lambda k: grid.cell_to_world(tuple(free[k][::-1]))
        pairs = [(cell(i), cell(j)) for i, j in rng.integers(0, len(free), (4, 2))]
        ready = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        results = []
        threads = [threading.Thread(target=lambda a=a, b=b: results.append(
            plan_path(grid, a, b, seed=1).raw_length)) for a, b in pairs]
        for thread in threads: thread.start()
        for thread in threads: thread.join()
        after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print(grid.cells, ready, after, len(results))
        ''')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    cells, ready, after, answered = (int(v) for v in done.stdout.split()[-4:])
    assert cells == 9_000_000 and answered == 4
    assert (after - ready) * 1024 < 200 * 2**20, (ready, after)  # KiB -> bytes: < 200 MB
