"""DC motor of one wheel (thesis eq. 3.25-3.28) and its speed driver, discretised exactly.

The motor is a linear system driven by the armature voltage V_a [V]:

* ``first_order`` (eq. 3.27/3.28): ``tau * d(omega)/dt + omega = K_m * V_a`` with
  K_m = 0.05 rad/s per V and tau = 0.00125 s;
* ``second_order`` (eq. 3.25): armature current i_a and speed omega,
  ``L_a di/dt = V_a - R_a i - K_b omega``, ``J d(omega)/dt = K_ma i - c omega``.

The wheel angle [rad] is appended to the state as the integral of omega, so one exact
zero-order-hold step (matrix exponential of the augmented system) gives speed and angle at
the end of a physics step of any length: the result does not depend on the step size for a
piecewise-constant voltage.

The driver (a choice, see docs/thesis-notes.md) turns a wheel rim speed setpoint [m/s] into an
armature voltage: the setpoint is limited to +-max_wheel_speed (speed saturation, fig. 3.14),
divided by the wheel radius and by the motor's DC gain (so the steady-state speed equals the
setpoint), and the voltage limited to +-max_voltage (voltage saturation).
"""

from __future__ import annotations

import math

import numpy as np

from wmr_sim.params import THESIS_ROBOT, RobotParams

__all__ = [
    'DcMotor',
    'DcMotorPair',
    'armature_voltage',
    'expm',
    'state_space',
    'zero_order_hold',
]


def armature_voltage(setpoint: float, params: RobotParams = THESIS_ROBOT) -> float:
    """Driver: armature voltage [V] for a wheel rim speed setpoint [m/s], both limits applied."""
    speed = min(max(setpoint, -params.max_wheel_speed), params.max_wheel_speed)  # [m/s]
    voltage = speed / params.wheel_radius / params.dc_gain  # [V], inverts the DC gain
    return min(max(voltage, -params.max_voltage), params.max_voltage)


def state_space(params: RobotParams = THESIS_ROBOT) -> tuple[np.ndarray, np.ndarray]:
    """Continuous model ``dx/dt = A x + B V_a``; the state ends with (omega [rad/s], angle [rad]).

    first_order: x = (omega, angle); second_order: x = (i_a [A], omega, angle).
    """
    if params.motor_model == 'first_order':
        tau, gain = params.motor_time_constant, params.motor_gain  # eq. 3.28
        a = np.array([[-1.0 / tau, 0.0],
                      [1.0, 0.0]])
        b = np.array([gain / tau, 0.0])
        return a, b
    resistance, inductance = params.armature_resistance, params.armature_inductance
    inertia, friction = params.rotor_inertia, params.viscous_friction
    k_torque, k_emf = params.torque_constant, params.back_emf_constant
    a = np.array([[-resistance / inductance, -k_emf / inductance, 0.0],  # eq. 3.24
                  [k_torque / inertia, -friction / inertia, 0.0],  # eq. 3.18, 3.21
                  [0.0, 1.0, 0.0]])
    b = np.array([1.0 / inductance, 0.0, 0.0])
    return a, b


def expm(matrix: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small matrices)."""
    norm = float(np.max(np.sum(np.abs(matrix), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    scaled = matrix / (2.0 ** squarings)
    result = np.eye(matrix.shape[0])
    term = np.eye(matrix.shape[0])
    for k in range(1, 20):  # ||scaled|| <= 1/4: 0.25^20/20! is far below machine precision
        term = term @ scaled / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def zero_order_hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation: x[k+1] = phi x[k] + gamma u[k] for u held constant over dt [s]."""
    n = a.shape[0]
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n] = a * dt
    augmented[:n, n] = b * dt
    exponential = expm(augmented)
    return exponential[:n, :n], exponential[:n, n]


