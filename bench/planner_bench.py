"""Planner quality and speed: default ``aco`` against ``astar`` (the optimum), measured in one run.

Suites (all planned from a cell to a cell on the un-smoothed grid, raw lengths):

- thesis: the thesis scenarios, 1..10 obstacles x map seeds 1..10 (colony seed = map seed);
- circles: 100 x 100 maps of 1 m cells with 30 random circles (radius 2-6 m), corner to corner;
- movingai: the 409 scenarios of the Moving AI sample (data/movingai).

For each suite it prints the raw-length ratio to the A* optimum (mean, worst, share optimal) and
the median planning time, for ``aco``, ``aco_thesis`` (step limit 5 x the map side: 100 on the
thesis map, as the thesis's), two ablations of ``aco`` (no local search; one ant, one
iteration), and a baseline: a plain Ant System in the PythonRobotics style (pure Python, 30
ants, 100 iterations, alpha 3, beta 5, rho 0.5, Q 100, eta = 1 / Euclidean distance to the
goal, ants die in dead ends), run on a subset because it is slow. Times are also printed as
ratios to A* in the same run; absolute times depend on the machine.

Targets: thesis mean <= 1.005, worst <= 1.03, median <= 50 ms; circles mean <= 1.02, median
<= 2 s; movingai mean <= 1.02.

    python bench/planner_bench.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wmr_planner import aco, aco_thesis, astar
from wmr_planner.aco import AcoParams
from wmr_planner.aco_thesis import ThesisAcoParams
from wmr_planner.errors import PlannerError
from wmr_planner.grid import MOTIONS, PlanningGrid
from wmr_planner.maps import (
    circle_scenario,
    load_movingai_map,
    load_movingai_scenarios,
    thesis_scenario,
)
from wmr_planner.planning import warm_up

MOVINGAI = Path(__file__).resolve().parent.parent / 'data' / 'movingai'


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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help='fewer cases (2 map seeds, 3 circle maps, every 8th Moving AI '
                             'scenario), a smoke run')
    args = parser.parse_args(argv)
    warm_up()  # load the compiled kernels once so no suite pays for it
    began = time.perf_counter()
    if args.quick:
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

    def figures(tallies, key):
        tally = tallies[key]
        return np.mean(tally.ratios), np.max(tally.ratios), np.median(tally.times)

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
    print('  targets: ' + ', '.join(f'{name} {"PASS" if ok else "FAIL"}' for name, ok in checks))
    print(f'  (benchmark wall time {time.perf_counter() - began:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
