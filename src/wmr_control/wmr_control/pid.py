"""Discrete PID with a filtered derivative and anti-windup (eq. 3.29, fig. 3.8).

    u = Kp e + Ki integral(e dt) + Kd s / (Tf s + 1) e          (eq. 3.29 plus a filter)

Discretised with step ``dt`` (an argument: the controller never reads a clock):

- integral, backward Euler: ``I_k = I_{k-1} + Ki dt e_k``;
- derivative, backward Euler on the first-order filter of time constant ``Tf``:
  ``D_k = (Tf D_{k-1} + Kd (e_k - e_{k-1})) / (Tf + dt)``; at the first update
  ``e_{k-1} = e_k`` (no derivative kick). ``Tf = 0`` gives the plain difference.

In z (the form the tests compare with python-control):
``C(z) = Kp + Ki dt z / (z - 1) + Kd (z - 1) / ((Tf + dt) z - Tf)``.

Anti-windup, three mechanisms (each optional):

- clamping: with ``output_limits``, the output is clipped and the integral is not
  advanced while the output sits on a limit and the error pushes it further;
- integral limit: ``integral_limit`` bounds the integral term itself to +-limit;
- conditional integration: ``update(..., hold_integral=True)`` freezes the integral
  for this step (a caller whose actuator saturated downstream says so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ['PidGains', 'Pid']


@dataclass(frozen=True)
class PidGains:
    """Gains of eq. 3.29 in the units of the error they act on.

    For a distance error [m] -> speed [m/s]: ``kp`` [1/s], ``ki`` [1/s^2], ``kd`` [-].
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative_filter: float = 0.05  # [s] time constant Tf of the derivative low-pass

    def __post_init__(self) -> None:
        for name in ('kp', 'ki', 'kd', 'derivative_filter'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'PID {name} must be finite and >= 0, got {value}')


class Pid:
    """One PID channel; ``update(error, dt)`` returns the control output."""

    def __init__(self, gains: PidGains, *,
                 output_limits: tuple[float | None, float | None] = (None, None),
                 integral_limit: float | None = None,
                 error_period: float | None = None) -> None:
        """
        Args:
            gains: Kp, Ki, Kd and the derivative filter time constant.
            output_limits: (low, high) clamp of the output; ``None`` disables a side.
            integral_limit: bound on the magnitude of the integral term (output units);
                ``None`` disables it.
            error_period: for an angle error, its period (2 pi): differences between
                successive errors are wrapped, so a wrap of the error from +pi to -pi
                does not look like a huge derivative.
        """
        low, high = output_limits
        if low is not None and high is not None and low > high:
            raise ValueError(f'output_limits low {low} > high {high}')
        if integral_limit is not None and not integral_limit >= 0.0:
            raise ValueError(f'integral_limit must be >= 0, got {integral_limit}')
        self.gains = gains
        self.output_limits = output_limits
        self.integral_limit = integral_limit
        self.error_period = error_period
        self.reset()

    def reset(self) -> None:
        """Forget the integral, the derivative state and the previous error."""
        self.integral = 0.0    # Ki * integral of e dt, in output units
        self.derivative = 0.0  # filtered Kd * de/dt, in output units
        self._previous_error: float | None = None

    def rebase(self) -> None:
        """The setpoint changed: the next error step is not differentiated (no kick)."""
        self._previous_error = None

    def _difference(self, error: float, previous: float) -> float:
        delta = error - previous
        if self.error_period is not None:
            half = 0.5 * self.error_period
            delta = (delta + half) % self.error_period - half
        return delta

    def update(self, error: float, dt: float, *, hold_integral: bool = False) -> float:
        """Advance one step of ``dt`` [s] with the current ``error``; return the output."""
        if not math.isfinite(error):
            raise ValueError(f'PID error must be finite, got {error}')
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'PID step dt must be finite and > 0, got {dt}')
        gains = self.gains
        previous = error if self._previous_error is None else self._previous_error
        self._previous_error = error
        tf = gains.derivative_filter
        self.derivative = (tf * self.derivative
                           + gains.kd * self._difference(error, previous)) / (tf + dt)
        proportional = gains.kp * error
        integral = self.integral if hold_integral else self.integral + gains.ki * dt * error
        if self.integral_limit is not None:
            integral = min(max(integral, -self.integral_limit), self.integral_limit)
        output = proportional + integral + self.derivative
        low, high = self.output_limits
        if high is not None and output > high:
            if error > 0.0:  # clamping: integrating would push further past the limit
                integral = self.integral
            output = high
        elif low is not None and output < low:
            if error < 0.0:
                integral = self.integral
            output = low
        self.integral = integral
        return output


if __name__ == '__main__':
    # a PI speed loop around the motor of eq. 3.28, discretised with a zero-order hold
    motor_gain, motor_time_constant, dt = 0.05, 0.00125, 0.0005
    pi = Pid(PidGains(kp=20.0, ki=8000.0))
    pole = math.exp(-dt / motor_time_constant)
    speed = 0.0
    for step in range(41):
        if step % 8 == 0:
            print(f't = {step * dt * 1e3:5.1f} ms  speed = {speed:.4f} (setpoint 1)')
        voltage = pi.update(1.0 - speed, dt)
        speed = pole * speed + (1.0 - pole) * motor_gain * voltage
