#!/usr/bin/env python3
"""Monte-Carlo robustness sweep of the control laws under model error.

    python scripts/sweep.py --laws all --samples 50 --seed 0 --json FILE [--tuned FILE]

Each sample draws one robot that differs from the model (wmr_control.robustness: motor
constants +-20 %, wheel radius +-3 % left and right independently, wheel separation +-5 %,
odometry noise, a command latency of 1-3 control periods, a payload's inertia); every law
meets the same samples and drives to every target on each. Without --tuned the laws run with
the thesis's setting; with --tuned FILE (the JSON of scripts/tune.py) each law runs with the
thesis's setting and with its tuned one. Written: every run (law, setting, sample, target,
reached, reach time, every objective term, the perturbation drawn) and per law and setting a
summary (success rate, reach time p50/p95, true final distance p50/p95). The JSON depends only
on the arguments, not on --workers or --scheduler.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import cluster_cli as cli  # scripts/ is this script's directory, so it is on sys.path

from wmr_control.cluster import Cluster, ClusterError, progress_wanted
from wmr_control.gains import THESIS_TARGETS
from wmr_control.laws import LAW_NAMES
from wmr_control.objective import Weights
from wmr_control.robustness import summary, sweep
from wmr_control.tuning import LawSetting, Target, setting_from_dict
from wmr_sim.params import MOTOR_MODELS

PROG = 'sweep.py'


def build_parser() -> cli.OneLineParser:
    p = cli.parser(__doc__.split('\n\n')[0],
                   epilog='example: python scripts/sweep.py --laws p,f3mpi --samples 10 '
                          '--seed 0 --json /tmp/sweep.json')
    p.prog = PROG
    p.add_argument('--laws', type=cli.laws, default=list(LAW_NAMES),
                   help='comma-separated laws, or all (default: all 15)')
    p.add_argument('--samples', type=cli.positive_int, default=50,
                   help='perturbed robots drawn (default 50)')
    p.add_argument('--seed', type=cli.non_negative_int, default=0,
                   help='seed of the perturbations (default 0)')
    p.add_argument('--targets', choices=('thesis', 'held-out'), default='thesis',
                   help="thesis: the thesis's three goals (default); held-out: those and the "
                        "tuning's seeded held-out goals (from --tuned's file)")
    p.add_argument('--tuned', metavar='FILE',
                   help='JSON of scripts/tune.py: also run each law with its tuned setting')
    p.add_argument('--motor-model', choices=MOTOR_MODELS, default='first_order',
                   help='motor model of the robot (default first_order, eq. 3.28)')
    p.add_argument('--weights', type=cli.weights, default=Weights(),
                   metavar='NAME=W,...|FILE.json', help='objective weights (as scripts/tune.py)')
    p.add_argument('--json', metavar='FILE', help='write every run and the summary to FILE')
    cli.add_cluster_arguments(p)
    return p


def load_tuned(path: str, laws: list[str]) -> tuple[dict[str, LawSetting], dict]:
    try:
        data = json.loads(Path(path).read_text())
        entries = data['laws']
        missing = [law for law in laws if law not in entries]
        if missing:
            raise ValueError(f'no tuned setting for {", ".join(missing)}')
        return {law: setting_from_dict(entries[law]['tuned']) for law in laws}, data
    except OSError as error:
        raise cli.UsageError(f'cannot read --tuned {path}: {error.strerror or error}') from None
    except (ValueError, KeyError, TypeError) as error:
        raise cli.UsageError(f'--tuned {path} is not a tune.py result: {error}') from None


def print_summary(report: dict) -> None:
    print(f'Robustness sweep: {report["samples"]} perturbed robots x '
          f'{len(report["targets"])} goals, seed {report["seed"]}; success = at rest inside '
          'the tolerance by odometry; final = true distance left [m]')
    print(f'{"law":8s} {"setting":7s} {"success":>8s} {"reach p50":>10s} {"p95":>7s} '
          f'{"final p50":>10s} {"p95":>7s} {"objective":>10s}')
    for key, row in report['summary'].items():
        law, setting = key.split('/')

        def cell(value, width=7):
            return f'{"-":>{width}s}' if value is None else f'{value:{width}.2f}'
        print(f'{law:8s} {setting:7s} {100 * row["success_rate"]:7.1f}% '
              f'{cell(row["reach_time_p50"], 10)} {cell(row["reach_time_p95"])} '
              f'{cell(row["final_distance_p50"], 10)} {cell(row["final_distance_p95"])} '
              f'{row["mean_objective"]:10.3f}')


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    if args.scheduler is not None and not args.scheduler.startswith(('tcp://', 'tls://')):
        p.error(f'--scheduler must look like tcp://HOST:PORT, got {args.scheduler!r}')
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0.0):
        p.error('--connect-timeout must be > 0')
    problem = cli.unwritable(args.json)
    if problem:
        p.error(problem)
    try:
        tuned, tuned_data = load_tuned(args.tuned, args.laws) if args.tuned else ({}, None)
    except cli.UsageError as error:
        return cli.fail(PROG, str(error), cli.EXIT_USAGE)
    if args.targets == 'held-out':
        if tuned_data is None:
            return cli.fail(PROG, '--targets held-out needs --tuned (its held-out goals)',
                            cli.EXIT_USAGE)
        targets = [Target(t['name'], tuple(t['goal'])) for t in tuned_data['held_out_targets']]
    else:
        targets = [Target(t.name, t.goal) for t in THESIS_TARGETS]
    settings = {'thesis': {law: LawSetting() for law in args.laws}}
    if tuned:
        settings['tuned'] = tuned
    start = time.perf_counter()
    runs = []
    try:
        with Cluster(args.workers, args.scheduler, progress=progress_wanted(
                False if args.no_progress else None), connect_timeout=args.connect_timeout,
                description='sweep') as cluster:
            cluster.start_progress(len(settings) * len(args.laws) * args.samples * len(targets))
            for which, by_law in settings.items():
                for run in sweep(by_law, samples=args.samples, seed=args.seed, targets=targets,
                                 weights=args.weights, mapper=cluster,
                                 motor_model=args.motor_model):
                    runs.append({'setting': which, **run})
    except ClusterError as error:
        return cli.fail(PROG, str(error), cli.EXIT_USAGE)
    except KeyboardInterrupt:
        return cli.fail(PROG, 'interrupted', cli.EXIT_FAILED)
    except Exception as error:  # noqa: BLE001  (a script reports in one line, never a traceback)
        return cli.fail(PROG, f'failed: {type(error).__name__}: {error}', cli.EXIT_FAILED)
    grouped = {}
    for law in args.laws:
        for which in settings:
            mine = [run for run in runs if run['law'] == law and run['setting'] == which]
            grouped[f'{law}/{which}'] = summary(mine)[law]
    report = {
        'tool': 'scripts/sweep.py',
        'seed': args.seed,
        'samples': args.samples,
        'motor_model': args.motor_model,
        'weights': args.weights.to_dict(),
        'tuned_from': None if args.tuned is None else Path(args.tuned).name,
        'targets': [t.to_dict() for t in targets],
        'summary': grouped,
        'runs': runs,
    }
    print_summary(report)
    print(f'({time.perf_counter() - start:.1f} s)', file=sys.stderr)
    if args.json:
        try:
            cli.write_json(args.json, report)
        except OSError as error:
            return cli.fail(PROG, f'cannot write {args.json}: {error.strerror or error}',
                            cli.EXIT_FAILED)
    return cli.EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
