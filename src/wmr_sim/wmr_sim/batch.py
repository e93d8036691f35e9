"""Batch simulator: motors + kinematics stepped in-process at a fixed physics step.

Deterministic and fast (no ROS): the same motor (``wmr_sim.motor``) and kinematics
(``wmr_sim.kinematics``) functions the ``motor`` and ``robot`` nodes use. A controller callable
is sampled every ``control_period`` and its command held (zero-order hold) until the next
sample, through the same driver, saturation and motor model as in the nodes.

    result = simulate(controller, 10.0)
    result.x[-1], result.y[-1], result.theta[-1]

The node graph applies a command computed at tick t_k from the start of the next tick (see
docs/architecture.md, "Timing"); ``command_latency=CLOCK_PERIOD`` reproduces that here.

``model_error=ModelError(...)`` (``wmr_sim.model_error``) runs a robot that differs from the
model: the motors, wheel radii and separation are the actual ones, while the driver and the
odometry use the nominal ``params``; the controller then sees the odometry pose (with encoder
noise) and ``SimResult`` holds both the true pose and the odometry.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from wmr_sim.kinematics import Pose, integrate_arcs
from wmr_sim.model_error import ModelError
from wmr_sim.motor import DcMotor, DcMotorPair
from wmr_sim.params import PHYSICS_STEP, THESIS_ROBOT, RobotParams

__all__ = ['Controller', 'SimResult', 'StopCondition', 'simulate', 'steps_in']

# controller(t [s], pose (x [m], y [m], theta [rad]), measured (v_left, v_right) [m/s])
#   -> commanded (v_left, v_right) [m/s]
Controller = Callable[[float, Pose, tuple[float, float]], tuple[float, float]]
StopCondition = Callable[[float, Pose], bool]


@dataclass(frozen=True)
class SimResult:
    """Time series of a run, one sample per physics step including t = 0."""

    t: np.ndarray  # [s]
    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    theta: np.ndarray  # [rad], continuous (not wrapped)
    v_left: np.ndarray  # [m/s] actual wheel rim speeds
    v_right: np.ndarray  # [m/s]
    cmd_left: np.ndarray  # [m/s] command held at each sample
    cmd_right: np.ndarray  # [m/s]
    angle_left: np.ndarray  # [rad] wheel angles (what the motor nodes publish as position)
    angle_right: np.ndarray  # [rad]
    # with a model error: the pose odometry estimated (what the controller saw), else None
    odom_x: np.ndarray | None = None  # [m]
    odom_y: np.ndarray | None = None  # [m]
    odom_theta: np.ndarray | None = None  # [rad]

    @property
    def final_pose(self) -> Pose:
        return float(self.x[-1]), float(self.y[-1]), float(self.theta[-1])

    def __len__(self) -> int:
        return len(self.t)


def steps_in(duration: float, step: float, what: str = 'duration') -> int:
    """Number of whole ``step``s in ``duration`` [s]; ValueError unless it is a multiple."""
    count = round(duration / step)
    if count < 1 or abs(count * step - duration) > 1e-9 * max(1.0, abs(duration)):
        raise ValueError(f'{what} ({duration!r} s) must be a positive multiple of the '
                         f'physics step ({step!r} s)')
    return count


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be a positive finite number of seconds, got {value!r}')


def _command(value: object, t: float) -> tuple[float, float]:
    """The controller's (left, right) command [m/s], checked."""
    try:
        left, right = value  # type: ignore[misc]
        left, right = float(left), float(right)
    except (TypeError, ValueError) as error:
        raise ValueError(f'controller must return (left, right) wheel speeds in m/s; at '
                         f't={t:.6f} s it returned {value!r}') from error
    if not (math.isfinite(left) and math.isfinite(right)):
        raise ValueError(f'controller returned a non-finite command ({left!r}, {right!r}) '
                         f'at t={t:.6f} s')
    return left, right


