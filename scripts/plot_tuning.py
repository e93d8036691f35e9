#!/usr/bin/env python3
"""Figures of the tuning and the robustness sweep (the README's comparison).

    python scripts/plot_tuning.py --tuned data/tuning/tuned.json \
        --sweep data/tuning/sweep.json --out docs/images

Writes to --out:

* ``tuning_pareto.png``: per law family, the Pareto front of reach time (as a multiple of the
  lower bound, mean over the training goals) against smoothness (peak wheel acceleration,
  mean over the training goals) over every candidate the tuning evaluated that reached all
  its goals; the thesis's setting and the tuned one of each law marked;
* ``sweep_boxplots.png``: per law, the reach time (multiple of the lower bound) of the
  successful sweep runs, thesis setting beside tuned, and the success rates.

Exit codes: 0 done; 2 an input file missing or not the scripts' JSON (one line on stderr).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cluster_cli as cli  # noqa: E402

from wmr_control.tuning import pareto_front  # noqa: E402

PROG = 'plot_tuning.py'
FAMILIES = {'conventional': 'P, PI, PID', 'fuzzy': 'F3M, F5M, F7M', 'fp': 'FP hybrids',
            'fpi': 'FPI hybrids', 'fpid': 'FPID hybrids'}
COLOURS = {'conventional': 'tab:blue', 'fuzzy': 'tab:orange', 'fp': 'tab:green',
           'fpi': 'tab:red', 'fpid': 'tab:purple'}


def pareto_figure(tuned: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8.0, 5.5))
    goals = len(tuned['training_targets'])
    for family, label in FAMILIES.items():
        points, marks = [], []
        for law, entry in tuned['laws'].items():
            if entry['family'] != family:
                continue
            for k, h in enumerate(entry['history']):
                if h['reached'] == goals and h['bound_ratio'] is not None:
                    points.append((h['bound_ratio'], h['peak_acceleration']))
                    if k == 0:
                        marks.append(('thesis', law, points[-1]))
            best = min((h for h in entry['history'] if h['reached'] == goals),
                       key=lambda h: h['objective'], default=None)
            if best is not None:
                marks.append(('tuned', law, (best['bound_ratio'], best['peak_acceleration'])))
        if not points:
            continue
        front = [points[k] for k in pareto_front(points)]
        ax.plot([p[0] for p in front], [p[1] for p in front], '-', color=COLOURS[family],
                label=f'{label}: Pareto front', drawstyle='steps-post')
        ax.scatter([p[0] for p in points], [p[1] for p in points], s=3, alpha=0.15,
                   color=COLOURS[family])
        for kind, law, (x, y) in marks:
            ax.scatter([x], [y], marker='o' if kind == 'thesis' else '*',
                       s=30 if kind == 'thesis' else 80, color=COLOURS[family],
                       edgecolors='black', linewidths=0.5, zorder=3)
            if kind == 'tuned':
                ax.annotate(law, (x, y), fontsize=7, xytext=(3, 3), textcoords='offset points')
    ax.set_xlabel('reach time / lower bound (mean over the training goals)')
    ax.set_ylabel('peak wheel acceleration while driving [m/s$^2$] (mean)')
    ax.set_yscale('symlog', linthresh=1.0)
    ax.set_title(f'Tuning candidates per family ({tuned["trials"]} trials per law): '
                 'o thesis setting, * tuned', fontsize=10)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def sweep_figure(sweep: dict, path: Path) -> None:
    laws = list(dict.fromkeys(run['law'] for run in sweep['runs']))
    settings = list(dict.fromkeys(run['setting'] for run in sweep['runs']))
    fig, (ax, bars) = plt.subplots(2, 1, figsize=(11.0, 7.5), sharex=True,
                                   gridspec_kw={'height_ratios': [3, 1]})
    width = 0.8 / len(settings)
    colours = {'thesis': 'tab:grey', 'tuned': 'tab:green'}
    for s, setting in enumerate(settings):
        data, rates, positions = [], [], []
        for k, law in enumerate(laws):
            mine = [run for run in sweep['runs'] if run['law'] == law
                    and run['setting'] == setting]
            data.append([run['bound_ratio'] for run in mine if run['reached']] or [float('nan')])
            rates.append(100.0 * sum(run['reached'] for run in mine) / len(mine))
            positions.append(k + (s - (len(settings) - 1) / 2) * width)
        box = ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True,
                         showfliers=True, flierprops={'markersize': 2})
        for patch in box['boxes']:
            patch.set_facecolor(colours.get(setting, 'tab:blue'))
            patch.set_alpha(0.6)
        bars.bar(positions, rates, width=width * 0.9, color=colours.get(setting, 'tab:blue'),
                 alpha=0.7, label=setting)
    ax.set_ylabel('reach time / lower bound\n(successful runs)')
    ax.set_title(f'Robustness sweep: {sweep["samples"]} perturbed robots x '
                 f'{len(sweep["targets"])} goals per law (grey: thesis setting, green: tuned)',
                 fontsize=10)
    ax.grid(True, axis='y', alpha=0.3)
    bars.set_ylabel('success [%]')
    bars.set_ylim(0, 105)
    bars.set_xticks(range(len(laws)))
    bars.set_xticklabels(laws, rotation=45)
    bars.legend(fontsize=8, loc='lower right')
    bars.grid(True, axis='y', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _load(path: str, tool: str) -> dict:
    try:
        data = json.loads(Path(path).read_text())
    except OSError as error:
        raise cli.UsageError(f'cannot read {path}: {error.strerror or error}') from None
    except ValueError as error:
        raise cli.UsageError(f'{path} is not JSON: {error}') from None
    if not isinstance(data, dict) or data.get('tool') != tool:
        raise cli.UsageError(f'{path} is not the JSON of {tool}')
    return data


def main(argv: list[str] | None = None) -> int:
    p = cli.OneLineParser(description=__doc__.split('\n\n')[0], prog=PROG)
    p.add_argument('--tuned', required=True, metavar='FILE', help='JSON of scripts/tune.py')
    p.add_argument('--sweep', metavar='FILE', help='JSON of scripts/sweep.py')
    p.add_argument('--out', required=True, metavar='DIR', help='directory for the PNG files')
    args = p.parse_args(argv)
    try:
        tuned = _load(args.tuned, 'scripts/tune.py')
        sweep = _load(args.sweep, 'scripts/sweep.py') if args.sweep else None
    except cli.UsageError as error:
        return cli.fail(PROG, str(error), cli.EXIT_USAGE)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        pareto_figure(tuned, out / 'tuning_pareto.png')
        if sweep is not None:
            sweep_figure(sweep, out / 'sweep_boxplots.png')
    except OSError as error:
        return cli.fail(PROG, f'cannot write to {out}: {error.strerror or error}',
                        cli.EXIT_FAILED)
    return cli.EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
