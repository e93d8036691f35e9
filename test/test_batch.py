"""wmr_sim.batch.simulate: analytic runs, an independent ODE solution, the contract's timing."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO_ROOT

from wmr_sim.batch import simulate
from wmr_sim.params import RobotParams

from support.references import scipy_reference

# Geometry other than the defaults, so no test depends on wmr_control's calibration.
ROBOT = RobotParams(wheel_separation=0.37, wheel_radius=0.08)
TAU = ROBOT.motor_time_constant  # [s] eq. 3.28


def constant(left: float, right: float):
    return lambda t, pose, wheel_speeds: (left, right)


def rolled(t: float) -> float:
    """Distance per unit speed setpoint a first-order wheel rolls from rest:
    t - tau (1 - e^-t/tau)."""
    return t - TAU * (1.0 - math.exp(-t / TAU))


@pytest.mark.unit
def test_samples_and_initial_pose() -> None:
    result = simulate(constant(0.0, 0.0), 0.5, params=ROBOT, initial_pose=(1.0, 2.0, 3.0))
    assert len(result) == 501 and result.t[0] == 0.0 and result.t[-1] == pytest.approx(0.5)
    assert (result.x[0], result.y[0], result.theta[0]) == (1.0, 2.0, 3.0)
    assert result.final_pose == pytest.approx((1.0, 2.0, 3.0), abs=0)
    for name in ('t', 'x', 'y', 'theta', 'v_left', 'v_right', 'cmd_left', 'cmd_right'):
        assert getattr(result, name).shape == (501,)


@pytest.mark.unit
def test_straight_run_equals_the_motor_closed_form() -> None:
    result = simulate(constant(2.0, 2.0), 1.0, params=ROBOT, initial_pose=(0.0, 0.0, 0.5))
    distance = 2.0 * rolled(1.0)
    assert result.final_pose == pytest.approx(
        (distance * math.cos(0.5), distance * math.sin(0.5), 0.5), abs=1e-9)
    np.testing.assert_allclose(result.v_left, 2.0 * (1.0 - np.exp(-result.t / TAU)), atol=1e-9)


@pytest.mark.unit
@pytest.mark.parametrize('physics_step', [1e-4, 1e-3, 1e-2, 0.1])
def test_constant_commands_from_rest_give_the_exact_arc(physics_step: float) -> None:
    # Both wheels follow the same first-order transient, so the speed ratio, hence the
    # curvature, is constant from t = 0: the path is an exact circle (eq. 3.4).
    left, right = 1.0, 3.0
    result = simulate(constant(left, right), 2.0, params=ROBOT, physics_step=physics_step,
                      control_period=0.1)
    heading = (right - left) / ROBOT.wheel_separation * rolled(2.0)
    radius = 0.5 * ROBOT.wheel_separation * (right + left) / (right - left)
    assert result.final_pose == pytest.approx(
        (radius * math.sin(heading), radius * (1.0 - math.cos(heading)), heading), abs=1e-9)


@pytest.mark.unit
def test_feedback_run_matches_scipy_ode_solution() -> None:
    """Motors (eq. 3.28) + eq. 3.9 solved by scipy, control period by control period."""
    goal = (3.0, 2.0)

    def go_to_goal(t, pose, wheel_speeds):
        distance = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        heading_error = math.remainder(
            math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2], 2.0 * math.pi)
        speed = min(2.0, distance)
        return speed - 1.5 * heading_error, speed + 1.5 * heading_error

    result = simulate(go_to_goal, 3.0, params=ROBOT)
    reference = scipy_reference(go_to_goal, ROBOT, 3.0, tolerance=1e-12)
    assert result.final_pose == pytest.approx(reference, abs=1e-5)


@pytest.mark.unit
def test_controller_is_sampled_at_control_instants_with_the_current_state() -> None:
    calls = []

    def recorder(t, pose, wheel_speeds):
        calls.append((t, pose, wheel_speeds))
        return 1.0 + t, 1.5

    result = simulate(recorder, 0.1, params=ROBOT, control_period=0.02)
    assert [round(t, 12) for t, _, _ in calls] == [0.0, 0.02, 0.04, 0.06, 0.08]
    for t, pose, wheel_speeds in calls:
        index = round(t / 1e-3)
        assert pose == (result.x[index], result.y[index], result.theta[index])
        assert wheel_speeds == (result.v_left[index], result.v_right[index])
    # zero-order hold: the command changes only at the control instants
    assert np.all(result.cmd_left[20:40] == 1.02) and result.cmd_left[40] == 1.04
    assert np.all(result.cmd_right == 1.5)


@pytest.mark.unit
def test_stop_ends_the_run_at_a_control_instant() -> None:
    result = simulate(constant(2.0, 2.0), 10.0, params=ROBOT,
                      stop=lambda t, pose: pose[0] >= 1.0)
    assert result.x[-1] >= 1.0 and result.x[-11] < 1.0  # the first control instant past 1 m
    assert round(result.t[-1] / 0.01) * 0.01 == pytest.approx(result.t[-1])


@pytest.mark.unit
def test_command_latency_delays_the_command() -> None:
    prompt = simulate(constant(1.0, 1.0), 0.2, params=ROBOT)
    late = simulate(constant(1.0, 1.0), 0.2, params=ROBOT, command_latency=0.01)
    assert np.all(late.cmd_left[:10] == 0.0) and np.all(late.cmd_left[10:] == 1.0)
    np.testing.assert_allclose(late.x[10:], prompt.x[:-10], atol=1e-15)


@pytest.mark.unit
def test_commands_are_saturated_like_the_nodes() -> None:
    result = simulate(constant(50.0, -50.0), 0.1, params=ROBOT)
    assert result.v_left.max() == pytest.approx(ROBOT.max_wheel_speed, rel=1e-9)
    assert result.v_right.min() == pytest.approx(-ROBOT.max_wheel_speed, rel=1e-9)
    assert result.cmd_left[-1] == 50.0  # the command as given; the driver limits it


@pytest.mark.unit
def test_same_inputs_same_result() -> None:
    def wobble(t, pose, wheel_speeds):
        return 1.0 + math.sin(5.0 * t), 1.0 + pose[1]

    first, second = simulate(wobble, 2.0, params=ROBOT), simulate(wobble, 2.0, params=ROBOT)
    for name in ('x', 'y', 'theta', 'v_left', 'v_right', 'cmd_left'):
        assert np.array_equal(getattr(first, name), getattr(second, name))


@pytest.mark.unit
@pytest.mark.parametrize('value,match', [
    ((float('nan'), 1.0), 'non-finite'),
    ((1.0,), r'\(left, right\)'),
    ('fast', r'\(left, right\)'),
])
def test_bad_controller_output_is_a_clear_error(value, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        simulate(lambda t, pose, speeds: value, 1.0, params=ROBOT)


@pytest.mark.unit
@pytest.mark.parametrize('kwargs,match', [
    ({'control_period': 0.0105}, 'control_period'),
    ({'physics_step': -1e-3}, 'physics_step'),
    ({'command_latency': 0.0005}, 'command_latency'),
    ({'initial_pose': (0.0, float('nan'), 0.0)}, 'initial_pose'),
])
def test_bad_arguments_are_clear_errors(kwargs, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        simulate(constant(1.0, 1.0), 1.0, params=ROBOT, **kwargs)


def _readme_simulation_section() -> str:
    text = (REPO_ROOT / 'README.md').read_text()
    start = text.index('## Simulation (wmr_sim)')
    return text[start:text.index('\n## ', start + 1)]


@pytest.mark.slow
def test_readme_example_prints_what_the_readme_says() -> None:
    section = _readme_simulation_section()
    code = re.search(r'```python\n(.*?)```', section, flags=re.DOTALL).group(1)
    claimed = re.search(r'```\n\nprints `([^`]*)`', section).group(1)
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            cwd=REPO_ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == claimed


@pytest.mark.slow
def test_bench_batch_part_runs() -> None:
    result = subprocess.run([sys.executable, str(REPO_ROOT / 'bench' / 'sim_bench.py'),
                             '--no-graph', '--duration', '2'], capture_output=True, text=True,
                            cwd=REPO_ROOT, timeout=300)
    assert result.returncode == 0, result.stderr
    assert re.search(r'speed\s+\d+ x real time', result.stdout), result.stdout
    assert 'vs plain per-step loop' in result.stdout and 'vs scipy solve_ivp' in result.stdout
