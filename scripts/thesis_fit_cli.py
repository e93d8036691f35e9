"""tune.py --fit-thesis: search F3M membership functions for the thesis's worked example and
table 4.6 (wmr_control.thesis_fit), print how close the best set gets, return the report."""

from __future__ import annotations

from wmr_control.cluster import Cluster, progress_wanted
from wmr_control.gains import THESIS_REACH_TIMES, THESIS_TARGETS
from wmr_control.thesis_fit import WORKED_EXAMPLE, fit


def _row(name: str, assessed: dict) -> str:
    if not assessed['valid']:
        return f'{name:22s} (no valid set)'
    times = ' '.join('-' if t is None else f'{t:5.2f}' for t in assessed['reach_times'])
    return (f'{name:22s} right {assessed["right"]:5.3f} left {assessed["left"]:5.3f} m/s '
            f'({assessed["rules_fired"]} rules fire); F3M reach times {times} s; '
            f'worst speed error {assessed["speed_error"]:.3f} m/s, worst time error '
            f'{100 * max(assessed["relative_time_errors"]):.1f} %; '
            f'{"MATCH" if assessed["match"] else "no match"}')


def run(args) -> dict:
    population = max(args.population, 2)
    with Cluster(args.workers, args.scheduler, progress=progress_wanted(
            False if args.no_progress else None), connect_timeout=args.connect_timeout,
            description='thesis fit') as cluster:
        cluster.start_progress(1 + (args.trials // population) * population)
        result = fit(trials=args.trials, population=population, seed=args.seed,
                     mapper=cluster)
    thesis = THESIS_REACH_TIMES['f3m']
    print(f'Fit of F3M membership functions (three triangles per variable) to the worked '
          f'example (d {WORKED_EXAMPLE["distance"]} m, e {WORKED_EXAMPLE["heading"]} rad -> '
          f'right {WORKED_EXAMPLE["right"]}, left {WORKED_EXAMPLE["left"]} m/s) and table 4.6 '
          '(F3M: ' + ', '.join(f'{t.name} {s} s' for t, s in zip(THESIS_TARGETS, thesis,
                                                                   strict=True)) + ')')
    print(_row('stage 1 (static):', result.example_only['assessment']))
    print(_row('example and table:', result.combined['assessment']))
    for name, rows in result.combined['membership'].items():
        print(f'  {name:8s} ' + '  '.join(
            '(' + ', '.join(f'{v:.3f}' for v in (row[0], row[1], row[3])) + ')' for row in rows))
    return {'tool': 'scripts/tune.py --fit-thesis', 'seed': args.seed, 'trials': args.trials,
            'population': population, **result.to_dict()}
