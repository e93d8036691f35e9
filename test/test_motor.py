"""wmr_sim.motor: the DC motor against its closed form and python-control; the driver limits."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg

from wmr_sim.motor import DcMotor, armature_voltage, expm, state_space, zero_order_hold
from wmr_sim.params import THESIS_ROBOT, RobotParams

pytestmark = pytest.mark.unit

FIRST = THESIS_ROBOT  # eq. 3.28: K_m = 0.05 rad/s per V, tau = 0.00125 s
SECOND = RobotParams(motor_model='second_order')  # eq. 3.25 with the line-459 parameters
VOLTAGE = 240.0  # [V] a step of the armature voltage


def first_order_closed_form(t: np.ndarray, voltage: float) -> tuple[np.ndarray, np.ndarray]:
    """omega(t) and angle(t) of tau omega' + omega = K V from rest (eq. 3.27)."""
    gain, tau = FIRST.motor_gain, FIRST.motor_time_constant
    omega = gain * voltage * (1.0 - np.exp(-t / tau))
    angle = gain * voltage * (t - tau * (1.0 - np.exp(-t / tau)))
    return omega, angle


@pytest.mark.parametrize('dt', [1e-4, 1e-3, 1e-2])
def test_first_order_step_response_equals_the_closed_form(dt: float) -> None:
    motor = DcMotor(FIRST, dt)
    states = motor.advance(motor.initial_state(), VOLTAGE, round(0.05 / dt))
    t = dt * np.arange(1, len(states) + 1)
    omega, angle = first_order_closed_form(t, VOLTAGE)
    np.testing.assert_allclose(states[:, -2], omega, rtol=0, atol=1e-6)
    np.testing.assert_allclose(states[:, -1], angle, rtol=0, atol=1e-6)


@pytest.mark.parametrize('params', [FIRST, SECOND], ids=['eq3.28', 'eq3.25'])
def test_step_response_equals_python_control_forced_response(params: RobotParams) -> None:
    if params.motor_model == 'first_order':  # omega(s)/V(s) = K / (tau s + 1), eq. 3.27
        plant = control.tf([params.motor_gain], [params.motor_time_constant, 1.0])
        duration, dt = 0.02, 1e-4
    else:  # eq. 3.25: K_ma / ((L_a s + R_a)(J s + c) + K_b K_ma)
        la, ra = params.armature_inductance, params.armature_resistance
        j, c = params.rotor_inertia, params.viscous_friction
        kt, kb = params.torque_constant, params.back_emf_constant
        plant = control.tf([kt], [la * j, la * c + ra * j, ra * c + kb * kt])
        duration, dt = 1.0, 1e-3
    t = np.linspace(0.0, duration, round(duration / dt) + 1)
    reference = control.forced_response(plant, T=t, U=np.full_like(t, VOLTAGE)).outputs
    motor = DcMotor(params, dt)
    states = motor.advance(motor.initial_state(), VOLTAGE, len(t) - 1)
    omega = np.concatenate([[0.0], states[:, -2]])
    np.testing.assert_allclose(omega, reference, rtol=0, atol=1e-6)


def test_result_does_not_depend_on_the_step_size() -> None:
    coarse = DcMotor(SECOND, 1e-2)
    fine = DcMotor(SECOND, 1e-3)
    state = coarse.initial_state()
    a = coarse.advance(state, 12.0, 7)[-1]
    b = fine.advance(state, 12.0, 70)[-1]
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_expm_matches_scipy() -> None:
    for params in (FIRST, SECOND):
        a, _ = state_space(params)
        for dt in (1e-4, 1e-2, 1.0):
            np.testing.assert_allclose(expm(a * dt), scipy.linalg.expm(a * dt),
                                       rtol=1e-12, atol=1e-12)


