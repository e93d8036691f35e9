"""Tuning (wmr_control.tuning, wmr_control.objective, scripts/tune.py).

Truth: the thesis's own setting as the baseline the tuned law must beat on held-out goals;
scikit-fuzzy for the tuned membership functions; closed forms for the objective's terms; a
brute-force Pareto filter.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import skfuzzy

from wmr_control.evaluation import run_goal
from wmr_control.gains import THESIS_GAINS, THESIS_TARGETS
from wmr_control.laws import LAW_NAMES, make_law
from wmr_control.membership import MembershipFunctions, peaks_from_gaps
from wmr_control.objective import Weights, reference_acceleration, reference_energy, terms
from wmr_control.rules import F5M, build_controller
from wmr_control.tuning import (
    LawSetting,
    ParameterSpace,
    held_out_targets,
    pareto_front,
    setting_from_dict,
    training_targets,
)
from wmr_sim.batch import SimResult

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'scripts'))
import tune  # noqa: E402  (scripts/tune.py)

SMALL = ['--trials', '10', '--population', '5', '--train-targets', '2', '--held-out', '1',
         '--workers', '0', '--no-progress']


@pytest.fixture(scope='module')
def small_run(tmp_path_factory) -> dict:
    """tune.py with a small budget for three laws, one per kind of free parameter."""
    out = tmp_path_factory.mktemp('tune') / 'tuned.json'
    assert tune.main(['--laws', 'pid,f3m,f3mpi', '--seed', '3', *SMALL, '--json', str(out)]) == 0
    return json.loads(out.read_text())


@pytest.mark.unit
@pytest.mark.parametrize('law', ['pid', 'f3m', 'f3mpi'])
def test_small_budget_beats_the_thesis_setting_on_held_out_goals(small_run, law):
    entry = small_run['laws'][law]
    held = entry['held_out']
    assert held['tuned_mean_objective'] < held['thesis_mean_objective']
    assert entry['train']['tuned_objective'] < entry['train']['thesis_objective']
    # every held-out goal, the thesis's three among them, has every term for both settings
    names = [t['name'] for t in small_run['held_out_targets']]
    assert names[:3] == [t.name for t in THESIS_TARGETS] and len(names) == 4
    for which in ('thesis', 'tuned'):
        assert sorted(held[which]) == sorted(names)
        for result in held[which].values():
            assert result['reached']
            for key in ('reach_time', 'bound_ratio', 'overshoot', 'settling',
                        'peak_acceleration', 'energy', 'objective'):
                assert math.isfinite(result[key])
    assert entry['evaluations'] == 10
    assert len(entry['history']) == 11  # the thesis's setting, then 2 generations of 5


@pytest.mark.unit
def test_held_out_thesis_rows_are_the_thesis_setting(small_run):
    """The 'thesis' column is run_goal with the thesis's gains and evenly spaced terms."""
    run = run_goal('f3mpi', (30.0, 10.0), duration=30.0, settle=0.5)
    reported = small_run['laws']['f3mpi']['held_out']['thesis']['30x10y']
    assert reported['reach_time'] == pytest.approx(run.metrics.reach_time, abs=1e-9)


@pytest.mark.unit
def test_training_and_held_out_goals_are_seeded_and_apart():
    assert training_targets(5) == training_targets(5)
    assert training_targets(5) != training_targets(6)
    train = {t.goal for t in training_targets(5, 20)}
    test = {t.goal for t in held_out_targets(5, 20)}
    assert not train & test
    assert {t.goal for t in THESIS_TARGETS} <= test
    for target in list(training_targets(5, 50)):
        distance, bearing = math.hypot(*target.goal), math.atan2(target.goal[1], target.goal[0])
        assert 4.99 <= distance <= 65.01 and abs(bearing) <= 1.0 + 1e-3


@pytest.mark.unit
def test_tuning_is_deterministic_for_a_seed(small_run, tmp_path):
    again = tmp_path / 'again.json'
    assert tune.main(['--laws', 'pid,f3m,f3mpi', '--seed', '3', *SMALL, '--json', str(again)]) == 0
    assert json.loads(again.read_text()) == small_run
    other = tmp_path / 'other.json'
    assert tune.main(['--laws', 'p,pid', '--seed', '4', *SMALL, '--json', str(other)]) == 0
    assert json.loads(other.read_text())['laws']['pid']['tuned'] != \
        small_run['laws']['pid']['tuned']


