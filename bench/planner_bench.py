"""Planner quality and speed: default ``aco`` against ``astar`` (the optimum), measured in one run.

Suites (all planned from a cell to a cell on the un-smoothed grid, raw lengths):

- thesis: the thesis scenarios, 1..10 obstacles x map seeds 1..10 (colony seed = map seed);
- circles: 100 x 100 maps of 1 m cells with 30 random circles (radius 2-6 m), corner to corner;
- movingai: the 409 scenarios of the Moving AI sample (data/movingai);
- real maps (issue 11): Nav2's depot and warehouse (data/maps) and a generated 200 x 200 m office
  floor of 16M cells (``wmr_planner.maps.office_floor``, seed 1), robot_radius 0.22 m, default
  parameters, 10 seeded far pairs each (start and goal at least half the map's diagonal apart,
  in its largest region), every request through ``plan_path`` under the default 5 s budget:
  map-ready time (load, inflation, regions, cluster graph), ``aco`` and ``astar`` median/max
  time, raw length / the 8-connected optimum (A*'s) and driven length / A*'s driven length
  (the same smoothing), the budget overrun on the hardest pairs with a 50 ms budget and with a
  stop callable after 50 ms, and the bench process's peak RSS; then a planner process on the
  16M floor answering 4 concurrent ``aco`` requests, then 4 concurrent ``astar`` ones, with its
  peak RSS (VmHWM of /proc/<pid>/status) before and after.

For each suite it prints the raw-length ratio to the A* optimum (mean, worst, share optimal) and
the median planning time, for ``aco``, ``aco_thesis`` (step limit 5 x the map side: 100 on the
thesis map, as the thesis's), two ablations of ``aco`` (no local search; one ant, one
iteration), and a baseline: a plain Ant System in the PythonRobotics style (pure Python, 30
ants, 100 iterations, alpha 3, beta 5, rho 0.5, Q 100, eta = 1 / Euclidean distance to the
goal, ants die in dead ends), run on a subset because it is slow. Times are also printed as
ratios to A* in the same run; absolute times depend on the machine.

Targets: thesis mean <= 1.005, worst <= 1.03, median <= 50 ms; circles mean <= 1.02, median
<= 2 s; movingai mean <= 1.02. Real maps (issue 11): warehouse aco median <= 250 ms, worst
<= 1 s; 16M floor aco median <= 1 s, worst <= 2 s; raw mean <= 1.01 and worst <= 1.03 x the
optimum on both; driven no longer than A*'s (mean ratio <= 1.0); astar median <= 150 ms on the
warehouse and never TIMEOUT; overrun <= 50 ms; 4 concurrent requests on 16M cells < 2 GB.

    python bench/planner_bench.py [--quick]   # --quick: a smoke run, no 16M floor
    python bench/planner_bench.py --real-maps # only the real-maps suite and the 16M process
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wmr_planner import aco, aco_thesis, astar
from wmr_planner.aco import AcoParams
from wmr_planner.aco_thesis import ThesisAcoParams
from wmr_planner.errors import PlannerError, PlannerTimedOut
from wmr_planner.grid import MOTIONS, PlanningGrid
from wmr_planner.maps import (
    circle_scenario,
    load_map_yaml,
    load_movingai_map,
    load_movingai_scenarios,
    office_floor,
    thesis_scenario,
    write_map_yaml,
)
from wmr_planner.planning import plan_path, prepare, warm_up
from wmr_planner.result import Budget

MOVINGAI = Path(__file__).resolve().parent.parent / 'data' / 'movingai'
MAPS = Path(__file__).resolve().parent.parent / 'data' / 'maps'
REAL_ROBOT_RADIUS = 0.22  # [m] the real-map benchmarks
DEFAULT_BUDGET = 5.0  # [s] the planner node's default max_planning_time
TIGHT_BUDGET = 0.05  # [s] for the overrun measurement


@dataclass
class Case:
    grid: PlanningGrid
    start: tuple[int, int]
    goal: tuple[int, int]
    seed: int


@dataclass
class Tally:
    """Ratios to the optimum and planning times [s] of one planner on one suite."""

    ratios: list[float] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    failures: int = 0

    def line(self, name: str, astar_median: float) -> str:
        if not self.ratios:
            return f'  {name:<28} no successful run ({self.failures} failures)'
        ratios = np.array(self.ratios)
        median = float(np.median(self.times))
        failed = f', {self.failures} failed' if self.failures else ''
        return (f'  {name:<28} mean {ratios.mean():.5f}  worst {ratios.max():.4f}  optimal '
                f'{np.mean(ratios < 1 + 1e-9):5.1%}  median {median * 1e3:9.2f} ms '
                f'({median / astar_median:8.1f} x A*)  n={len(ratios)}{failed}')


# --- the baseline: a plain Ant System, PythonRobotics style --------------------------------

def ant_system(grid: PlanningGrid, start, goal, seed: int, ants: int = 30, iterations: int = 100,
               alpha: float = 3.0, beta: float = 5.0, rho: float = 0.5, q: float = 100.0):
    """Best length [m] found, or None; pure Python like PythonRobotics' ACOPathPlanner."""
    rng = np.random.default_rng(seed)
    width, height = grid.width, grid.height
    free = (~grid.blocked).tolist()
    pheromone = [[0.1] * width for _ in range(height)]
    moves = [(int(dx), int(dy), float(c)) for dx, dy, c in MOTIONS]
    gx, gy = goal
    best = math.inf
    for _iteration in range(iterations):
        tours = []
        for _ant in range(ants):
            x, y = start
            visited = {start}
            tour, length = [start], 0.0
            while (x, y) != goal:
                options, weights = [], []
                for dx, dy, cost in moves:
                    nx, ny = x + dx, y + dy
                    if not (0 <= nx < width and 0 <= ny < height) or not free[ny][nx] \
                            or (nx, ny) in visited:
                        continue
                    if dx and dy and not (free[y][nx] and free[ny][x]):
                        continue  # the same corner rule as every wmr planner
                    eta = 1.0 / (math.hypot(nx - gx, ny - gy) + 1e-10)
                    options.append((nx, ny, cost))
                    weights.append(pheromone[ny][nx] ** alpha * eta ** beta)
                if not options:
                    break  # dead end: this ant fails
                total = sum(weights)
                pick, k = rng.random() * total, 0
                while k < len(weights) - 1 and pick >= weights[k]:
                    pick -= weights[k]
                    k += 1
                x, y, cost = options[k]
                visited.add((x, y))
                tour.append((x, y))
                length += cost
            if (x, y) == goal:
                tours.append((tour, length))
                best = min(best, length)
        for row in pheromone:
            for k in range(width):
                row[k] *= 1.0 - rho
        for tour, length in tours:
            for x, y in tour:
                pheromone[y][x] += q / length
    return best * grid.resolution if math.isfinite(best) else None