def test_zero_order_hold_of_the_first_order_model_by_hand() -> None:
    a, b = state_space(FIRST)
    dt = 1e-3
    phi, gamma = zero_order_hold(a, b, dt)
    decay = math.exp(-dt / FIRST.motor_time_constant)
    np.testing.assert_allclose(phi, [[decay, 0.0], [FIRST.motor_time_constant * (1 - decay), 1.0]],
                               rtol=1e-12)
    np.testing.assert_allclose(
        gamma, [FIRST.motor_gain * (1 - decay),
                FIRST.motor_gain * (dt - FIRST.motor_time_constant * (1 - decay))], rtol=1e-12)


@pytest.mark.parametrize('params', [FIRST, SECOND], ids=['eq3.28', 'eq3.25'])
def test_driver_steady_state_speed_equals_the_setpoint(params: RobotParams) -> None:
    motor = DcMotor(params, 1e-3)
    state = motor.advance(motor.initial_state(), motor.voltage(2.5), 20_000)[-1]
    assert motor.rim_speed(state) == pytest.approx(2.5, rel=1e-9)


def test_speed_saturation_at_max_wheel_speed() -> None:
    assert armature_voltage(10.0, FIRST) == armature_voltage(FIRST.max_wheel_speed, FIRST)
    assert armature_voltage(-10.0, FIRST) == -armature_voltage(FIRST.max_wheel_speed, FIRST)
    motor = DcMotor(FIRST, 1e-3)
    state = motor.advance(motor.initial_state(), motor.voltage(10.0), 200)[-1]
    assert motor.rim_speed(state) == pytest.approx(FIRST.max_wheel_speed, rel=1e-9)


def test_voltage_saturation_at_max_voltage() -> None:
    params = RobotParams(max_voltage=24.0)  # the datasheet's nominal voltage (appendix A)
    assert armature_voltage(6.0, params) == 24.0
    assert armature_voltage(-6.0, params) == -24.0
    motor = DcMotor(params, 1e-3)
    state = motor.advance(motor.initial_state(), motor.voltage(6.0), 200)[-1]
    # K_m * 24 V * r: what eq. 3.28 gives with a 24 V supply
    assert motor.rim_speed(state) == pytest.approx(0.05 * 24.0 * params.wheel_radius, rel=1e-9)


def test_no_voltage_limit_by_default() -> None:
    assert THESIS_ROBOT.max_voltage == math.inf
    expected = 6.0 / THESIS_ROBOT.wheel_radius / THESIS_ROBOT.motor_gain
    assert armature_voltage(6.0) == pytest.approx(expected)


def test_initial_state_in_steady_state_stays_there() -> None:
    motor = DcMotor(SECOND, 1e-3)
    state = motor.initial_state(wheel_speed=1.5, angle=2.0)
    after = motor.advance(state, motor.voltage(1.5), 100)
    np.testing.assert_allclose(after[:, -2], 1.5 / SECOND.wheel_radius, rtol=1e-9)
    assert after[-1, -1] == pytest.approx(2.0 + 0.1 * 1.5 / SECOND.wheel_radius, rel=1e-9)


def test_advance_equals_repeated_single_steps() -> None:
    motor = DcMotor(SECOND, 1e-3)
    state = motor.initial_state()
    many = motor.advance(state, 5.0, 150)  # longer than the precomputed chunk
    for index in range(150):
        state = motor.step(state, 5.0)
        np.testing.assert_allclose(many[index], state, rtol=1e-12, atol=1e-12)


def test_bad_physics_step_is_rejected() -> None:
    with pytest.raises(ValueError, match='physics_step'):
        DcMotor(FIRST, 0.0)
    with pytest.raises(ValueError, match='physics_step'):
        DcMotor(FIRST, float('nan'))


def test_advance_states_equals_advance_per_motor() -> None:
    motor = DcMotor(SECOND, 1e-3)
    states = np.stack([motor.initial_state(0.5, 1.0), motor.initial_state(-1.0, 0.0)], axis=1)
    both = motor.advance_states(states, np.array([3.0, -7.0]), 130)
    for column, voltage in enumerate((3.0, -7.0)):
        np.testing.assert_allclose(both[:, :, column],
                                   motor.advance(states[:, column], voltage, 130),
                                   rtol=1e-12, atol=1e-12)
