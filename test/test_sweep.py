"""Robustness sweep (wmr_control.robustness, scripts/sweep.py).

Truth: the drawing ranges the issue specifies, numpy's percentiles recomputed from the runs,
the nominal robot (a sweep sample equal to the model reproduces run_goal), and the run order.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wmr_control.evaluation import run_goal
from wmr_control.robustness import draw, summary
from wmr_control.tuning import EvalTask, LawSetting, evaluate
from wmr_sim.model_error import ModelError

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'scripts'))
import sweep  # noqa: E402  (scripts/sweep.py)


@pytest.mark.unit
def test_draws_are_seeded_and_inside_the_stated_ranges():
    draws = [draw(7, k) for k in range(300)]
    assert draws[:5] == [draw(7, k) for k in range(5)]
    assert draw(7, 0) != draw(8, 0)
    errors = [error for error, _ in draws]
    latencies = {latency for _, latency in draws}
    assert latencies == {1, 2, 3}

    def spread(values, low, high):
        values = np.asarray(values)
        assert values.min() >= low and values.max() <= high
        margin = 0.1 * (high - low)
        assert values.min() < low + margin and values.max() > high - margin
    for wheel in (0, 1):
        spread([e.motor_gain[wheel] for e in errors], 0.8, 1.2)
        spread([e.motor_time_constant[wheel] for e in errors], 0.8, 1.2)
        spread([e.wheel_radius[wheel] for e in errors], 0.97, 1.03)
    spread([e.wheel_separation for e in errors], 0.95, 1.05)
    spread([e.payload_inertia for e in errors], 0.0, 1.0)
    spread([e.odometry_noise for e in errors], 0.0, 0.01)
    # left and right radii are drawn independently
    left = [e.wheel_radius[0] for e in errors]
    right = [e.wheel_radius[1] for e in errors]
    assert abs(np.corrcoef(left, right)[0, 1]) < 0.2


@pytest.mark.unit
def test_a_nominal_sample_is_the_nominal_run():
    """ModelError() and no latency: the odometry-judged run equals run_goal's."""
    nominal = evaluate(EvalTask('f3mpi', LawSetting(), (10.0, 10.0)))
    perturbed = evaluate(EvalTask('f3mpi', LawSetting(), (10.0, 10.0), model_error=ModelError()))
    assert perturbed['reach_time'] == pytest.approx(nominal['reach_time'], abs=1e-9)
    assert perturbed['final_distance'] == pytest.approx(nominal['final_distance'], abs=1e-9)
    direct = run_goal('f3mpi', (10.0, 10.0)).metrics
    assert nominal['reach_time'] == pytest.approx(direct.reach_time)


@pytest.mark.unit
def test_latency_and_radius_error_change_the_run():
    error = ModelError(wheel_radius=(1.03, 0.97))
    nominal = evaluate(EvalTask('p', LawSetting(), (10.0, 10.0)))
    late = evaluate(EvalTask('p', LawSetting(), (10.0, 10.0), command_latency=0.03))
    bent = evaluate(EvalTask('p', LawSetting(), (10.0, 10.0), model_error=error))
    assert late['overshoot'] > nominal['overshoot'] + 0.05  # 30 ms late at ~2 m/s
    # odometry thinks it arrived; the true robot curved away by the radius mismatch
    assert bent['reached'] and bent['final_distance'] > 1.0


