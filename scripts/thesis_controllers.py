"""The 15 control laws x 3 targets of tables 4.1-4.6, in the batch simulator, beside table 4.6.

Every law drives the robot from the origin (heading 0) to (10, 10), (30, 10) and (60, 20)
with the thesis's gains for that target (tables 4.1, 4.3-4.5) and its distance universe
(14, 32, 63 m), through the same ``WaypointFollower`` the controller node runs. Printed:
the reach time of each run beside the thesis's (table 4.6) and as a multiple of the
lower bound physics allows (``wmr_control.evaluation.reach_time_lower_bound``).

    python scripts/reproduce_thesis.py controllers [--json FILE] [--plots DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from wmr_control.evaluation import Run, reach_time_lower_bound, run_thesis_targets
from wmr_control.gains import THESIS_REACH_TIMES, THESIS_TARGETS, ThesisTarget
from wmr_control.laws import LAW_NAMES, LAWS
from wmr_control.waypoints import FollowerConfig
from wmr_sim.params import THESIS_ROBOT

GOAL_TOLERANCE = FollowerConfig().goal_tolerance  # [m] run_thesis_targets keeps the default

FAMILIES = {
    'conventional': 'P, PI, PID (figs. 4.1-4.3)',
    'fuzzy': 'F3M, F5M, F7M (figs. 4.5-4.7)',
    'fp': 'FP hybrids (figs. 4.9-4.11)',
    'fpi': 'FPI hybrids (figs. 4.13-4.15)',
    'fpid': 'FPID hybrids (figs. 4.17-4.19)',
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options beyond --json and --plots."""
    parser.add_argument('--laws', default=','.join(LAW_NAMES),
                        help='comma-separated subset of the 15 laws (default: all)')


def _laws(text: str) -> list[str]:
    laws = [name.strip().lower() for name in text.split(',') if name.strip()]
    unknown = [name for name in laws if name not in LAWS]
    if unknown or not laws:
        raise ValueError(f'unknown law(s) {", ".join(unknown) or "(none given)"}; '
                         f'valid laws are: {", ".join(LAW_NAMES)}')
    return laws


def _cell(value: float, width: int = 6, digits: int = 2) -> str:
    return f'{"-":>{width}s}' if math.isnan(value) else f'{value:{width}.{digits}f}'


def print_table(runs: dict[tuple[str, str], Run], laws: list[str],
                bounds: dict[str, float]) -> None:
    params = THESIS_ROBOT
    print('Table 4.6 beside wmr: time to reach each target [s] (batch simulator, '
          f'wheel separation {params.wheel_separation:g} m, max wheel speed '
          f'{params.max_wheel_speed:g} m/s, goal tolerance {GOAL_TOLERANCE:g} m)')
    print('  wmr: this run; thesis: table 4.6; x bound: wmr / lower bound; '
          '"rest": at rest inside the tolerance disc')
    header = f'{"law":8s}' + ''.join(
        f' | {target.name:^29s}' for target in THESIS_TARGETS)
    sub = f'{"":8s}' + ' | {:>6s} {:>6s} {:>7s} {:>6s}'.format(
        'wmr', 'thesis', 'x bound', 'rest') * len(THESIS_TARGETS)
    print(header)
    print(sub)
    print('-' * len(sub))
    for law in laws:
        line = f'{law:8s}'
        for k, target in enumerate(THESIS_TARGETS):
            run = runs[law, target.name]
            reach = run.metrics.reach_time
            ratio = reach / bounds[target.name] if not math.isnan(reach) else math.nan
            line += (f' | {_cell(reach)} {THESIS_REACH_TIMES[law][k]:6.2f} '
                     f'{_cell(ratio, 7)} {"yes" if run.metrics.reached else "NO":>6s}')
        print(line)
    print('-' * len(sub))
    print(f'{"bound":8s}' + ''.join(f' | {_cell(bounds[t.name])} {"":6s} {"1.00":>7s} {"":6s}'
                                    for t in THESIS_TARGETS))
    print('  lower bound: T >= T_0 + tau (1 - exp(-T_0 / tau)), T_0 = ((d - tol) + (L/2) phi)'
          ' / V_max (d: distance, phi: turn needed to face the disc, tau: motor time constant;'
          ' wmr_control.evaluation)')


