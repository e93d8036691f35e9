#!/usr/bin/env python3
"""Tune the control laws' free parameters with CMA-ES and compare them with the thesis's.

    python scripts/tune.py --laws f3mpi,pid --trials 200 --seed 0 --json FILE

For each law (wmr_control.tuning): its PID gains and/or fuzzy membership functions are
searched with the same budget of --trials candidates (generations of --population), on
--train-targets seeded goals, for the weighted objective of wmr_control.objective (reach
time, overshoot past the goal, heading settling, peak wheel acceleration, motor energy;
--weights). Then every law is driven to the held-out goals (the thesis's (10, 10), (30, 10),
(60, 20) and --held-out seeded others) with the thesis's setting and with the tuned one, and
every term is printed and written to --json. The same --seed gives the same JSON whether the
simulations run in-process (--workers 0), on the embedded local Dask cluster (default) or on
an existing one (--scheduler).

    python scripts/tune.py --fit-thesis [--trials N] [--json FILE]

searches F3M membership functions (triangles, three terms per variable) that reproduce the
worked example of section 3.2.2.1 and the F3M row of table 4.6 (wmr_control.thesis_fit).
"""

from __future__ import annotations

import math
import sys
import time

import cluster_cli as cli  # scripts/ is this script's directory, so it is on sys.path

from wmr_control.cluster import Cluster, ClusterError, progress_wanted
from wmr_control.laws import LAW_NAMES
from wmr_control.objective import Weights
from wmr_control.tuning import held_out, held_out_targets, training_targets, tune

PROG = 'tune.py'


def build_parser() -> cli.OneLineParser:
    p = cli.parser(__doc__.split('\n\n')[0],
                   epilog='example: python scripts/tune.py --laws f3mpi,pid --trials 40 '
                          '--seed 1 --json /tmp/tuned.json')
    p.prog = PROG
    p.add_argument('--laws', type=cli.laws, default=list(LAW_NAMES),
                   help='comma-separated laws to tune, or all (default: all 15)')
    p.add_argument('--trials', type=cli.positive_int, default=200,
                   help='candidate settings evaluated per law (default 200)')
    p.add_argument('--population', type=cli.positive_int, default=10,
                   help='CMA-ES population (candidates per generation; default 10, >= 2)')
    p.add_argument('--seed', type=cli.non_negative_int, default=0,
                   help='seed of the targets and the search (default 0)')
    p.add_argument('--train-targets', type=cli.positive_int, default=4, metavar='N',
                   help='seeded training goals (default 4)')
    p.add_argument('--held-out', type=cli.non_negative_int, default=3, metavar='N',
                   help="seeded held-out goals besides the thesis's three (default 3)")
    defaults = ','.join(f'{k}={v:g}' for k, v in Weights().to_dict().items())
    p.add_argument('--weights', type=cli.weights, default=Weights(),
                   metavar='NAME=W,...|FILE.json',
                   help='objective weights: time, overshoot, settling, smoothness, energy '
                        f'(default {defaults}; unnamed ones keep theirs)')
    p.add_argument('--json', metavar='FILE', help='write the results as JSON to FILE')
    p.add_argument('--fit-thesis', action='store_true',
                   help="fidelity mode: search F3M membership functions for the thesis's "
                        'worked example and table 4.6 (see above)')
    cli.add_cluster_arguments(p)
    return p


def _cell(value: float | None, width: int = 6, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return f'{"-":>{width}s}'
    return f'{value:{width}.{digits}f}'


def print_results(report: dict) -> None:
    targets = [t['name'] for t in report['held_out_targets']]
    print(f'Tuning: {report["trials"]} trials per law (population {report["population"]}), '
          f'seed {report["seed"]}, weights '
          + ', '.join(f'{k} {v:g}' for k, v in report['weights'].items()))
    print('objective (lower is better): train = mean over the training goals; '
          'held-out = mean over ' + ', '.join(targets))
    print(f'{"law":8s} {"train thesis":>12s} {"tuned":>7s} {"held-out thesis":>16s} '
          f'{"tuned":>7s}   reach time thesis -> tuned [s] per held-out goal')
    for law, entry in report['laws'].items():
        ho = entry['held_out']
        times = '  '.join(
            f'{_cell(ho["thesis"][t]["reach_time"], 5)}->{_cell(ho["tuned"][t]["reach_time"], 5)}'
            for t in targets)
        print(f'{law:8s} {entry["train"]["thesis_objective"]:12.3f} '
              f'{entry["train"]["tuned_objective"]:7.3f} '
              f'{ho["thesis_mean_objective"]:16.3f} {ho["tuned_mean_objective"]:7.3f}   {times}')


def run_tuning(args) -> dict:
    train = training_targets(args.seed, args.train_targets)
    test = held_out_targets(args.seed, args.held_out)
    laws = args.laws
    generations = args.trials // args.population
    total = len(laws) * len(train) * (1 + generations * args.population) \
        + 2 * len(laws) * len(test)
    with Cluster(args.workers, args.scheduler, progress=progress_wanted(
            False if args.no_progress else None), connect_timeout=args.connect_timeout,
            description='tuning') as cluster:
        cluster.start_progress(total)
        tuned = tune(laws, trials=args.trials, population=args.population, seed=args.seed,
                     targets=train, weights=args.weights, mapper=cluster)
        checked = held_out(tuned, test, weights=args.weights, mapper=cluster)
    report = {
        'tool': 'scripts/tune.py',
        'seed': args.seed,
        'trials': generations * args.population,
        'population': args.population,
        'weights': args.weights.to_dict(),
        'training_targets': [t.to_dict() for t in train],
        'held_out_targets': [t.to_dict() for t in test],
        'laws': {},
    }
    for law in laws:
        entry = tuned[law]
        report['laws'][law] = {
            'family': entry['family'],
            'parameters': entry['parameters'],
            'evaluations': entry['evaluations'],
            'train': {'thesis_objective': entry['thesis_objective'],
                      'tuned_objective': entry['tuned_objective']},
            'tuned': entry['tuned'],
            'tuned_x': entry['tuned_x'],
            'held_out': checked[law],
            'history': [{key: h[key] for key in ('generation', 'objective', 'reached', 'x')}
                        | h['terms'] for h in entry['history']],
        }
    return report


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    if args.population < 2:
        p.error('--population must be >= 2')
    if args.trials < args.population:
        p.error(f'--trials ({args.trials}) must be at least --population ({args.population})')
    if args.scheduler is not None and not args.scheduler.startswith(('tcp://', 'tls://')):
        p.error(f'--scheduler must look like tcp://HOST:PORT, got {args.scheduler!r}')
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0.0):
        p.error('--connect-timeout must be > 0')
    problem = cli.unwritable(args.json)
    if problem:
        p.error(problem)
    start = time.perf_counter()
    try:
        if args.fit_thesis:
            import thesis_fit_cli
            report = thesis_fit_cli.run(args)
        else:
            report = run_tuning(args)
            print_results(report)
    except ClusterError as error:
        return cli.fail(PROG, str(error), cli.EXIT_USAGE)
    except KeyboardInterrupt:
        return cli.fail(PROG, 'interrupted', cli.EXIT_FAILED)
    except Exception as error:  # noqa: BLE001  (a script reports in one line, never a traceback)
        return cli.fail(PROG, f'failed: {type(error).__name__}: {error}', cli.EXIT_FAILED)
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