@pytest.fixture(scope='module')
def small_sweep(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp('sweep') / 'sweep.json'
    assert sweep.main(['--laws', 'p,f3m', '--samples', '3', '--seed', '2', '--workers', '0',
                       '--no-progress', '--json', str(out)]) == 0
    return json.loads(out.read_text())


@pytest.mark.unit
def test_sweep_writes_every_run_with_its_perturbation(small_sweep):
    runs = small_sweep['runs']
    keys = [(r['law'], r['sample'], r['target']) for r in runs]
    assert keys == [(law, k, t) for law in ('p', 'f3m') for k in range(3)
                    for t in ('10x10y', '30x10y', '60x20y')]
    for run in runs:
        expected, latency = draw(2, run['sample'])
        assert run['perturbation'] == {**expected.to_dict(), 'command_latency_periods': latency}
        assert run['setting'] == 'thesis'
        for key in ('reached', 'reach_time', 'overshoot', 'settling', 'peak_acceleration',
                    'energy', 'final_distance', 'objective'):
            assert key in run
    # the same robots for every law
    assert [r['perturbation'] for r in runs if r['law'] == 'p'] == \
        [r['perturbation'] for r in runs if r['law'] == 'f3m']


@pytest.mark.unit
def test_summary_is_recomputed_from_the_runs(small_sweep):
    for law in ('p', 'f3m'):
        mine = [r for r in small_sweep['runs'] if r['law'] == law]
        row = small_sweep['summary'][f'{law}/thesis']
        assert row == summary(mine)[law]
        reached = [r['reach_time'] for r in mine if r['reached']]
        assert row['success_rate'] == pytest.approx(len(reached) / len(mine))
        if reached:
            assert row['reach_time_p50'] == pytest.approx(np.median(reached))
            assert row['reach_time_p95'] == pytest.approx(np.percentile(reached, 95))


@pytest.mark.unit
def test_sweep_with_tuned_runs_both_settings(tmp_path):
    tuned = {'laws': {'p': {'tuned': {'gains': {'kp': 3.0, 'ki': 0.0, 'kd': 0.0},
                                       'membership': None}}},
             'held_out_targets': [{'name': 'near', 'goal': [4.0, 1.0]}]}
    tuned_file = tmp_path / 'tuned.json'
    tuned_file.write_text(json.dumps(tuned))
    out = tmp_path / 'sweep.json'
    assert sweep.main(['--laws', 'p', '--samples', '2', '--tuned', str(tuned_file),
                       '--targets', 'held-out', '--workers', '0', '--no-progress',
                       '--json', str(out)]) == 0
    data = json.loads(out.read_text())
    assert sorted(data['summary']) == ['p/thesis', 'p/tuned']
    assert {(r['setting'], r['target']) for r in data['runs']} == {('thesis', 'near'),
                                                                   ('tuned', 'near')}
    slow = [r for r in data['runs'] if r['setting'] == 'tuned']
    fast = [r for r in data['runs'] if r['setting'] == 'thesis']
    # Kp 3 on a 4.1 m goal starts at 12 m/s asked -> both saturate; the tuned one brakes
    # earlier (at 2 m from the goal instead of 0.3 m), so it arrives later
    assert all(s['reach_time'] > f['reach_time'] for s, f in zip(slow, fast, strict=True))


@pytest.mark.parametrize('args, message', [
    (['--laws', 'nosuch'], 'unknown law(s) nosuch'),
    (['--samples', '0'], '--samples: must be >= 1'),
    (['--samples', 'many'], "'many' is not an integer"),
    (['--tuned', '/nonexistent.json'], 'cannot read --tuned'),
    (['--targets', 'held-out'], 'needs --tuned'),
    (['--motor-model', 'third_order'], 'invalid choice'),
    (['--json', '/nonexistent-dir/s.json'], 'does not exist'),
    (['--workers', '-1'], '--workers: must be >= 0'),
])
@pytest.mark.unit
def test_bad_arguments_give_one_line_and_exit_2(args, message, capsys):
    try:
        code = sweep.main(args)
    except SystemExit as stop:
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err


@pytest.mark.unit
def test_a_file_that_is_not_a_tune_result_is_a_usage_error(tmp_path, capsys):
    bad = tmp_path / 'bad.json'
    bad.write_text('{"laws": {"pi": {}}}')
    assert sweep.main(['--laws', 'p', '--tuned', str(bad)]) == 2
    assert 'no tuned setting for p' in capsys.readouterr().err


@pytest.mark.slow
def test_sweep_help_lists_exit_codes():
    done = subprocess.run([sys.executable, str(REPO / 'scripts' / 'sweep.py'), '--help'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and 'exit codes:' in done.stdout