def _held_at(pending: deque[tuple[int, tuple[float, float]]], sample: int,
             held: tuple[float, float]) -> tuple[float, float]:
    """The command in force at ``sample``: the last one of ``pending`` due by then (popped)."""
    while pending and pending[0][0] <= sample:
        held = pending.popleft()[1]
    return held


def simulate(controller: Controller, duration: float, *,
             params: RobotParams = THESIS_ROBOT,
             initial_pose: Pose = (0.0, 0.0, 0.0),
             physics_step: float = PHYSICS_STEP,
             control_period: float = 0.01,
             stop: StopCondition | None = None,
             command_latency: float = 0.0,
             model_error: ModelError | None = None) -> SimResult:
    """Run ``controller`` on the simulated robot for ``duration`` [s] of simulated time.

    Args:
        controller: called at t = 0, control_period, 2 control_period, ... with the pose and the
            measured wheel rim speeds at t; returns the commanded (left, right) rim speeds
            [m/s], held until the next call.
        duration: simulated time [s], rounded up to a whole number of physics steps.
        params: robot geometry and motor model.
        initial_pose: (x [m], y [m], theta [rad]) at t = 0; the wheels start at rest.
        physics_step: integration step [s] of motors and kinematics.
        control_period: controller sampling period [s], a multiple of ``physics_step``.
        stop: ``stop(t, pose) -> bool`` evaluated at every control instant after the controller
            call; True ends the run there.
        command_latency: delay [s] (a multiple of ``physics_step``) between a controller call and
            its command reaching the motors; 0 by default, ``CLOCK_PERIOD`` in the node graph.
        model_error: the actual robot's deviation from ``params`` (module docstring); the
            controller and ``stop`` then get the odometry pose and the encoder's speeds.

    Raises:
        ValueError: bad arguments, or the controller returned something that is not two finite
            numbers.
    """
    _check_positive('duration', duration)
    _check_positive('physics_step', physics_step)
    _check_positive('control_period', control_period)
    if not (math.isfinite(command_latency) and command_latency >= 0.0):
        raise ValueError(f'command_latency must be >= 0 s, got {command_latency!r}')
    pose = tuple(float(value) for value in initial_pose)
    if len(pose) != 3 or not all(math.isfinite(value) for value in pose):
        raise ValueError('initial_pose must be three finite numbers (x, y, theta), '
                         f'got {initial_pose!r}')
    total = max(1, int(math.ceil(duration / physics_step - 1e-9)))
    period = steps_in(control_period, physics_step, 'control_period')
    latency = 0 if command_latency == 0.0 else steps_in(command_latency, physics_step,
                                                        'command_latency')

    motor = DcMotor(params, physics_step)  # the same model for both wheels
    radius, separation = params.wheel_radius, params.wheel_separation
    plant = motor
    odometry = None  # (x, y, theta) arrays of the odometry pose, with a model error
    if model_error is not None:
        plant = DcMotorPair(model_error.plant(params, 0), model_error.plant(params, 1),
                            physics_step)
        true_radii = np.array(model_error.wheel_radii(params))
        true_separation = model_error.separation(params)
        noise = np.random.default_rng(model_error.noise_seed)
        odometry = tuple(np.empty(total + 1) for _ in range(3))
        for series, value in zip(odometry, pose, strict=True):
            series[0] = value
    t = np.arange(total + 1) * physics_step
    x, y, theta = (np.empty(total + 1) for _ in range(3))
    states = np.empty((total + 1, motor.size, 2))  # [sample, motor state, (left, right)]
    commands = np.zeros((total + 1, 2))
    x[0], y[0], theta[0] = pose
    states[0, :, 0] = states[0, :, 1] = motor.initial_state()
    seen = (x, y, theta) if odometry is None else odometry  # the pose the controller gets

    held = (0.0, 0.0)  # command in force [m/s]
    volts = np.zeros(2)  # the driver's armature voltages for it [V]
    pending: deque[tuple[int, tuple[float, float]]] = deque()  # (sample it applies at, command)
    end = total
    for start in range(0, total, period):
        now = float(t[start])
        sample_pose = (float(seen[0][start]), float(seen[1][start]), float(seen[2][start]))
        measured = (radius * float(states[start, -2, 0]), radius * float(states[start, -2, 1]))
        pending.append((start + latency, _command(controller(now, sample_pose, measured), now)))
        if stop is not None and stop(now, sample_pose):
            commands[start] = _held_at(pending, start, held)
            end = start
            break
        stop_at = min(start + period, total)
        segment = start
        while segment < stop_at:
            command = _held_at(pending, segment, held)
            if command != held:
                held = command
                volts = np.array([motor.voltage(held[0]), motor.voltage(held[1])])
            until = stop_at if not pending else min(stop_at, max(pending[0][0], segment + 1))
            states[segment + 1:until + 1] = plant.advance_states(states[segment], volts,
                                                                 until - segment)
            angles = states[segment:until + 1, -1]  # wheel angles [rad], (steps + 1, 2)
            travel = radius * (angles[1:] - angles[:-1])  # [m] rolled per physics step
            if odometry is not None:
                _integrate_odometry(odometry, segment, until, travel, separation,
                                    model_error.odometry_noise, noise)
                travel = travel * (true_radii / radius)  # what the ground saw
            start_pose = (float(x[segment]), float(y[segment]), float(theta[segment]))
            (x[segment + 1:until + 1], y[segment + 1:until + 1],
             theta[segment + 1:until + 1]) = integrate_arcs(
                start_pose, travel[:, 0], travel[:, 1],
                separation if odometry is None else true_separation)
            commands[segment:until] = held
            segment = until
    else:
        commands[total] = _held_at(pending, total, held)

    keep = slice(0, end + 1)
    rim = (radius, radius) if odometry is None else tuple(true_radii)
    extra = {} if odometry is None else {
        'odom_x': odometry[0][keep].copy(), 'odom_y': odometry[1][keep].copy(),
        'odom_theta': odometry[2][keep].copy()}
    return SimResult(
        t=t[keep], x=x[keep], y=y[keep], theta=theta[keep],
        v_left=rim[0] * states[keep, -2, 0], v_right=rim[1] * states[keep, -2, 1],
        cmd_left=commands[keep, 0].copy(), cmd_right=commands[keep, 1].copy(),
        angle_left=states[keep, -1, 0].copy(), angle_right=states[keep, -1, 1].copy(),
        **extra)


