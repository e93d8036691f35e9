"""README.md, "Tuning and robustness": its commands run, its files are what they wrote, its
tables are the committed JSON.

The full-budget commands take most of an hour, so they are not rerun here: the committed
files must carry the commands' parameters, a sample of their rows is simulated again from the
settings and perturbations they record (and must agree exactly), and every number of the
README's tables is read back from them.
"""

from __future__ import annotations

import json
import math
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from wmr_control.gains import THESIS_REACH_TIMES
from wmr_control.laws import LAW_NAMES
from wmr_control.objective import Weights, reference_energy
from wmr_control.robustness import summary
from wmr_control.tuning import EvalTask, LawSetting, evaluate, setting_from_dict
from wmr_sim.model_error import ModelError

REPO = Path(__file__).resolve().parent.parent
README = (REPO / 'README.md').read_text()
SECTION = README[README.index('## Tuning and robustness (wmr_control)'):]
SECTION = SECTION[:SECTION.index('\n## ', 1)]
DATA = REPO / 'data' / 'tuning'


def _commands() -> list[list[str]]:
    return [shlex.split(line) for block in re.findall(r'```bash\n(.*?)```', SECTION, flags=re.S)
            for line in block.splitlines() if line.strip() and not line.startswith('#')]


def _command(script: str, needle: str) -> list[str]:
    matches = [c for c in _commands() if c[:2] == ['python', script] and needle in ' '.join(c)]
    assert len(matches) == 1, (script, needle, matches)
    return matches[0]


def _option(command: list[str], name: str, default=None):
    return command[command.index(name) + 1] if name in command else default


def _run(command: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / command[1]), *command[2:]], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_small_commands_run_as_written(tmp_path):
    for script, needle in (('scripts/tune.py', '--json tuned.json'),
                           ('scripts/sweep.py', '--tuned tuned.json')):
        command = _command(script, needle)
        assert '--scheduler' not in command
        done = _run(command, tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
    tuned = json.loads((tmp_path / 'tuned.json').read_text())
    sweep = json.loads((tmp_path / 'sweep.json').read_text())
    assert sorted(tuned['laws']) == ['f3mpi', 'pid']
    assert sorted(sweep['summary']) == ['f3mpi/thesis', 'f3mpi/tuned', 'pid/thesis',
                                        'pid/tuned']


@pytest.fixture(scope='module')
def tuned() -> dict:
    return json.loads((DATA / 'tuned.json').read_text())


@pytest.fixture(scope='module')
def sweep() -> dict:
    return json.loads((DATA / 'sweep.json').read_text())


@pytest.mark.unit
def test_committed_tuning_is_what_the_full_command_asks(tuned):
    command = _command('scripts/tune.py', 'data/tuning/tuned.json')
    assert _option(command, '--laws') == 'all' and list(tuned['laws']) == list(LAW_NAMES)
    population = int(_option(command, '--population', 10))
    assert tuned['population'] == population
    assert tuned['trials'] == int(_option(command, '--trials')) // population * population
    assert tuned['seed'] == int(_option(command, '--seed', 0))
    assert len(tuned['training_targets']) == int(_option(command, '--train-targets', 4))
    assert len(tuned['held_out_targets']) == 3 + int(_option(command, '--held-out', 3))
    assert tuned['weights'] == Weights().to_dict()
    for entry in tuned['laws'].values():
        assert entry['evaluations'] == tuned['trials']
        assert len(entry['history']) == tuned['trials'] + 1


@pytest.mark.parametrize('law, target', [('pid', '60x20y'), ('f7m', '10x10y'),
                                         ('f5mpid', 'test1')])
@pytest.mark.unit
def test_committed_held_out_rows_simulate_again(tuned, law, target):
    goal = next(tuple(t['goal']) for t in tuned['held_out_targets'] if t['name'] == target)
    entry = tuned['laws'][law]
    for which, setting in (('thesis', LawSetting()), ('tuned', setting_from_dict(entry['tuned']))):
        again = evaluate(EvalTask(law, setting, goal))
        assert again == entry['held_out'][which][target]


@pytest.mark.unit
def test_committed_sweep_is_what_the_full_command_asks(sweep):
    command = _command('scripts/sweep.py', 'data/tuning/sweep.json')
    assert sweep['samples'] == int(_option(command, '--samples'))
    assert sweep['seed'] == int(_option(command, '--seed', 0))
    assert sweep['tuned_from'] == Path(_option(command, '--tuned')).name
    laws = list(dict.fromkeys(run['law'] for run in sweep['runs']))
    assert laws == list(LAW_NAMES)
    assert len(sweep['runs']) == 2 * len(laws) * sweep['samples'] * len(sweep['targets'])
    for key, row in sweep['summary'].items():
        law, which = key.split('/')
        mine = [r for r in sweep['runs'] if r['law'] == law and r['setting'] == which]
        assert row == summary(mine)[law]


@pytest.mark.unit
@pytest.mark.parametrize('index', [0, 777, 2345])
def test_committed_sweep_runs_simulate_again(sweep, tuned, index):
    run = sweep['runs'][index]
    perturbation = dict(run['perturbation'])
    latency = perturbation.pop('command_latency_periods')
    error = ModelError(**{k: tuple(v) if isinstance(v, list) else v
                          for k, v in perturbation.items()})
    setting = LawSetting() if run['setting'] == 'thesis' \
        else setting_from_dict(tuned['laws'][run['law']]['tuned'])
    again = evaluate(EvalTask(run['law'], setting, tuple(run['goal']), model_error=error,
                              command_latency=round(latency * 0.01, 6)))
    assert {k: run[k] for k in again} == again


def _table(header_start: str) -> dict[str, list[str]]:
    lines = SECTION.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith(header_start))
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith('| '):
            break
        cells = [cell.strip() for cell in line.strip('|').split('|')]
        rows[cells[0]] = cells[1:]
    return rows