# --- suites ----------------------------------------------------------------------------------

def thesis_cases(seeds: range) -> list[Case]:
    cases = []
    for obstacles in range(1, 11):
        for seed in seeds:
            grid = PlanningGrid(thesis_scenario(obstacles, seed).occupancy, robot_radius=0.4)
            cases.append(Case(grid, (0, 0), (19, 19), seed))
    return cases


def circle_cases(seeds: range) -> list[Case]:
    cases = []
    for seed in seeds:
        scenario = circle_scenario(100, 100, 30, seed, start=(1.5, 1.5), goal=(98.5, 98.5),
                                   radius_range=(2.0, 6.0))
        cases.append(Case(PlanningGrid(scenario.occupancy), (1, 1), (98, 98), seed))
    return cases


def movingai_cases() -> list[Case]:
    grid = PlanningGrid(load_movingai_map(MOVINGAI / 'random-32-32-20.map'))
    scenarios = load_movingai_scenarios(MOVINGAI / 'random-32-32-20-random-1.scen')
    return [Case(grid, s.start, s.goal, k) for k, s in enumerate(scenarios)]


def run_suite(name: str, cases: list[Case], baseline_every: int) -> dict[str, Tally]:
    tallies = {key: Tally() for key in ('astar', 'aco', 'aco_thesis', 'aco no local search',
                                        'aco 1 ant x 1 iteration', 'Ant System (baseline)')}
    variants = {
        'aco': lambda c: aco.plan(c.grid, c.start, c.goal, seed=c.seed),
        'aco_thesis': lambda c: aco_thesis.plan(
            c.grid, c.start, c.goal, seed=c.seed,
            params=ThesisAcoParams(max_steps=5 * max(c.grid.width, c.grid.height))),
        'aco no local search': lambda c: aco.plan(c.grid, c.start, c.goal, seed=c.seed,
                                                  params=AcoParams(local_search=False)),
        'aco 1 ant x 1 iteration': lambda c: aco.plan(
            c.grid, c.start, c.goal, seed=c.seed, params=AcoParams(ants=1, max_iterations=1)),
    }
    for k, case in enumerate(cases):
        optimum = astar.plan(case.grid, case.start, case.goal)
        tallies['astar'].ratios.append(1.0)
        tallies['astar'].times.append(optimum.planning_time)
        for key, planner in variants.items():
            try:
                result = planner(case)
            except PlannerError:
                tallies[key].failures += 1
                continue
            tallies[key].ratios.append(result.length / optimum.length)
            tallies[key].times.append(result.planning_time)
        if k % baseline_every == 0:
            began = time.perf_counter()
            length = ant_system(case.grid, case.start, case.goal, case.seed)
            elapsed = time.perf_counter() - began
            if length is None:
                tallies['Ant System (baseline)'].failures += 1
            else:
                tallies['Ant System (baseline)'].ratios.append(length / optimum.length)
                tallies['Ant System (baseline)'].times.append(elapsed)
    astar_median = float(np.median(tallies['astar'].times))
    print(f'\n{name}: {len(cases)} cases (A* median {astar_median * 1e3:.3f} ms)', flush=True)
    for key, tally in tallies.items():
        if key == 'Ant System (baseline)':
            key = f'Ant System, every {baseline_every}' if baseline_every > 1 else key
        print(tally.line(key, astar_median), flush=True)
    return tallies


