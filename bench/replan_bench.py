"""Replanning after the map changed: the colony warm-started from its pheromone against cold.

Issue 12 asks to measure ACO's claimed strength in changing environments. For each map the
benchmark plans start -> goal once (the trail), then blocks the planned route: a disc of
``BLOCKER`` m radius on the route's midpoint, as the planner's obstacle layer marks it after a
scan. The robot has meanwhile driven ``DRIVEN`` of the way; from there it replans to the same
goal on the changed map, for every seed:

- ``cold``: uniform pheromone (``warm_start=None``), what a planner without memory does;
- ``warm``: starting from the first colony's trail (``wmr_planner.pheromone.Trail``, carried
  over to the changed map by cell), what the planner node does with ``aco.warm_start``;
- ``astar`` (baseline): A* on the same changed map, the shortest 8-connected grid path, the
  length both colonies are measured against.

Maps: the thesis's 20 x 20 map of 1 m cells (5 obstacles, seed 1), a 40 m box map of 0.5 m
cells (80 x 80, the size of the dynamic test scenarios) and a 160 m box map of 0.5 m cells
(320 x 320 = 102 400 cells, above ``aco.max_grid_cells``: the colony walks the cluster graph,
which the changed map has to be rebuilt for; its build time is printed apart, it is the same
for warm and cold). Times are wall time of ``plan_path`` (search and smoothing), medians over
the seeds; lengths are the raw grid path's (``raw_length``) and the smoothed plan's. Ratios
are warm / cold in the same run; absolute times depend on the machine.

    python bench/replan_bench.py [--seeds N] [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from wmr_planner.grid import OccupancyGrid, PlanningGrid
from wmr_planner.maps import THESIS_ROBOT_RADIUS, rasterise_circles, thesis_scenario
from wmr_planner.planning import plan_path, prepare, warm_up
from wmr_sim.scenario_gen import box_map

BLOCKER = 1.0  # [m] radius of the disc put on the route
DRIVEN = 0.3  # share of the first plan's length driven before the replan
OCCUPIED = 100


def along(points: np.ndarray, share: float) -> np.ndarray:
    """The point ``share`` of the way along a polyline."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    target = share * steps.sum()
    cumulative = np.concatenate(([0.0], np.cumsum(steps)))
    k = int(np.searchsorted(cumulative, target, side='right') - 1)
    k = min(k, len(steps) - 1)
    fraction = (target - cumulative[k]) / steps[k] if steps[k] > 0 else 0.0
    return points[k] + fraction * (points[k + 1] - points[k])


def blocked_copy(occupancy: OccupancyGrid, centre: np.ndarray, radius: float) -> OccupancyGrid:
    """The map with a disc of occupied cells added (cells whose centre is inside it)."""
    height, width = occupancy.data.shape
    disc = rasterise_circles(width, height, occupancy.resolution, occupancy.origin,
                             [(float(centre[0]), float(centre[1]), radius)])
    data = np.where(disc == OCCUPIED, OCCUPIED, occupancy.data).astype(np.int8)
    return OccupancyGrid(data, occupancy.resolution, occupancy.origin)


def maps(quick: bool):
    thesis = thesis_scenario()
    yield 'thesis 20 x 20 (1 m)', thesis.occupancy, thesis.start, thesis.goal, \
        THESIS_ROBOT_RADIUS
    rng = np.random.default_rng(7)
    boxes = box_map(rng, size=(40.0, 40.0), resolution=0.5, boxes=16, box_size=(1.0, 4.0),
                    keep_free=((1.5, 1.5), (38.5, 38.5)), robot_radius=0.3)
    yield 'boxes 80 x 80 (0.5 m)', boxes.occupancy(), (1.5, 1.5), (38.5, 38.5), 0.3
    if not quick:
        rng = np.random.default_rng(8)
        large = box_map(rng, size=(160.0, 160.0), resolution=0.5, boxes=200,
                        box_size=(1.0, 6.0), keep_free=((1.5, 1.5), (158.5, 158.5)),
                        robot_radius=0.3)
        yield 'boxes 320 x 320 (0.5 m, cluster graph)', large.occupancy(), (1.5, 1.5), \
            (158.5, 158.5), 0.3


def timed(grid, start, goal, **kwargs):
    began = time.perf_counter()
    plan = plan_path(grid, start, goal, **kwargs)
    return time.perf_counter() - began, plan


def run_map(name, occupancy, start, goal, radius, seeds):
    grid = PlanningGrid(occupancy, radius)
    prepare(grid)
    first = plan_path(grid, start, goal, planner='aco', seed=0)
    trail = first.result.trail
    blocker = along(first.points, 0.5)
    robot = along(first.points, DRIVEN)
    changed = PlanningGrid(blocked_copy(occupancy, blocker, BLOCKER), radius)
    began = time.perf_counter()
    built = prepare(changed)
    build_time = time.perf_counter() - began
    astar_time, astar = timed(changed, tuple(robot), goal, planner='astar')
    rows = {'cold': [], 'warm': []}
    for seed in range(seeds):
        for kind in ('cold', 'warm'):
            seconds, plan = timed(changed, tuple(robot), goal, planner='aco', seed=seed,
                                  warm_start=trail if kind == 'warm' else None)
            rows[kind].append((seconds, plan.raw_length, plan.length, plan.result.iterations))
    print(f'\n{name}: first plan {first.length:.2f} m; blocker r = {BLOCKER} m at '
          f'({blocker[0]:.2f}, {blocker[1]:.2f}); replanning from ({robot[0]:.2f}, '
          f'{robot[1]:.2f}); changed map prepared in {build_time * 1e3:.1f} ms '
          f'({", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in built.items())})')
    print(f'  astar (baseline): {astar_time * 1e3:8.2f} ms, raw {astar.raw_length:7.2f} m, '
          f'smoothed {astar.length:7.2f} m')
    medians = {}
    for kind, values in rows.items():
        seconds, raw, smooth, iterations = (statistics.median(v) for v in zip(*values))
        worst = max(v[0] for v in values)
        medians[kind] = (seconds, raw, smooth)
        print(f'  {kind:4s} aco ({seeds} seeds): median {seconds * 1e3:8.2f} ms (max '
              f'{worst * 1e3:.2f}), raw {raw:7.2f} m ({raw / astar.raw_length:.3f} x A*), '
              f'smoothed {smooth:7.2f} m, {iterations:.0f} iterations')
    cold, warm = medians['cold'], medians['warm']
    print(f'  warm / cold, same run: time {warm[0] / cold[0]:.2f} x, raw length '
          f'{warm[1] / cold[1]:.3f} x, smoothed length {warm[2] / cold[2]:.3f} x')
    return medians


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=20, help='colony seeds per case')
    parser.add_argument('--quick', action='store_true',
                        help='3 seeds, the two small maps (for the test)')
    args = parser.parse_args(argv)
    seeds = 3 if args.quick else args.seeds
    warm_up()
    results = {name: run_map(name, occupancy, start, goal, radius, seeds)
               for name, occupancy, start, goal, radius in maps(args.quick)}
    ratios = ', '.join(f'{name.split(" (")[0]} {m["warm"][0] / m["cold"][0]:.2f} x'
                       for name, m in results.items())
    print(f'\nClosing note: warm / cold median replanning time, same run: {ratios}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