def _close(text: str, value, digits: int) -> bool:
    if value is None:
        return text == '-'
    return text != '-' and abs(float(text.rstrip(' %')) - value) <= 0.51 * 10 ** -digits


@pytest.mark.unit
def test_reach_time_table_is_the_committed_json(tuned):
    table = _table('| law | 10x10y 4.6')
    assert list(table) == list(LAW_NAMES)
    for law, cells in table.items():
        held = tuned['laws'][law]['held_out']
        for k, target in enumerate(('10x10y', '30x10y', '60x20y')):
            paper, thesis, tuned_time, bound = cells[4 * k: 4 * k + 4]
            assert float(paper) == THESIS_REACH_TIMES[law][k]
            assert _close(thesis, held['thesis'][target]['reach_time'], 2)
            assert _close(tuned_time, held['tuned'][target]['reach_time'], 2)
            assert _close(bound, held['tuned'][target]['bound_ratio'], 2)


@pytest.mark.unit
def test_terms_table_is_the_committed_json(tuned):
    table = _table('| law | objective thesis')
    assert list(table) == list(LAW_NAMES)
    names = [t['name'] for t in tuned['held_out_targets']]
    goals = {t['name']: t['goal'] for t in tuned['held_out_targets']}

    def mean(held, which, key, energy=False):
        values = [held[which][n][key] / (reference_energy(math.hypot(*goals[n])) if energy
                                         else 1.0) for n in names]
        return sum(values) / len(values)
    for law, cells in table.items():
        held = tuned['laws'][law]['held_out']
        expected = [held['thesis_mean_objective'], held['tuned_mean_objective'],
                    mean(held, 'thesis', 'peak_acceleration'),
                    mean(held, 'tuned', 'peak_acceleration'),
                    mean(held, 'thesis', 'energy', True), mean(held, 'tuned', 'energy', True),
                    mean(held, 'tuned', 'overshoot'), mean(held, 'tuned', 'settling')]
        digits = [3, 3, 1, 1, 3, 3, 3, 2]
        for text, value, d in zip(cells, expected, digits, strict=True):
            assert _close(text, value, d), (law, text, value)


@pytest.mark.unit
def test_robustness_table_is_the_committed_json(sweep):
    table = _table('| law | success thesis')
    assert list(table) == list(LAW_NAMES)
    for law, cells in table.items():
        a, b = sweep['summary'][f'{law}/thesis'], sweep['summary'][f'{law}/tuned']
        expected = [100 * a['success_rate'], 100 * b['success_rate'], a['reach_time_p50'],
                    a['reach_time_p95'], b['reach_time_p50'], b['reach_time_p95'],
                    a['final_distance_p50'], b['final_distance_p50']]
        digits = [1, 1, 2, 2, 2, 2, 2, 2]
        for text, value, d in zip(cells, expected, digits, strict=True):
            assert _close(text, value, d), (law, text, value)


@pytest.mark.slow
def test_plot_command_writes_both_figures(tmp_path):
    command = _command('scripts/plot_tuning.py', '--out')
    out = tmp_path / 'images'
    command[command.index('--out') + 1] = str(out)
    command = [c if not c.startswith('data/') else str(REPO / c) for c in command]
    done = _run(command, tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.glob('*.png')) == ['sweep_boxplots.png',
                                                         'tuning_pareto.png']
    for name in ('sweep_boxplots.png', 'tuning_pareto.png'):
        assert (REPO / 'docs' / 'images' / name).exists()


@pytest.mark.unit
def test_thesis_fit_file_is_what_its_command_asks():
    command = _command('scripts/tune.py', '--fit-thesis')
    fit = json.loads((DATA / 'thesis_fit.json').read_text())
    assert fit['trials'] == int(_option(command, '--trials'))
    assert fit['population'] == int(_option(command, '--population'))
    assert fit['seed'] == int(_option(command, '--seed', 0))
    match = fit['combined']['assessment']['match']
    assert ('no F3M set of that shape matched' in SECTION) == (not match)


@pytest.mark.slow
def test_bad_plot_inputs_exit_2(tmp_path):
    done = subprocess.run([sys.executable, str(REPO / 'scripts' / 'plot_tuning.py'),
                           '--tuned', str(tmp_path / 'none.json'), '--out', str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.count('\n') == 1