# --- real maps (issue 11) --------------------------------------------------------------------

@dataclass
class RealMap:
    name: str
    grid: PlanningGrid
    ready: dict[str, float]  # [s] per part of the map's preparation
    pairs: list[tuple[tuple[float, float], tuple[float, float]]]  # map-frame start, goal [m]


def far_pairs(grid: PlanningGrid, count: int, seed: int) -> list:
    """``count`` seeded start/goal positions (cell centres) in the largest region, at least half
    the map's diagonal apart."""
    rng = np.random.default_rng(seed)
    labels = grid.components
    largest = np.bincount(labels[labels >= 0]).argmax()
    free = np.argwhere(labels == largest)
    least = 0.5 * math.hypot(grid.width, grid.height)
    pairs = []
    while len(pairs) < count:
        (ay, ax), (by, bx) = free[rng.integers(0, len(free), 2)]
        if math.hypot(ax - bx, ay - by) >= least:
            pairs.append((grid.cell_to_world((int(ax), int(ay))),
                          grid.cell_to_world((int(bx), int(by)))))
    return pairs


def load_real_map(name: str, pairs: int) -> RealMap:
    began = time.perf_counter()
    if name == 'floor':
        occupancy = office_floor(seed=1)
    else:
        occupancy = load_map_yaml(MAPS / f'{name}.yaml', 16_000_000)
    loaded = time.perf_counter()
    grid = PlanningGrid(occupancy, REAL_ROBOT_RADIUS)
    ready = {'load': loaded - began, 'inflation': time.perf_counter() - loaded}
    ready.update(prepare(grid))
    return RealMap(name, grid, ready, far_pairs(grid, pairs, seed=11))


@dataclass
class RealTally:
    times: list[float] = field(default_factory=list)  # [s] whole request
    raw: list[float] = field(default_factory=list)  # [m]
    driven: list[float] = field(default_factory=list)  # [m]
    failures: list[str] = field(default_factory=list)


def run_real_map(real: RealMap) -> dict[str, RealTally]:
    tallies = {'astar': RealTally(), 'aco': RealTally()}
    for k, (start, goal) in enumerate(real.pairs):
        for planner, tally in tallies.items():
            began = time.perf_counter()
            try:
                plan = plan_path(real.grid, start, goal, planner=planner, seed=k,
                                 budget=Budget(DEFAULT_BUDGET))
            except PlannerError as error:
                tally.failures.append(f'{type(error).__name__}: {error}')
                tally.raw.append(math.nan)
                tally.driven.append(math.nan)
                tally.times.append(time.perf_counter() - began)
                continue
            tally.times.append(time.perf_counter() - began)
            tally.raw.append(plan.raw_length)
            tally.driven.append(plan.length)
    return tallies