def best_rows(runs: dict[tuple[str, str], Run], laws: list[str]) -> list[dict]:
    rows = []
    for k, target in enumerate(THESIS_TARGETS):
        reached = [(runs[law, target.name].metrics.reach_time, law) for law in laws
                   if runs[law, target.name].metrics.reached]
        thesis_time, thesis_law = min((THESIS_REACH_TIMES[law][k], law) for law in LAW_NAMES)
        best_time, best_law = min(reached) if reached else (math.nan, '-')
        rows.append({'target': target.name, 'wmr_law': best_law, 'wmr_time': best_time,
                     'thesis_law': thesis_law, 'thesis_time': thesis_time,
                     'at_least_as_fast': best_time <= thesis_time})
    return rows


def write_json(path: Path, runs: dict[tuple[str, str], Run], bounds: dict[str, float]) -> None:
    targets = {target.name: target for target in THESIS_TARGETS}
    records = []
    for (law, target_name), run in runs.items():
        target: ThesisTarget = targets[target_name]
        k = THESIS_TARGETS.index(target)
        record = {'law': law, 'target': list(target.goal), **run.metrics.to_dict(),
                  'thesis_reach_time': THESIS_REACH_TIMES[law][k],
                  'reach_time_lower_bound': bounds[target_name]}
        records.append(record)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({'runs': records}, indent=1) + '\n')


def write_plots(directory: Path, runs: dict[tuple[str, str], Run], laws: list[str]) -> list[Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for family, description in FAMILIES.items():
        members = [law for law in laws if LAWS[law].family == family]
        if not members:
            continue
        for target in THESIS_TARGETS:
            figure, (heading, wheels, path) = plt.subplots(1, 3, figsize=(16, 4.8))
            for law in members:
                result = runs[law, target.name].result
                heading.plot(result.t, result.theta, label=law.upper())
                line, = wheels.plot(result.t, result.v_right, label=f'R vel {law.upper()}')
                wheels.plot(result.t, result.v_left, '--', color=line.get_color(),
                            label=f'L vel {law.upper()}')
                path.plot(result.x, result.y, label=law.upper())
            heading.set(title='angle of orientation', xlabel='time [s]', ylabel='theta [rad]')
            wheels.set(title='right and left wheel speed', xlabel='time [s]',
                       ylabel='wheel rim speed [m/s]')
            path.plot([0.0], [0.0], 'ko', label='start')
            path.plot([target.goal[0]], [target.goal[1]], 'r*', markersize=12, label='goal')
            path.set(title='position', xlabel='x [m]', ylabel='y [m]')
            path.set_aspect('equal', adjustable='datalim')
            for axes in (heading, wheels, path):
                axes.grid(True, alpha=0.3)
                axes.legend(fontsize=7)
            figure.suptitle(f'{description}, target {target.name}')
            figure.tight_layout()
            out = directory / f'{family}_{target.name}.png'
            figure.savefig(out, dpi=90)
            plt.close(figure)
            written.append(out)
    return written


def run(args: argparse.Namespace) -> int:
    try:
        laws = _laws(args.laws)
    except ValueError as error:
        print(f'reproduce_thesis.py controllers: {error}', file=sys.stderr)
        return 2
    started = time.perf_counter()
    runs = run_thesis_targets(laws)
    elapsed = time.perf_counter() - started
    bounds = {target.name: reach_time_lower_bound(target.goal, params=THESIS_ROBOT,
                                                  tolerance=GOAL_TOLERANCE)
              for target in THESIS_TARGETS}
    print_table(runs, laws, bounds)
    print()
    for row in best_rows(runs, laws):
        verdict = 'at least as fast' if row['at_least_as_fast'] else 'SLOWER'
        print(f'best at {row["target"]}: wmr {row["wmr_law"]} {row["wmr_time"]:.3f} s, '
              f'thesis {row["thesis_law"].upper()} {row["thesis_time"]:.2f} s: {verdict}')
    failed = [f'{law}@{target}' for (law, target), r in runs.items() if not r.metrics.reached]
    print(f'{len(runs)} runs in {elapsed:.1f} s; reached and at rest inside the tolerance '
          f'disc: {len(runs) - len(failed)}/{len(runs)}')
    try:
        if args.json:
            write_json(Path(args.json), runs, bounds)
            print(f'wrote {args.json}')
        if args.plots:
            for path in write_plots(Path(args.plots), runs, laws):
                print(f'wrote {path}')
    except OSError as error:
        print(f'reproduce_thesis.py controllers: cannot write output: {error}', file=sys.stderr)
        return 2
    if failed:
        print(f'not reached: {", ".join(failed)}', file=sys.stderr)
        return 1
    return 0
