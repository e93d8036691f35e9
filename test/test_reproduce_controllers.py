"""scripts/reproduce_thesis.py controllers: the 45 runs, the table beside table 4.6, JSON, plots."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO_ROOT

from wmr_control.evaluation import reach_time_lower_bound, run_goal
from wmr_control.gains import THESIS_REACH_TIMES, THESIS_TARGETS
from wmr_control.laws import LAW_NAMES

SCRIPT = REPO_ROOT / 'scripts' / 'reproduce_thesis.py'
FIELDS = {'law', 'target', 'reached', 'reach_time', 'path_length', 'overshoot', 'iae',
          'wheel_speed_tv'}


@pytest.fixture(scope='module')
def reproduction(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict, Path]:
    out = tmp_path_factory.mktemp('reproduction')
    result = subprocess.run(
        [sys.executable, str(SCRIPT), 'controllers', '--json', str(out / 'runs.json'),
         '--plots', str(out / 'plots')],
        cwd=REPO_ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout, json.loads((out / 'runs.json').read_text()), out / 'plots'


@pytest.mark.slow
def test_all_45_runs_reach_and_rest_inside_the_tolerance_disc(reproduction) -> None:
    _, data, _ = reproduction
    runs = data['runs']
    assert len(runs) == 45
    assert {(run['law'], tuple(run['target'])) for run in runs} == {
        (law, target.goal) for law in LAW_NAMES for target in THESIS_TARGETS}
    for run in runs:
        assert FIELDS <= set(run)
        assert run['reached'] is True, run
        assert run['final_distance'] < 0.1


@pytest.mark.slow
def test_best_law_is_at_least_as_fast_as_the_thesis_best_row(reproduction) -> None:
    _, data, _ = reproduction
    for k, target in enumerate(THESIS_TARGETS):
        times = [run['reach_time'] for run in data['runs'] if tuple(run['target']) == target.goal]
        thesis_best = min(times_ for times_ in (t[k] for t in THESIS_REACH_TIMES.values()))
        assert thesis_best == (5.5, 5.4, 10.8)[k]
        assert min(times) <= thesis_best, target.name


@pytest.mark.slow
def test_no_run_beats_the_physical_lower_bound(reproduction) -> None:
    """A run faster than the bound would mean a bug in the simulator, a law or the bound."""
    _, data, _ = reproduction
    for run in data['runs']:
        bound = reach_time_lower_bound(run['target'])
        assert run['reach_time_lower_bound'] == pytest.approx(bound)
        assert bound < run['reach_time'], run


@pytest.mark.unit
def test_lower_bound_by_hand() -> None:
    # (30, 10) from the origin: d = sqrt(1000) = 31.623 m, phi = atan(1/3) = 0.32175 rad,
    # tol 0.1 m: phi - asin(0.1 / d) = 0.31858; L = 0.5 m, V_max = 6 m/s, tau = 1.25 ms:
    # T_0 = (31.523 + 0.25 * 0.31858) / 6 = 5.2671 s, T = T_0 + 0.00125 s
    d = math.sqrt(1000.0)
    t0 = (d - 0.1 + 0.25 * (math.atan(1 / 3) - math.asin(0.1 / d))) / 6.0
    assert reach_time_lower_bound((30.0, 10.0)) == pytest.approx(t0 + 0.00125, abs=1e-9)
    assert reach_time_lower_bound((0.05, 0.0)) == 0.0


@pytest.mark.unit
@pytest.mark.parametrize('law', ['p', 'pi', 'pid'])
def test_wheel_separation_calibration_heading_settles_as_in_fig_4_1(law: str) -> None:
    """Fig. 4.1 (10x10y): "steady state at 1.8 seconds for P, PI and PID".

    The conventional laws' heading dynamics depend on the wheel separation alone
    (docs/thesis-notes.md): 0.5 m gives 1.77-1.81 s (2 % band); 0.4 m would give 1.53 s
    and 0.6 m 2.05 s, both outside this tolerance.
    """
    metrics = run_goal(law, THESIS_TARGETS[0].goal).metrics
    assert metrics.reached
    assert metrics.heading_settling_time == pytest.approx(1.8, abs=0.1)


@pytest.mark.slow
def test_table_shows_every_law_next_to_the_thesis_value(reproduction) -> None:
    stdout, data, _ = reproduction
    rows = {line.split()[0]: line for line in stdout.splitlines()
            if line.split() and line.split()[0] in LAW_NAMES}
    assert list(rows) == list(LAW_NAMES)
    for law, line in rows.items():
        cells = [cell.split() for cell in line.split('|')[1:]]
        for k, cell in enumerate(cells):
            wmr, thesis, ratio, rest = cell
            run = next(r for r in data['runs']
                       if r['law'] == law and tuple(r['target']) == THESIS_TARGETS[k].goal)
            assert float(wmr) == pytest.approx(run['reach_time'], abs=0.006)
            assert float(thesis) == THESIS_REACH_TIMES[law][k]
            assert float(ratio) == pytest.approx(run['reach_time']
                                                 / run['reach_time_lower_bound'], abs=0.006)
            assert rest == 'yes'
    assert '45/45' in stdout


@pytest.mark.slow
def test_plots_per_family_and_target(reproduction) -> None:
    _, _, plots = reproduction
    names = sorted(path.name for path in plots.glob('*.png'))
    assert names == sorted(f'{family}_{target.name}.png'
                           for family in ('conventional', 'fuzzy', 'fp', 'fpi', 'fpid')
                           for target in THESIS_TARGETS)
    for path in plots.glob('*.png'):
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
        assert path.stat().st_size > 20_000  # three filled panels, not an empty canvas


@pytest.mark.slow
def test_unknown_law_is_a_clear_error_not_a_traceback() -> None:
    result = subprocess.run([sys.executable, str(SCRIPT), 'controllers', '--laws', 'p,f9m'],
                            cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert 'unknown law(s) f9m; valid laws are: p, pi, pid' in result.stderr
    assert 'Traceback' not in result.stderr
