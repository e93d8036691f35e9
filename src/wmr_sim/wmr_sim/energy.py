"""Electrical energy the two motors draw in a batch run (armature voltage times current).

The driver's armature voltage V_a is piecewise constant: it changes only when the held
command changes, at a physics sample (``wmr_sim.batch``), so over physics step k it is
``armature_voltage(cmd[k])``. The energy of the step is V_a times the charge that flows,
which follows exactly from the motor state at the two ends of the step:

- ``second_order`` (eq. 3.25): the mechanical equation J d(omega)/dt = K_ma i - c omega gives
  integral(i dt) = (J delta_omega + c delta_angle) / K_ma;
- ``first_order`` (eq. 3.28) has no current: it is a DC motor whose electrical pole is
  neglected, so wmr takes the armature equation of eq. 3.24 without the inductance,
  V_a = R_a i + K_b omega, i.e. i = (V_a - K_b omega) / R_a with the thesis's R_a and K_b
  (line 459), and integral(i dt) = (V_a dt - K_b delta_angle) / R_a (docs/thesis-notes.md,
  "Tuning": why, and what that means for the absolute numbers).

The energy drawn counts only steps that take power from the supply (no regenerative
braking credited). The angle and speed come from ``SimResult``; with a model error the
motor constants are the actual ones (``ModelError.plant``).
"""

from __future__ import annotations

import numpy as np

from wmr_sim.batch import SimResult
from wmr_sim.model_error import ModelError
from wmr_sim.params import THESIS_ROBOT, RobotParams

__all__ = ['armature_voltages', 'wheel_energy']


def armature_voltages(command: np.ndarray, params: RobotParams = THESIS_ROBOT) -> np.ndarray:
    """The driver's armature voltage [V] for each held rim speed command [m/s].

    ``wmr_sim.motor.armature_voltage`` on an array (the same limits, in the same order).
    """
    speed = np.clip(np.asarray(command, dtype=float), -params.max_wheel_speed,
                    params.max_wheel_speed)
    volts = speed / params.wheel_radius / params.dc_gain
    return np.clip(volts, -params.max_voltage, params.max_voltage)


def _charge(result: SimResult, wheel: int, volts: np.ndarray, plant: RobotParams,
            radius: float) -> np.ndarray:
    """Charge [C] through the armature over each physics step."""
    angle = result.angle_right if wheel else result.angle_left
    rim = result.v_right if wheel else result.v_left
    step = np.diff(result.t)
    turned = np.diff(angle)  # [rad]
    if plant.motor_model == 'first_order':
        return (volts * step - plant.back_emf_constant * turned) / plant.armature_resistance
    accelerated = np.diff(rim) / radius  # [rad/s]
    return (plant.rotor_inertia * accelerated
            + plant.viscous_friction * turned) / plant.torque_constant


def wheel_energy(result: SimResult, params: RobotParams = THESIS_ROBOT,
                 model_error: ModelError | None = None) -> tuple[float, float]:
    """Electrical energy [J] drawn by the (left, right) motor over the run."""
    energies = []
    for wheel in (0, 1):
        command = (result.cmd_right if wheel else result.cmd_left)[:-1]
        # the driver inverts the nominal model (params), whatever the actual motor is
        volts = armature_voltages(command, params)
        plant = params if model_error is None else model_error.plant(params, wheel)
        radius = params.wheel_radius if model_error is None \
            else model_error.wheel_radii(params)[wheel]
        power = volts * _charge(result, wheel, volts, plant, radius)  # [J] per step
        energies.append(float(np.sum(np.maximum(power, 0.0))))
    return energies[0], energies[1]