def overruns(real: RealMap, tallies: dict[str, RealTally]) -> tuple[float, float]:
    """[s] the largest overrun of a 50 ms budget, and of a stop callable that says stop after
    50 ms, over the three hardest pairs (by A* time), both planners (0: all within it)."""
    hardest = np.argsort(tallies['astar'].times)[-3:]
    worst_budget = worst_stop = 0.0
    for k in hardest:
        start, goal = real.pairs[k]
        for planner in ('astar', 'aco'):
            for kind in ('budget', 'stop'):
                began = time.perf_counter()
                budget = Budget(TIGHT_BUDGET) if kind == 'budget' else Budget(
                    should_stop=lambda began=began: time.perf_counter() - began > TIGHT_BUDGET)
                try:
                    plan_path(real.grid, start, goal, planner=planner, seed=int(k),
                              budget=budget)
                except PlannerTimedOut:
                    pass
                over = time.perf_counter() - began - TIGHT_BUDGET
                if kind == 'budget':
                    worst_budget = max(worst_budget, over)
                else:
                    worst_stop = max(worst_stop, over)
    return worst_budget, worst_stop


def request_map_overrun(real: RealMap) -> float:
    """[s] overrun of a 50 ms budget when the map arrives with the request: inflation and
    preparation under the budget (as the node builds a request's map; 0: within it)."""
    began = time.perf_counter()
    budget = Budget(TIGHT_BUDGET)
    try:
        grid = PlanningGrid(real.grid.occupancy, REAL_ROBOT_RADIUS, budget=budget)
        prepare(grid, budget=budget)
    except PlannerTimedOut:
        pass
    return max(time.perf_counter() - began - TIGHT_BUDGET, 0.0)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def real_maps_suite(names: list[str], pairs: int) -> dict[str, dict]:
    print(f'\nreal maps: robot_radius {REAL_ROBOT_RADIUS} m, default parameters, {pairs} seeded '
          f'far pairs each, whole requests under a {DEFAULT_BUDGET:g} s budget', flush=True)
    results = {}
    for name in names:
        real = load_real_map(name, pairs)
        tallies = run_real_map(real)
        astar_tally, aco_tally = tallies['astar'], tallies['aco']
        raw = np.array(aco_tally.raw) / np.array(astar_tally.raw)
        driven = np.array(aco_tally.driven) / np.array(astar_tally.driven)
        budget_over, stop_over = overruns(real, tallies)
        request_over = request_map_overrun(real)
        grid = real.grid
        ready = ', '.join(f'{part} {seconds:.3f} s' for part, seconds in real.ready.items())
        print(f'  {name}: {grid.width} x {grid.height} = {grid.cells / 1e6:.2f}M cells at '
              f'{grid.resolution} m; map ready in {sum(real.ready.values()):.2f} s ({ready})',
              flush=True)
        for planner, tally in tallies.items():
            times = np.array(tally.times)
            failed = f', {len(tally.failures)} failed: {tally.failures[:2]}' if tally.failures \
                else ''
            print(f'    {planner:<6} median {np.median(times) * 1e3:8.1f} ms  max '
                  f'{times.max() * 1e3:8.1f} ms{failed}', flush=True)
        print(f'    aco raw / optimum: mean {np.nanmean(raw):.5f} worst {np.nanmax(raw):.4f};  '
              f'aco driven / A* driven: mean {np.nanmean(driven):.5f} worst '
              f'{np.nanmax(driven):.4f}', flush=True)
        print(f'    overrun of a {TIGHT_BUDGET * 1e3:.0f} ms budget: {budget_over * 1e3:.1f} ms '
              f'(stop callable {stop_over * 1e3:.1f} ms, request map {request_over * 1e3:.1f} ms); '
              f'bench peak RSS {peak_rss_mb():.0f} MB', flush=True)
        results[name] = dict(tallies=tallies, raw=raw, driven=driven,
                             overrun=max(budget_over, stop_over, request_over))
    return results