def _integrate_odometry(odometry: tuple[np.ndarray, np.ndarray, np.ndarray], segment: int,
                        until: int, travel: np.ndarray, separation: float, noise_level: float,
                        noise: np.random.Generator) -> None:
    """Advance the odometry pose over samples segment..until from the encoders' travel [m].

    The encoders count the wheel angle; odometry turns it into travel with the nominal
    radius and integrates it with the nominal separation (as ``robot_node`` does). Noise:
    variance ``noise_level**2 * |travel|`` per wheel and step.
    """
    if noise_level > 0.0:
        travel = travel + noise_level * np.sqrt(np.abs(travel)) * noise.standard_normal(
            travel.shape)
    x, y, theta = odometry
    start_pose = (float(x[segment]), float(y[segment]), float(theta[segment]))
    (x[segment + 1:until + 1], y[segment + 1:until + 1],
     theta[segment + 1:until + 1]) = integrate_arcs(start_pose, travel[:, 0], travel[:, 1],
                                                    separation)


if __name__ == '__main__':
    def spiral(t: float, pose: Pose, wheel_speeds: tuple[float, float]) -> tuple[float, float]:
        return 1.0, 1.0 + 0.1 * t

    run = simulate(spiral, 5.0)
    print(f'{len(run)} samples; final pose x={run.x[-1]:.4f} m y={run.y[-1]:.4f} m '
          f'theta={run.theta[-1]:.4f} rad')