@pytest.mark.unit
@pytest.mark.parametrize('law', LAW_NAMES)
def test_the_search_starts_from_the_thesis_setting(law):
    """x0 decodes to the thesis's 30x10y gains and to wmr's evenly spaced terms."""
    space = ParameterSpace(law)
    setting = space.decode(space.x0)
    law_ = make_law(law, THESIS_TARGETS[1], gains=setting.gains, membership=setting.membership)
    thesis = make_law(law, THESIS_TARGETS[1])
    for d, e in ((31.6, 0.32), (5.0, -0.7), (0.3, 0.05), (20.0, 1.4)):
        tuned_cmd = law_.compute(d, e, 0.01)
        thesis_cmd = thesis.compute(d, e, 0.01)
        assert tuned_cmd == pytest.approx(thesis_cmd, abs=1e-9)
    if space.spec.pid_terms:
        assert setting.gains.kp == pytest.approx(THESIS_GAINS[law]['30x10y'].kp)
    assert space.dimension == len(space.names) == len(space.low) == len(space.high)


@pytest.mark.unit
def test_tuned_membership_functions_match_scikit_fuzzy():
    """A decoded F5M set (moved peaks, heading shoulders inside +-1 rad) against skfuzzy."""
    space = ParameterSpace('f5m')
    x = np.array([0.7, -0.4, 0.2, -1.0, 0.5, 0.3, math.log(0.6), 0.8])
    assert space.names[-2:] == ('heading_outer', 'heading_gap1')
    membership = space.decode(x).membership
    controller = build_controller(F5M, 20.0, membership=membership)
    rng = np.random.default_rng(0)
    distance = rng.uniform(0.0, 20.0, 200)
    heading = rng.uniform(-1.0, 1.0, 200)
    left, right = controller.infer_batch(distance, heading)
    universe = np.linspace(0.0, 6.0, 6001)

    def mf(variable, values):
        return {label: skfuzzy.trapmf(values, list(t.breakpoints)) for label, t in variable.terms}
    out_mf = mf(controller.speed, universe)
    mu_d, mu_h = mf(controller.distance, distance), mf(controller.heading, heading)
    for wheel, table, ours in (('right', F5M.right, right), ('left', F5M.left, left)):
        aggregate = np.zeros((len(distance), len(universe)))
        for i, h in enumerate(F5M.heading_terms):
            for j, d in enumerate(F5M.distance_terms):
                strength = np.fmin(mu_h[h], mu_d[d])
                aggregate = np.fmax(aggregate, np.fmin(strength[:, None],
                                                       out_mf[table[i][j]][None, :]))
        reference = np.array([skfuzzy.defuzz(universe, row, 'centroid') for row in aggregate])
        assert np.allclose(ours, reference, atol=2e-3), wheel
    # the heading shoulders sit at +-0.6 rad, symmetric about zero
    peaks = [row[1] if k else row[2] for k, row in enumerate(membership.heading)]
    assert peaks[0] == pytest.approx(0.5 - 0.3) and peaks[-1] == pytest.approx(0.5 + 0.3)
    assert sum(peaks) == pytest.approx(2.5)


@pytest.mark.unit
def test_peaks_from_gaps_and_partitions():
    assert peaks_from_gaps([1.0, 1.0, 2.0]) == pytest.approx((0.0, 0.25, 0.5, 1.0))
    part = MembershipFunctions.partition((0.0, 0.3, 1.0), (0.0, 0.5, 1.0), (0.0, 0.9, 1.0))
    assert part.distance[1] == (0.0, 0.3, 0.3, 1.0)
    with pytest.raises(ValueError):
        MembershipFunctions.partition((0.0, 0.6, 0.5, 1.0), (0.0, 1.0), (0.0, 1.0))
    with pytest.raises(ValueError):
        peaks_from_gaps([1.0, -1.0])
    setting = LawSetting(None, part)
    assert setting_from_dict(json.loads(json.dumps(setting.to_dict()))) == setting


def _result(t, x, y, theta, v_left, v_right):
    t = np.asarray(t, float)
    zeros = np.zeros_like(t)
    return SimResult(t=t, x=np.asarray(x, float), y=np.asarray(y, float),
                     theta=np.asarray(theta, float), v_left=np.asarray(v_left, float),
                     v_right=np.asarray(v_right, float), cmd_left=np.asarray(v_left, float),
                     cmd_right=np.asarray(v_right, float), angle_left=zeros,
                     angle_right=zeros)