def node_memory(requests: int = 4) -> dict[str, float]:
    """Peak RSS [MB] of a planner process on the 16M floor: ready, then after ``requests``
    concurrent aco requests, then after as many concurrent astar ones."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from ros_domain import lease_domain

    from wmr_msgs.srv import PlanPath
    from wmr_sim.graph import NodeGraph

    def vm_hwm(pid: int) -> float:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024.0
        return math.nan

    floor = office_floor(seed=1)
    grid = PlanningGrid(floor, REAL_ROBOT_RADIUS)
    pairs = far_pairs(grid, 2 * requests, seed=5)
    del grid
    domain, lock = lease_domain()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('planner_bench', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    peaks = {}
    with tempfile.TemporaryDirectory(prefix='wmr-planner-bench-') as scratch:
        yaml_path = write_map_yaml(floor, Path(scratch) / 'floor.yaml')
        with NodeGraph(Path(scratch) / 'logs', domain_id=domain) as graph:
            process = graph.start('wmr_planner', 'planner', parameters={
                'use_sim_time': False, 'map_yaml': str(yaml_path),
                'robot_radius': REAL_ROBOT_RADIUS})
            clients = [node.create_client(PlanPath, 'plan_path') for _ in range(requests)]
            for client in clients:
                if not client.wait_for_service(timeout_sec=300.0):
                    raise RuntimeError('the planner did not come up')
            peaks['ready'] = vm_hwm(process.pid)
            for batch, planner in enumerate(('aco', 'astar')):
                futures = []
                for k, client in enumerate(clients):
                    start, goal = pairs[batch * requests + k]
                    request = PlanPath.Request(use_start=True, planner_id=planner, seed=k)
                    request.start.header.frame_id = request.goal.header.frame_id = 'map'
                    request.start.pose.position.x, request.start.pose.position.y = start
                    request.goal.pose.position.x, request.goal.pose.position.y = goal
                    futures.append(client.call_async(request))
                deadline = time.monotonic() + 300.0
                while not all(f.done() for f in futures) and time.monotonic() < deadline:
                    time.sleep(0.05)
                codes = [f.result().error_code if f.done() else None for f in futures]
                peaks[f'{requests} x {planner}'] = vm_hwm(process.pid)
                peaks[f'{planner} codes'] = codes
    executor.shutdown(timeout_sec=2.0)  # spin returns before the context goes away
    spinner.join(timeout=2.0)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    lock.close()
    return peaks


def small_suites_summary(thesis, circles, moving, figures) -> list[tuple[str, bool]]:
    """Print the small suites' closing lines; their target checks."""
    t_mean, t_worst, t_median = figures(thesis, 'aco')
    c_mean, c_worst, c_median = figures(circles, 'aco')
    m_mean, m_worst, m_median = figures(moving, 'aco')
    checks = [
        ('thesis mean <= 1.005', t_mean <= 1.005), ('thesis worst <= 1.03', t_worst <= 1.03),
        ('thesis median <= 50 ms', t_median <= 0.050), ('circles mean <= 1.02', c_mean <= 1.02),
        ('circles median <= 2 s', c_median <= 2.0), ('movingai mean <= 1.02', m_mean <= 1.02),
    ]
    suites = {'thesis': thesis, 'circles': circles, 'movingai': moving}

    def beside(key: str, with_time: bool = False) -> str:
        """Mean ratio (and median time) of another planner on every suite it solved."""
        parts = []
        for name, tallies in suites.items():
            if not tallies[key].ratios:
                parts.append(f'{name} no successful run')
                continue
            mean, _, median = figures(tallies, key)
            parts.append(f'{name} {mean:.3f}' + (f' ({median:.2f} s)' if with_time else ''))
        return ', '.join(parts)

    print('\nClosing note: default aco raw length / A* optimum, median planning time:')
    print(f'  thesis scenarios: mean {t_mean:.5f}, worst {t_worst:.4f}, median '
          f'{t_median * 1e3:.2f} ms')
    print(f'  100 x 100 circles: mean {c_mean:.5f}, worst {c_worst:.4f}, median '
          f'{c_median * 1e3:.1f} ms')
    print(f'  Moving AI sample: mean {m_mean:.5f}, worst {m_worst:.4f}, median '
          f'{m_median * 1e3:.2f} ms')
    print(f"  aco_thesis mean ratio: {beside('aco_thesis')}")
    print('  PythonRobotics-style Ant System mean ratio (median time): '
          f"{beside('Ant System (baseline)', with_time=True)}")
    return checks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help='fewer cases (2 map seeds, 3 circle maps, every 8th Moving AI '
                             'scenario, 3 pairs on depot and warehouse, no 16M floor), a smoke '
                             'run')
    parser.add_argument('--real-maps', action='store_true',
                        help='only the real-maps suite (depot, warehouse, 16M floor) and the '
                             'planner process on the 16M floor')
    args = parser.parse_args(argv)
    warm_up()  # load the compiled kernels once so no suite pays for it
    began = time.perf_counter()
    if args.real_maps:
        thesis = circles = moving = None
    elif args.quick:
        thesis = run_suite('thesis scenarios (1..10 obstacles x seeds 1..2)',
                           thesis_cases(range(1, 3)), baseline_every=10)
        circles = run_suite('100 x 100, 30 circles (seeds 1..3)', circle_cases(range(1, 4)),
                            baseline_every=3)
        moving = run_suite('Moving AI random-32-32-20 (every 8th)', movingai_cases()[::8],
                           baseline_every=26)
    else:
        thesis = run_suite('thesis scenarios (1..10 obstacles x seeds 1..10)',
                           thesis_cases(range(1, 11)), baseline_every=5)
        circles = run_suite('100 x 100, 30 circles (seeds 1..20)', circle_cases(range(1, 21)),
                            baseline_every=4)
        moving = run_suite('Moving AI random-32-32-20 (409 scenarios)', movingai_cases(),
                           baseline_every=8)

    real = real_maps_suite(['depot', 'warehouse'] if args.quick else
                           ['depot', 'warehouse', 'floor'], 3 if args.quick else 10)
    memory = {} if args.quick else node_memory()

    def figures(tallies, key):
        tally = tallies[key]
        return np.mean(tally.ratios), np.max(tally.ratios), np.median(tally.times)

    checks = [] if thesis is None else small_suites_summary(thesis, circles, moving, figures)
    if thesis is None:
        print('\nClosing note:')
    for name, result in real.items():
        times = {p: np.array(tally.times) for p, tally in result['tallies'].items()}
        print(f'  {name}: aco median {np.median(times["aco"]) * 1e3:.0f} ms (max '
              f'{times["aco"].max() * 1e3:.0f} ms), raw {np.nanmean(result["raw"]):.4f} / '
              f'{np.nanmax(result["raw"]):.4f}, driven {np.nanmean(result["driven"]):.4f}; '
              f'astar median {np.median(times["astar"]) * 1e3:.0f} ms (max '
              f'{times["astar"].max() * 1e3:.0f} ms); overrun {result["overrun"] * 1e3:.1f} ms')
    if memory:
        print('  planner process on the 16M floor, peak RSS: ' + ', '.join(
            f'{key} {value:.0f} MB' for key, value in memory.items() if 'codes' not in key) +
            f"; codes aco {memory['aco codes']}, astar {memory['astar codes']}")

    def real_checks(name: str, median: float, worst: float) -> list[tuple[str, bool]]:
        result = real[name]
        aco_times = np.array(result['tallies']['aco'].times)
        failures = result['tallies']['aco'].failures + result['tallies']['astar'].failures
        return [
            (f'{name} aco median <= {median * 1e3:.0f} ms', np.median(aco_times) <= median),
            (f'{name} aco worst <= {worst:g} s', aco_times.max() <= worst),
            (f'{name} raw mean <= 1.01', np.nanmean(result['raw']) <= 1.01),
            (f'{name} raw worst <= 1.03', np.nanmax(result['raw']) <= 1.03),
            (f'{name} driven <= A* driven (mean)', np.nanmean(result['driven']) <= 1.0 + 1e-9),
            (f'{name} every pair planned', not failures),
        ]

    checks += real_checks('warehouse', 0.25, 1.0)
    astar_times = np.array(real['warehouse']['tallies']['astar'].times)
    checks.append(('warehouse astar median <= 150 ms', np.median(astar_times) <= 0.15))
    if 'floor' in real:
        checks += real_checks('floor', 1.0, 2.0)
    checks.append(('overrun <= 50 ms', max(r['overrun'] for r in real.values()) <= 0.05))
    if memory:
        checks.append(('4 concurrent on 16M < 2 GB', max(
            value for key, value in memory.items() if 'codes' not in key) < 2048))
    print('  targets: ' + ', '.join(f'{name} {"PASS" if ok else "FAIL"}' for name, ok in checks))
    print(f'  (benchmark wall time {time.perf_counter() - began:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
