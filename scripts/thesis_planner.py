"""Tables 4.7-4.11: the thesis's ACO, the default ACO and A* on the thesis's scenarios.

Run through ``python scripts/reproduce_thesis.py planner [--json FILE] [--plots DIR]``.

For N = 1..10 obstacles the map is the thesis scenario with N circles (``--scenario-seed``,
default 1, the mission's map seed), start (1, 1), goal (20, 20). Tables 4.7/4.9 are 5 runs
per N, tables 4.10/4.11 10 runs for N = 1, 5, 10; run r uses colony seed r, and runs 1-5 are
shared by both pairs of tables as in the thesis. Every run is planned by ``aco_thesis`` (the
thesis's algorithm as written), ``aco`` (the default planner) and ``astar`` (the optimum).
Times are wall-clock planning times; the thesis's are MATLAB profiler totals.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from wmr_planner.errors import PlannerError
from wmr_planner.grid import PlanningGrid
from wmr_planner.maps import THESIS_GOAL, THESIS_START, thesis_scenario
from wmr_planner.planning import PLANNERS, warm_up
from wmr_planner.thesis_tables import TABLE_4_7, TABLE_4_9, TABLE_4_10, TABLE_4_11

PLANNER_ORDER = ('aco_thesis', 'aco', 'astar')
OBSTACLES = tuple(range(1, 11))
TEN_RUN_OBSTACLES = (1, 5, 10)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """This experiment's own options (beyond --json and --plots)."""
    parser.add_argument('--scenario-seed', type=int, default=1, metavar='SEED',
                        help='seed of the obstacle maps (default 1)')
    parser.add_argument('--robot-radius', type=float, default=0.4, metavar='M',
                        help='obstacle inflation [m] (default 0.4; on 1 m cells <= 0.5 '
                             'inflates nothing)')


def runs_for(obstacles: int) -> int:
    return 10 if obstacles in TEN_RUN_OBSTACLES else 5


def experiment(scenario_seed: int, robot_radius: float) -> tuple[list[dict], dict]:
    """Every run of tables 4.7-4.11; also the run-1 results per N for the figures."""
    warm_up()  # so the first run's planning_time does not include loading the kernels
    runs, figures = [], {}
    for obstacles in OBSTACLES:
        scenario = thesis_scenario(obstacles, scenario_seed)
        grid = PlanningGrid(scenario.occupancy, robot_radius=robot_radius)
        start, goal = grid.world_to_cell(*THESIS_START), grid.world_to_cell(*THESIS_GOAL)
        optimal = PLANNERS['astar'].plan(grid, start, goal).length
        for run in range(1, runs_for(obstacles) + 1):
            for planner in PLANNER_ORDER:
                result = PLANNERS[planner].plan(grid, start, goal, seed=run)
                runs.append({'planner': planner, 'obstacles': obstacles, 'run': run,
                             'length': result.length, 'optimal_length': optimal,
                             'planning_time': result.planning_time,
                             'iterations': result.iterations})
                if run == 1:
                    figures[(planner, obstacles)] = (scenario, grid, result)
    return runs, figures


def select(runs: list[dict], planner: str, obstacles: int, count: int, key: str) -> list[float]:
    return [r[key] for r in runs if r['planner'] == planner and r['obstacles'] == obstacles
            and r['run'] <= count]


def print_length_table(title: str, runs: list[dict], thesis: dict[int, tuple], count: int) -> None:
    print(f'\n{title}')
    print(f'{"N":>3} | {"thesis (MATLAB)":^{8 * count}}| {"aco_thesis (this work)":^{8 * count}}'
          f'| {"thesis":>7} {"aco_th.":>7} {"aco":>7} {"A*":>7}')
    print(f'{"":>3} | ' + ''.join(f'{"sim" + str(k):>7} ' for k in range(1, count + 1))
          + '| ' + ''.join(f'{"run" + str(k):>7} ' for k in range(1, count + 1))
          + f'| {"mean":>7} {"mean":>7} {"mean":>7} {"opt.":>7}')
    for obstacles, values in thesis.items():
        ours = select(runs, 'aco_thesis', obstacles, count, 'length')
        aco = select(runs, 'aco', obstacles, count, 'length')
        optimal = select(runs, 'astar', obstacles, 1, 'optimal_length')[0]
        print(f'{obstacles:>3} | ' + ''.join(f'{v:7.3f} ' for v in values) + '| '
              + ''.join(f'{v:7.3f} ' for v in ours)
              + f'| {np.mean(values):7.3f} {np.mean(ours):7.3f} {np.mean(aco):7.3f} '
                f'{optimal:7.3f}')


