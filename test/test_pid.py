"""wmr_control.pid: the discrete PID against python-control, closed forms and by-hand sums."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from wmr_control.pid import Pid, PidGains
from wmr_sim.motor import DcMotor
from wmr_sim.params import THESIS_ROBOT

pytestmark = pytest.mark.unit

DT = 1e-3  # [s] the simulator's physics step


def _pid_transfer_function(gains: PidGains, dt: float) -> control.TransferFunction:
    """C(z) = Kp + Ki dt z / (z - 1) + Kd (z - 1) / ((Tf + dt) z - Tf)  (wmr_control.pid)."""
    z = control.TransferFunction.z
    tf = gains.derivative_filter
    controller = gains.kp + gains.ki * dt * z / (z - 1)
    if gains.kd:
        controller = controller + gains.kd * (z - 1) / ((tf + dt) * z - tf)
    return control.TransferFunction(controller.num, controller.den, dt)


@pytest.mark.parametrize('kp,ki', [(20.0, 0.0375), (20.0, 8000.0), (2.0, 500.0)],
                         ids=['table-4.1-PI', 'fast-PI', 'slow-PI'])
def test_pi_speed_loop_around_motor_matches_python_control_step(kp: float, ki: float) -> None:
    """A PI closing the speed loop of the eq. 3.28 motor (the simulator's own DcMotor).

    python-control: the motor G(s) = 0.05 / (0.00125 s + 1) discretised with a zero-order
    hold, C(z) the PI, closed loop C G / (1 + C G), unit step in the speed setpoint.
    """
    steps = 400
    motor = DcMotor(THESIS_ROBOT, physics_step=DT)
    pi = Pid(PidGains(kp=kp, ki=ki))
    state = motor.initial_state()
    speeds = []
    for _ in range(steps):
        speed = DcMotor.angular_speed(state)  # [rad/s]
        speeds.append(speed)
        voltage = pi.update(1.0 - speed, DT)  # [V]
        state = motor.step(state, voltage)

    plant = control.sample_system(
        control.tf([THESIS_ROBOT.motor_gain], [THESIS_ROBOT.motor_time_constant, 1.0]), DT, 'zoh')
    loop = control.feedback(_pid_transfer_function(pi.gains, DT) * plant, 1)
    response = control.step_response(loop, T=np.arange(steps) * DT)
    expected = np.squeeze(response.outputs)
    assert np.max(np.abs(np.array(speeds) - expected)) < 1e-6
    assert abs(speeds[-1]) > 0.4  # the loop really responded


def test_full_pid_with_filtered_derivative_matches_python_control() -> None:
    gains = PidGains(kp=1.5, ki=3.0, kd=0.7, derivative_filter=0.02)
    rng = np.random.default_rng(5)
    error = np.concatenate([[0.0], rng.normal(size=299)])  # e starts at 0: no kick either way
    pid = Pid(gains)
    outputs = [pid.update(float(e), DT) for e in error]
    response = control.forced_response(_pid_transfer_function(gains, DT),
                                       T=np.arange(300) * DT, U=error)
    assert np.max(np.abs(np.array(outputs) - np.squeeze(response.outputs))) < 1e-9


def test_derivative_step_response_is_the_filtered_difference() -> None:
    # e: 0 then 1 forever. D_1 = Kd / (Tf + dt), then D_k = D_{k-1} Tf / (Tf + dt).
    kd, tf, dt = 2.0, 0.05, 0.01
    pid = Pid(PidGains(kp=0.0, kd=kd, derivative_filter=tf))
    pid.update(0.0, dt)
    outputs = [pid.update(1.0, dt) for _ in range(20)]
    expected = [kd / (tf + dt) * (tf / (tf + dt)) ** k for k in range(20)]
    assert outputs == pytest.approx(expected, rel=1e-12)


def test_no_derivative_kick_on_the_first_update_or_after_rebase() -> None:
    pid = Pid(PidGains(kp=1.0, kd=5.0))
    assert pid.update(3.0, 0.01) == pytest.approx(3.0)
    pid.rebase()
    assert pid.update(-2.0, 0.01) == pytest.approx(-2.0 + pid.derivative)
    assert pid.derivative == pytest.approx(0.0)


def test_clamping_anti_windup_by_hand() -> None:
    # Kp 0.5, Ki 1, dt 1/64 s (exact in binary), output limit 1, error 1 for 1000 steps:
    # the integral grows by 1/64 a step until the output 0.5 + k/64 reaches 1 at k = 32
    # and then stays at 0.5. An error of -0.25 then gives at once
    # -0.125 + 0.5 - 0.25/64 = 0.37109375; a wound-up integral (15.6) would keep the
    # output pinned at the limit.
    dt = 1.0 / 64.0
    pid = Pid(PidGains(kp=0.5, ki=1.0), output_limits=(-1.0, 1.0))
    for _ in range(1000):
        assert pid.update(1.0, dt) <= 1.0
    assert pid.integral == 0.5
    assert pid.update(-0.25, dt) == 0.37109375


def test_hold_integral_freezes_the_integral() -> None:
    pid = Pid(PidGains(kp=0.0, ki=2.0))
    pid.update(1.0, 0.1)
    assert pid.integral == pytest.approx(0.2)
    for _ in range(5):
        assert pid.update(1.0, 0.1, hold_integral=True) == pytest.approx(0.2)
    assert pid.update(1.0, 0.1) == pytest.approx(0.4)


def test_angle_error_wrap_is_not_a_derivative_spike() -> None:
    pid = Pid(PidGains(kp=0.0, kd=1.0, derivative_filter=0.0), error_period=2 * math.pi)
    pid.update(3.1, 0.01)
    # from 3.1 to -3.1 rad is a change of +0.0832 rad, not -6.2
    assert pid.update(-3.1, 0.01) == pytest.approx((2 * math.pi - 6.2) / 0.01)


def test_reset_forgets_everything() -> None:
    pid = Pid(PidGains(kp=1.0, ki=1.0, kd=1.0))
    for e in (1.0, 2.0, 3.0):
        pid.update(e, 0.1)
    pid.reset()
    fresh = Pid(PidGains(kp=1.0, ki=1.0, kd=1.0))
    assert pid.update(0.7, 0.1) == fresh.update(0.7, 0.1)


@pytest.mark.parametrize('bad', [
    dict(kp=-1.0), dict(kp=math.nan), dict(kp=1.0, ki=math.inf), dict(kp=1.0, kd=-0.1),
    dict(kp=1.0, derivative_filter=-0.01)])
def test_bad_gains_are_rejected(bad: dict) -> None:
    with pytest.raises(ValueError, match='must be finite and >= 0'):
        PidGains(**bad)


def test_bad_update_arguments_are_rejected() -> None:
    pid = Pid(PidGains(kp=1.0))
    with pytest.raises(ValueError, match='error must be finite'):
        pid.update(math.nan, 0.01)
    with pytest.raises(ValueError, match='dt must be finite and > 0'):
        pid.update(1.0, 0.0)
    with pytest.raises(ValueError, match='low 1 > high -1'):
        Pid(PidGains(kp=1.0), output_limits=(1, -1))


def test_integral_limit_bounds_the_integral_term() -> None:
    pid = Pid(PidGains(kp=0.0, ki=10.0), integral_limit=0.25)
    outputs = [pid.update(1.0, 0.01) for _ in range(10)]
    assert outputs == pytest.approx([0.1, 0.2, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25])
    assert pid.update(-1.0, 0.01) == pytest.approx(0.15)