class DcMotor:
    """One wheel's motor stepped exactly at a fixed physics step.

    The state is a numpy vector ending with (omega [rad/s], angle [rad]); ``advance`` returns
    the states after each of ``steps`` physics steps for a voltage held constant over them.
    """

    _CHUNK = 64  # number of precomputed step powers

    def __init__(self, params: RobotParams = THESIS_ROBOT, physics_step: float = 1e-3) -> None:
        if not (math.isfinite(physics_step) and physics_step > 0.0):
            raise ValueError('physics_step must be a positive number of seconds, '
                             f'got {physics_step!r}')
        self.params = params
        self.physics_step = physics_step  # [s]
        a, b = state_space(params)
        self.phi, self.gamma = zero_order_hold(a, b, physics_step)
        self.size = a.shape[0]
        # phi^j and sum_{i<j} phi^i gamma for j = 1..CHUNK: states after j steps in one product
        self._phi_powers = np.empty((self._CHUNK, self.size, self.size))
        self._input_gains = np.empty((self._CHUNK, self.size))
        power, gain = np.eye(self.size), np.zeros(self.size)
        for j in range(self._CHUNK):
            gain = self.phi @ gain + self.gamma
            power = self.phi @ power
            self._phi_powers[j], self._input_gains[j] = power, gain

    def initial_state(self, wheel_speed: float = 0.0, angle: float = 0.0) -> np.ndarray:
        """State at rest (or in steady state at ``wheel_speed`` [m/s]) with wheel angle [rad]."""
        state = np.zeros(self.size)
        omega = wheel_speed / self.params.wheel_radius
        state[-2], state[-1] = omega, angle
        if self.size == 3:  # steady-state armature current: J d(omega)/dt = 0 = K i - c omega
            state[0] = self.params.viscous_friction * omega / self.params.torque_constant
        return state

    def voltage(self, setpoint: float) -> float:
        """The driver's armature voltage [V] for a rim speed setpoint [m/s]."""
        return armature_voltage(setpoint, self.params)

    def advance(self, state: np.ndarray, voltage: float, steps: int) -> np.ndarray:
        """States after 1..steps physics steps at constant ``voltage`` [V]: shape (steps, size)."""
        out = np.empty((steps, self.size))
        done = 0
        while done < steps:
            count = min(self._CHUNK, steps - done)
            out[done:done + count] = (self._phi_powers[:count] @ state
                                      + self._input_gains[:count] * voltage)
            state = out[done + count - 1]
            done += count
        return out

    def advance_states(self, states: np.ndarray, voltages: np.ndarray, steps: int) -> np.ndarray:
        """``advance`` for several motors at once: states (size, m), voltages (m,) [V].

        Returns shape (steps, size, m): column j is ``advance(states[:, j], voltages[j], steps)``.
        """
        out = np.empty((steps, self.size, states.shape[1]))
        done = 0
        while done < steps:
            count = min(self._CHUNK, steps - done)
            out[done:done + count] = (self._phi_powers[:count] @ states
                                      + self._input_gains[:count, :, None] * voltages)
            states = out[done + count - 1]
            done += count
        return out

    def step(self, state: np.ndarray, voltage: float) -> np.ndarray:
        """The state after one physics step at constant ``voltage`` [V]."""
        return self.phi @ state + self.gamma * voltage

    @staticmethod
    def angular_speed(state: np.ndarray) -> float:
        """Wheel angular speed omega [rad/s] of a state."""
        return float(state[-2])

    @staticmethod
    def angle(state: np.ndarray) -> float:
        """Wheel angle [rad] of a state."""
        return float(state[-1])

    def rim_speed(self, state: np.ndarray) -> float:
        """Wheel rim speed [m/s] = wheel radius * omega."""
        return self.params.wheel_radius * float(state[-2])


class DcMotorPair:
    """Two different motors (left, right) behind ``DcMotor.advance_states``'s interface.

    The batch simulator's nominal robot drives both wheels with one ``DcMotor``; a robot whose
    wheels differ (``wmr_sim.model_error``) steps each column with its own motor.
    """

    def __init__(self, left: RobotParams, right: RobotParams,
                 physics_step: float = 1e-3) -> None:
        if left.motor_model != right.motor_model:
            raise ValueError('both wheels need the same motor model, got '
                             f'{left.motor_model!r} and {right.motor_model!r}')
        self.motors = (DcMotor(left, physics_step), DcMotor(right, physics_step))
        self.size = self.motors[0].size
        self.physics_step = physics_step

    def initial_state(self) -> np.ndarray:
        return self.motors[0].initial_state()

    def advance_states(self, states: np.ndarray, voltages: np.ndarray, steps: int) -> np.ndarray:
        """States after 1..steps physics steps, shape (steps, size, 2); voltages (2,) [V]."""
        out = np.empty((steps, self.size, 2))
        for wheel, motor in enumerate(self.motors):
            out[:, :, wheel] = motor.advance(states[:, wheel], float(voltages[wheel]), steps)
        return out


if __name__ == '__main__':
    motor = DcMotor(THESIS_ROBOT, physics_step=1e-3)
    volts = motor.voltage(3.0)
    states = motor.advance(motor.initial_state(), volts, 10)
    for j, state in enumerate(states, start=1):
        print(f't = {j} ms: rim speed {motor.rim_speed(state):.6f} m/s, angle {state[-1]:.6f} rad')