def print_time_table(title: str, runs: list[dict], thesis: dict[int, tuple], count: int) -> None:
    print(f'\n{title}')
    print(f'{"N":>3} | {"thesis [s]":>10} | {"aco_thesis [ms]":>15} {"aco [ms]":>9} '
          f'{"A* [ms]":>8} | {"thesis / aco_thesis":>19}')
    for obstacles, values in thesis.items():
        ours = np.mean(select(runs, 'aco_thesis', obstacles, count, 'planning_time'))
        aco = np.mean(select(runs, 'aco', obstacles, count, 'planning_time'))
        optimal = np.mean(select(runs, 'astar', obstacles, count, 'planning_time'))
        print(f'{obstacles:>3} | {np.mean(values):10.0f} | {ours * 1e3:15.2f} {aco * 1e3:9.2f} '
              f'{optimal * 1e3:8.3f} | {np.mean(values) / ours:19.3g}')


def print_summary(runs: list[dict]) -> None:
    print('\nsummary over all runs (length / A* optimum):')
    for planner in PLANNER_ORDER:
        ratios = [r['length'] / r['optimal_length'] for r in runs if r['planner'] == planner]
        lengths = [r['length'] for r in runs if r['planner'] == planner]
        print(f'  {planner:<10} mean length {np.mean(lengths):7.3f} m, ratio mean '
              f'{np.mean(ratios):.4f}, worst {np.max(ratios):.4f}')
    thesis = [v for row in TABLE_4_7.values() for v in row]
    print(f'  thesis     mean length {np.mean(thesis):7.3f} m (table 4.7)')


# --- figures -----------------------------------------------------------------------------

def _draw_map(axes, scenario, grid) -> None:
    from matplotlib.patches import Circle, Rectangle

    res = grid.resolution
    ox, oy = grid.occupancy.origin
    for iy, ix in np.argwhere(grid.lethal):
        axes.add_patch(Rectangle((ox + ix * res, oy + iy * res), res, res, color='0.75', lw=0))
    for k, (cx, cy, radius) in enumerate(scenario.circles):
        axes.add_patch(Circle((cx, cy), radius, fill=False, color='k', lw=1.0,
                              label='obstacle' if k == 0 else None))
    axes.plot(*scenario.start, 'go', ms=9, label='start (1, 1)')
    axes.plot(*scenario.goal, 'r*', ms=13, label='goal (20, 20)')
    axes.set_xlim(ox, ox + grid.width * res)
    axes.set_ylim(oy, oy + grid.height * res)
    axes.set_aspect('equal')
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')


