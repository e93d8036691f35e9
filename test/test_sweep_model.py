"""Model error in the batch simulator (wmr_sim.model_error) and motor energy (wmr_sim.energy).

Truth: closed-form arcs and first-order step responses, the nominal run itself, and scipy's
solve_ivp integrating V_a * i_a of eq. 3.25 on its own.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_sim.batch import simulate
from wmr_sim.energy import armature_voltages, wheel_energy
from wmr_sim.model_error import ModelError
from wmr_sim.motor import armature_voltage
from wmr_sim.params import THESIS_ROBOT

pytestmark = pytest.mark.unit

SECOND_ORDER = replace(THESIS_ROBOT, motor_model='second_order')


def constant(left: float, right: float):
    return lambda t, pose, measured: (left, right)


def test_nominal_model_error_is_the_nominal_robot():
    def weave(t, pose, measured):
        return 2.0 + math.sin(t), 2.5 - math.cos(2.0 * t)
    nominal = simulate(weave, 3.0)
    same = simulate(weave, 3.0, model_error=ModelError())
    assert np.allclose(same.x, nominal.x, atol=1e-12)
    assert np.allclose(same.theta, nominal.theta, atol=1e-12)
    assert np.array_equal(same.odom_x, same.x) and np.array_equal(same.odom_theta, same.theta)
    assert nominal.odom_x is None


def test_unequal_wheel_radii_turn_the_robot_on_the_exact_arc():
    """Equal commands, left wheel 3 % larger: the true path is an arc, odometry sees a line."""
    error = ModelError(wheel_radius=(1.03, 1.0), wheel_separation=1.05)
    run = simulate(constant(2.0, 2.0), 4.0, model_error=error)
    # the driver holds omega = 2 / r_nominal on both wheels; the rims roll 2 * 1.03 and 2 m/s
    v_left, v_right = 2.0 * 1.03, 2.0
    separation = THESIS_ROBOT.wheel_separation * 1.05
    omega = (v_right - v_left) / separation
    radius = 0.5 * separation * (v_right + v_left) / (v_right - v_left)
    # with the first-order lag the wheels reach speed within ~10 ms; compare the heading rate
    # and the arc from then on
    late = run.t > 0.5
    rate = np.diff(run.theta[late]) / np.diff(run.t[late])
    assert np.allclose(rate, omega, rtol=1e-9)
    k = np.flatnonzero(late)[0]
    centre = (run.x[k] - radius * math.sin(run.theta[k]),
              run.y[k] + radius * math.cos(run.theta[k]))
    distances = np.hypot(run.x[late] - centre[0], run.y[late] - centre[1])
    assert np.allclose(distances, abs(radius), rtol=1e-9)
    # odometry believes in equal nominal wheels: a straight line along x at 2 m/s
    assert np.allclose(run.odom_y, 0.0, atol=1e-12) and np.allclose(run.odom_theta, 0.0)
    assert run.odom_x[-1] == pytest.approx(2.0 * 4.0, abs=0.01)
    assert run.v_left[-1] == pytest.approx(v_left, rel=1e-9)


def test_the_controller_sees_the_odometry_pose():
    seen = []

    def controller(t, pose, measured):
        seen.append(pose)
        return 2.0, 2.0
    run = simulate(controller, 1.0, model_error=ModelError(wheel_radius=(1.0, 1.03)))
    assert seen[-1] == pytest.approx((run.odom_x[-11], run.odom_y[-11], run.odom_theta[-11]))
    assert run.theta[-1] > 0.01  # the true robot turned left; the controller never knew


@pytest.mark.parametrize('params', [THESIS_ROBOT, SECOND_ORDER], ids=['first', 'second'])
def test_motor_gain_error_scales_the_steady_speed(params):
    run = simulate(constant(3.0, 3.0), 3.0 if params is SECOND_ORDER else 0.5, params=params,
                   model_error=ModelError(motor_gain=(0.8, 1.2)))
    if params is THESIS_ROBOT:
        assert run.v_left[-1] == pytest.approx(2.4, rel=1e-9)
        assert run.v_right[-1] == pytest.approx(3.6, rel=1e-9)
    else:  # eq. 3.25's DC gain K / (R c + K_b K) with K scaled
        def gain(k):
            p = params
            return k / (p.armature_resistance * p.viscous_friction + p.back_emf_constant * k)
        k = params.torque_constant
        assert run.v_left[-1] / 3.0 == pytest.approx(gain(0.8 * k) / gain(k), rel=1e-3)


def test_time_constant_and_payload_slow_the_first_order_wheel():
    error = ModelError(motor_time_constant=(1.2, 1.0), payload_inertia=1.0)
    run = simulate(constant(3.0, 3.0), 0.02, model_error=error)
    tau = THESIS_ROBOT.motor_time_constant
    for wheel, lag in ((run.v_left, 1.2 * 2.0 * tau), (run.v_right, 2.0 * tau)):
        assert np.allclose(wheel, 3.0 * (1.0 - np.exp(-run.t / lag)), atol=1e-9)


def test_odometry_noise_grows_with_the_square_root_of_the_distance():
    """Straight run of 8 m: the odometry's x error has std k sqrt(d_wheel / 2) (two wheels)."""
    level = 0.01
    errors = []
    for seed in range(60):
        run = simulate(constant(2.0, 2.0), 4.0,
                       model_error=ModelError(odometry_noise=level, noise_seed=seed))
        errors.append(run.odom_x[-1] - run.x[-1])
    travelled = simulate(constant(2.0, 2.0), 4.0).x[-1]
    expected = level * math.sqrt(travelled) / math.sqrt(2.0)  # mean of two wheels' errors
    assert np.std(errors) == pytest.approx(expected, rel=0.3)
    again = simulate(constant(2.0, 2.0), 4.0,
                     model_error=ModelError(odometry_noise=level, noise_seed=5))
    assert again.odom_x[-1] - again.x[-1] == errors[5]  # same seed, same noise