@pytest.mark.unit
def test_objective_terms_on_a_constructed_run():
    """A straight run along x to (1, 0) that goes 0.3 m past, wheels speeding up linearly."""
    t = np.arange(0.0, 2.001, 0.001)
    x = np.minimum(t, 1.3)
    v = np.where(t < 1.0, 2.0 * t, 2.0)  # 2 m/s^2 until the reach instant at x = 0.9
    run = _result(t, x, np.zeros_like(t), np.zeros_like(t), v, v)
    weights = Weights(time=1.0, overshoot=1.0, settling=0.0, smoothness=1.0, energy=0.0)
    reach = float(t[np.flatnonzero(1.0 - x < 0.1)[0]])  # 0.9 s, give or take rounding of t
    assert reach == pytest.approx(0.9, abs=1.5e-3)
    out = terms(run, (1.0, 0.0), reached=True, reach_time=reach, heading_overshoot=0.0,
                settling=0.0, lower_bound=0.5, tolerance=0.1, weights=weights)
    assert out['overshoot'] == pytest.approx(0.3, abs=1e-9)
    assert out['peak_acceleration'] == pytest.approx(2.0, rel=1e-6)
    assert out['arrival_speed'] == pytest.approx(2.0 * reach, rel=1e-6)
    scale = reference_acceleration()
    assert out['objective'] == pytest.approx(reach / 0.5 + 0.3 / 0.1 + 2.0 / scale, rel=1e-6)
    # the stop at the goal counts: 2 m/s to 0 within one 1 ms step
    stopped = _result(t, x, np.zeros_like(t), np.zeros_like(t), np.where(t < 1.5, v, 0.0),
                      np.where(t < 1.5, v, 0.0))
    hard = terms(stopped, (1.0, 0.0), reached=True, reach_time=reach, heading_overshoot=0.0,
                 settling=0.0, lower_bound=0.5, tolerance=0.1, weights=weights)
    assert hard['peak_acceleration'] == pytest.approx(2.0 / 1e-3, rel=1e-6)
    missed = terms(run, (5.0, 0.0), reached=False, reach_time=math.nan, heading_overshoot=0.0,
                   settling=0.0, lower_bound=2.0, tolerance=0.1, weights=weights)
    assert missed['reach_time'] is None and missed['objective'] > 20.0


@pytest.mark.unit
def test_reference_acceleration_is_a_standing_start_through_the_lag():
    """6 m/s through tau = 1.25 ms, sampled every 1 ms: 6 (1 - exp(-0.8)) / 1 ms."""
    assert reference_acceleration() == pytest.approx(6.0 * (1.0 - math.exp(-0.8)) / 1e-3,
                                                     rel=1e-9)


@pytest.mark.unit
def test_reference_energy_is_steady_full_speed():
    """Two motors at 6 m/s: V = 60 / 0.05 = 1200 V, i = (1200 - 1.28 * 60) / 11.2 A."""
    power = 1200.0 * (1200.0 - 1.28 * 60.0) / 11.2
    assert reference_energy(12.0) == pytest.approx(2.0 * power * 2.0)


@pytest.mark.unit
def test_pareto_front_matches_brute_force():
    rng = np.random.default_rng(1)
    points = [tuple(p) for p in rng.uniform(0.0, 1.0, (200, 2))]
    front = set(pareto_front(points))
    brute = {k for k, p in enumerate(points)
             if not any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in points)}
    assert front == brute


def _script(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / 'scripts' / 'tune.py'), *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('args, message', [
    (['--laws', 'nosuch'], 'unknown law(s) nosuch'),
    (['--trials', '0'], '--trials: must be >= 1'),
    (['--population', '1'], '--population must be >= 2'),
    (['--trials', '4', '--population', '5'], 'must be at least --population'),
    (['--seed', '-1'], '--seed: must be >= 0'),
    (['--weights', 'speed=1'], 'unknown weight(s) speed'),
    (['--weights', 'time=-1'], 'weight time must be'),
    (['--json', '/nonexistent-dir/x.json'], 'does not exist'),
    (['--scheduler', 'localhost:8786'], 'must look like tcp://HOST:PORT'),
])
@pytest.mark.unit
def test_bad_arguments_give_one_line_and_exit_2(args, message, capsys):
    with pytest.raises(SystemExit) as stop:
        tune.main(args)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err


@pytest.mark.slow
def test_bad_argument_from_the_shell_has_no_traceback_and_help_lists_exit_codes():
    done = _script('--laws', 'nosuch')
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1 and 'Traceback' not in done.stderr
    help_text = _script('--help').stdout
    assert 'exit codes:' in help_text and '2  bad arguments' in help_text


@pytest.mark.slow
def test_tuning_and_sweep_cores_import_without_rclpy_or_dask():
    code = ("import sys; sys.modules['rclpy'] = None; sys.modules['distributed'] = None\n"
            "import wmr_control.membership, wmr_control.objective, wmr_control.tuning\n"
            "import wmr_control.robustness, wmr_control.cluster, wmr_control.thesis_fit\n"
            "import wmr_sim.model_error, wmr_sim.energy\n"
            "from wmr_control.cluster import Cluster\n"
            "with Cluster(workers=0) as c: print(c.map(abs, [-2]))\n")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == '[2]'