def plot_figures(directory: Path, runs: list[dict], figures: dict) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    written = []
    styles = {'aco_thesis': ('C1', '-', 'aco_thesis (thesis ACO)'),
              'aco': ('C0', '--', 'aco (default)'), 'astar': ('C2', ':', 'A* (optimal)')}
    for obstacles in OBSTACLES:
        tour_figure = 21 + 2 * (obstacles - 1)
        fig, axes = plt.subplots(figsize=(6.4, 6.4))
        scenario, grid, _ = figures[('astar', obstacles)]
        _draw_map(axes, scenario, grid)
        for planner in PLANNER_ORDER:
            _, _, result = figures[(planner, obstacles)]
            xy = grid.occupancy.cells_to_world(result.cells)
            colour, line, label = styles[planner]
            axes.plot(xy[:, 0], xy[:, 1], color=colour, ls=line, lw=2,
                      label=f'{label}: {result.length:.2f} m')
        axes.set_title(f'Best tour, {obstacles} obstacle{"s" * (obstacles > 1)}, run 1 '
                       f'(cf. fig. 4.{tour_figure})')
        axes.legend(loc='upper left', fontsize=8)
        path = directory / f'fig_4_{tour_figure}_best_tour_{obstacles:02d}_obstacles.png'
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)

        fig, axes = plt.subplots(figsize=(7.2, 6.0))
        _, grid, result = figures[('aco_thesis', obstacles)]
        xs = grid.occupancy.origin[0] + (np.arange(grid.width) + 0.5) * grid.resolution
        ys = grid.occupancy.origin[1] + (np.arange(grid.height) + 0.5) * grid.resolution
        contour = axes.contourf(xs, ys, result.pheromone, levels=12, cmap='viridis')
        fig.colorbar(contour, ax=axes, label='pheromone tau (eq. 3.32)')
        _draw_map(axes, scenario, grid)
        axes.set_title(f'Deposited pheromone, aco_thesis, {obstacles} obstacle'
                       f'{"s" * (obstacles > 1)} (cf. fig. 4.{tour_figure + 1})')
        axes.legend(loc='upper left', fontsize=8)
        path = directory / f'fig_4_{tour_figure + 1}_pheromone_{obstacles:02d}_obstacles.png'
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)

    for figure, (title, table, count, key) in {
            41: ('Average path length, 5 runs', TABLE_4_7, 5, 'length'),
            42: ('Average planning time, 5 runs', TABLE_4_9, 5, 'planning_time'),
            43: ('Average path length, 10 runs', TABLE_4_10, 10, 'length'),
            44: ('Average planning time, 10 runs', TABLE_4_11, 10, 'planning_time')}.items():
        fig, axes = plt.subplots(figsize=(6.4, 4.4))
        counts = list(table)
        axes.plot(counts, [np.mean(table[n]) for n in counts], 'ks-', label='thesis (MATLAB)')
        for planner in PLANNER_ORDER:
            colour, line, label = styles[planner]
            axes.plot(counts, [np.mean(select(runs, planner, n, count, key)) for n in counts],
                      color=colour, ls=line, marker='o', label=label)
        axes.set_xlabel('number of obstacles')
        if key == 'length':
            axes.set_ylabel('path length [m]')
        else:
            axes.set_yscale('log')
            axes.set_ylabel('time [s] (thesis: MATLAB profiler total)')
        axes.set_title(f'{title} (cf. fig. 4.{figure})')
        axes.legend(fontsize=8)
        axes.grid(True, alpha=0.3)
        path = directory / f'fig_4_{figure}_{key}_{count}_runs.png'
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def run(args: argparse.Namespace) -> int:
    if args.scenario_seed < 0:
        print(f'reproduce_thesis.py planner: --scenario-seed must be >= 0, got '
              f'{args.scenario_seed}', file=sys.stderr)
        return 2
    if not (math.isfinite(args.robot_radius) and 0.0 <= args.robot_radius <= 0.5):
        print('reproduce_thesis.py planner: --robot-radius must be in [0, 0.5] m (larger radii '
              f'can close the 20 x 20 m maps), got {args.robot_radius}', file=sys.stderr)
        return 2
    plots = Path(args.plots) if args.plots else None
    if plots is not None:
        try:
            plots.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            print(f'reproduce_thesis.py planner: cannot create --plots {plots}: {error}',
                  file=sys.stderr)
            return 1
    try:
        runs, figures = experiment(args.scenario_seed, args.robot_radius)
    except PlannerError as error:
        print(f'reproduce_thesis.py planner: planning failed: {error}', file=sys.stderr)
        return 1
    print(f'Thesis scenarios: 20 x 20 cells of 1 m, start (1, 1), goal (20, 20), map seed '
          f'{args.scenario_seed}, robot_radius {args.robot_radius} m; run r = colony seed r')
    print_length_table('Table 4.7: path length [m], 5 runs', runs, TABLE_4_7, 5)
    print_time_table('Table 4.9: planning time, mean of 5 runs', runs, TABLE_4_9, 5)
    print_length_table('Table 4.10: path length [m], 10 runs', runs, TABLE_4_10, 10)
    print_time_table('Table 4.11: planning time, mean of 10 runs', runs, TABLE_4_11, 10)
    print_summary(runs)
    if args.json:
        document = {'scenario_seed': args.scenario_seed, 'robot_radius': args.robot_radius,
                    'runs': runs,
                    'thesis': {'table_4_7': TABLE_4_7, 'table_4_9': TABLE_4_9,
                               'table_4_10': TABLE_4_10, 'table_4_11': TABLE_4_11}}
        try:
            Path(args.json).write_text(json.dumps(document, indent=1))
        except OSError as error:
            print(f'reproduce_thesis.py planner: cannot write --json {args.json}: {error}',
                  file=sys.stderr)
            return 1
        print(f'\nwrote {len(runs)} runs to {args.json}')
    if plots is not None:
        written = plot_figures(plots, runs, figures)
        print(f'wrote {len(written)} figures to {plots}')
    return 0