def test_model_error_rejects_bad_ratios():
    for bad in ({'wheel_radius': (1.0, 0.0)}, {'motor_gain': (1.0,)}, {'wheel_separation': -1},
                {'odometry_noise': math.nan}, {'noise_seed': -1}, {'payload_inertia': -0.1}):
        with pytest.raises(ValueError):
            ModelError(**bad)


def test_armature_voltages_match_the_driver():
    limited = replace(THESIS_ROBOT, max_voltage=500.0)
    commands = np.linspace(-8.0, 8.0, 33)
    for params in (THESIS_ROBOT, limited, SECOND_ORDER):
        assert np.allclose(armature_voltages(commands, params),
                           [armature_voltage(c, params) for c in commands], rtol=1e-15)


def test_first_order_energy_at_constant_speed():
    """At steady state omega = K_m V: P = V (V - K_b omega) / R_a, times the duration."""
    params = THESIS_ROBOT
    run = simulate(constant(2.0, 2.0), 2.0)
    left, right = wheel_energy(run, params)
    volts = 2.0 / params.wheel_radius / params.motor_gain
    omega = 2.0 / params.wheel_radius
    power = volts * (volts - params.back_emf_constant * omega) / params.armature_resistance
    # start-up: during the 1.25 ms lag the current is higher; its extra charge is
    # K_b * (omega_ss * tau) / R_a, worth V times that
    extra = volts * params.back_emf_constant * omega * params.motor_time_constant \
        / params.armature_resistance
    assert left == right
    assert left == pytest.approx(power * 2.0 + extra, rel=1e-6)


def test_second_order_energy_matches_solve_ivp():
    params = SECOND_ORDER
    run = simulate(constant(1.0, 1.0), 1.5, params=params)
    left, _ = wheel_energy(run, params)
    volts = armature_voltage(1.0, params)
    p = params

    def rhs(t, state):
        current, omega, energy = state
        return [(volts - p.armature_resistance * current - p.back_emf_constant * omega)
                / p.armature_inductance,
                (p.torque_constant * current - p.viscous_friction * omega) / p.rotor_inertia,
                volts * current]
    truth = solve_ivp(rhs, (0.0, run.t[-1]), [0.0, 0.0, 0.0], rtol=1e-10, atol=1e-12)
    assert left == pytest.approx(truth.y[2, -1], rel=1e-6)


def test_energy_counts_no_regeneration():
    """Slowing from 2 to 0.5 m/s drives current back into the supply; it is not credited."""
    params = SECOND_ORDER
    run = simulate(lambda t, pose, m: (2.0, 2.0) if t < 0.5 else (0.5, 0.5), 1.0, params=params)
    drawn, _ = wheel_energy(run, params)
    p = params

    def rhs(t, state, volts):
        current, omega, positive, net = state
        power = volts * current
        return [(volts - p.armature_resistance * current - p.back_emf_constant * omega)
                / p.armature_inductance,
                (p.torque_constant * current - p.viscous_friction * omega) / p.rotor_inertia,
                max(power, 0.0), power]
    state = [0.0, 0.0, 0.0, 0.0]
    for (start, stop), speed in (((0.0, 0.5), 2.0), ((0.5, run.t[-1]), 0.5)):
        part = solve_ivp(rhs, (start, stop), state, args=(armature_voltage(speed, params),),
                         rtol=1e-10, atol=1e-12, max_step=1e-3)
        state = part.y[:, -1]
    assert state[3] < state[2] - 1.0  # there was regeneration to leave out
    assert drawn == pytest.approx(state[2], rel=1e-3)
