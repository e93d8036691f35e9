"""What a user asks of a go-to-goal law, as numbers: the terms tuning weighs and sweeps report.

One run (``wmr_control.evaluation.run_goal``: one law from the start pose to one goal in the
batch simulator) is scored by ``terms(...)``:

- ``reach_time`` [s]: first instant within the goal tolerance (the thesis's table 4.6), and
  ``bound_ratio``: it over ``reach_time_lower_bound`` (what physics allows, >= 1);
- ``overshoot`` [m]: how far the robot runs past the goal along its heading at the reach
  instant (0 when it stops short of or on the goal);
- ``heading_overshoot`` [rad] and ``settling`` [s]: the heading's swing past its final value
  and its 2 % settling time (``evaluation.score``; the thesis's figs. 4.1-4.19);
- ``peak_acceleration`` [m/s^2]: the largest wheel acceleration (difference quotient of
  the rim speed over a physics step) from the end of the first control period to the end of
  the run, the stop at the goal included: a law that arrives at full speed leaves the
  follower a full-speed step to zero. The start from rest is left out: every law steps from
  0 to its first command through eq. 3.28's 1.25 ms lag (about 3300 m/s^2 for 6 m/s),
  whatever it does afterwards. ``arrival_speed`` [m/s] is the speed on entering the
  tolerance disc;
- ``energy`` [J]: electrical energy both motors draw (``wmr_sim.energy``);
- ``objective``: the weighted sum (``Weights``) of the dimensionless terms

      w_time T / T_lb + w_overshoot overshoot / tol + w_settling settling / T_lb
      + w_smoothness peak_acceleration / A_ref + w_energy energy / E_ref

  with A_ref the peak acceleration of a standing start at the wheel speed limit (the most a
  wheel can do, ``reference_acceleration``) and E_ref the energy of driving the straight-line
  distance at the wheel speed limit in steady state. A run that does not reach the goal
  scores ``FAIL_OBJECTIVE`` plus ten times the fraction of the distance left, so the search
  still sees which miss is closer.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from functools import lru_cache

import numpy as np

from wmr_sim.batch import SimResult, simulate
from wmr_sim.energy import wheel_energy
from wmr_sim.model_error import ModelError
from wmr_sim.params import PHYSICS_STEP, THESIS_ROBOT, RobotParams

__all__ = ['DEFAULT_WEIGHTS', 'FAIL_OBJECTIVE', 'TERM_NAMES', 'Weights',
           'reference_acceleration', 'reference_energy', 'terms']

FAIL_OBJECTIVE = 20.0  # objective of a run that never reaches the goal (plus the miss)


@dataclass(frozen=True)
class Weights:
    """Weights of the objective's terms (module docstring); all >= 0, not all zero."""

    time: float = 1.0
    overshoot: float = 1.0
    settling: float = 0.1
    smoothness: float = 0.25
    energy: float = 0.1

    def __post_init__(self) -> None:
        values = [getattr(self, item.name) for item in fields(self)]
        for item, value in zip(fields(self), values, strict=True):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0.0:
                raise ValueError(f'weight {item.name} must be a finite number >= 0, '
                                 f'got {value!r}')
        if not any(values):
            raise ValueError('at least one weight must be > 0')

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> Weights:
        names = {item.name for item in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ValueError(f'unknown weight(s) {", ".join(unknown)}; '
                             f'weights are {", ".join(sorted(names))}')
        return cls(**{key: float(value) for key, value in values.items()})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


DEFAULT_WEIGHTS = Weights()

TERM_NAMES = ('reached', 'reach_time', 'bound_ratio', 'overshoot', 'heading_overshoot',
              'settling', 'peak_acceleration', 'arrival_speed', 'energy', 'final_distance',
              'objective')


@lru_cache(maxsize=8)
def reference_acceleration(params: RobotParams = THESIS_ROBOT,
                           physics_step: float = PHYSICS_STEP) -> float:
    """A_ref [m/s^2]: the peak difference quotient of a standing start to the speed limit."""
    run = simulate(lambda t, pose, measured: (params.max_wheel_speed,) * 2, 0.05,
                   params=params, physics_step=physics_step)
    return float(np.max(np.diff(run.v_left) / np.diff(run.t)))


def reference_energy(distance: float, params: RobotParams = THESIS_ROBOT) -> float:
    """E_ref [J]: both wheels at the speed limit in steady state over ``distance`` [m]."""
    speed = params.max_wheel_speed
    omega = speed / params.wheel_radius
    volts = omega / params.dc_gain
    if params.motor_model == 'first_order':  # wmr_sim.energy: i = (V - K_b omega) / R_a
        current = (volts - params.back_emf_constant * omega) / params.armature_resistance
    else:  # eq. 3.25 at rest of d(omega)/dt: K_ma i = c omega
        current = params.viscous_friction * omega / params.torque_constant
    return 2.0 * volts * current * distance / speed


def _overshoot(result: SimResult, goal: tuple[float, float], reach_index: int | None) -> float:
    k = reach_index if reach_index is not None else len(result.t) - 1
    heading = float(result.theta[k])
    ahead = (result.x - goal[0]) * math.cos(heading) + (result.y - goal[1]) * math.sin(heading)
    return max(0.0, float(np.max(ahead[k:])))


def terms(result: SimResult, goal: tuple[float, float], *, reached: bool, reach_time: float,
          heading_overshoot: float, settling: float, lower_bound: float, tolerance: float,
          start: tuple[float, float] = (0.0, 0.0), weights: Weights = DEFAULT_WEIGHTS,
          params: RobotParams = THESIS_ROBOT, model_error: ModelError | None = None,
          control_period: float = 0.01, true_final: tuple[float, float] | None = None
          ) -> dict[str, float | bool | None]:
    """Every term of one run and the weighted objective (module docstring).

    ``reached``, ``reach_time``, ``heading_overshoot`` and ``settling`` come from the run's
    score (``evaluation.score``) of ``result``, whose pose is the one the law is judged on
    (the true pose; on a perturbed robot, odometry: what the law steered by).
    ``final_distance`` is measured from ``true_final`` (x, y) [m] when given.
    """
    distance = np.hypot(result.x - goal[0], result.y - goal[1])
    inside = np.flatnonzero(distance < tolerance)
    reach_index = int(inside[0]) if inside.size else None
    step = float(result.t[1] - result.t[0]) if len(result.t) > 1 else control_period
    first = max(1, int(round(control_period / step)))
    wheels = np.stack([result.v_left, result.v_right])
    if len(result.t) > first + 1:
        peak = float(np.max(np.abs(np.diff(wheels[:, first:], axis=1)))) / step
    else:
        peak = 0.0
    arrival = (0.5 * float(result.v_left[reach_index] + result.v_right[reach_index])
               if reach_index is not None else math.nan)
    energy = float(sum(wheel_energy(result, params, model_error)))
    initial = math.dist(start, goal)
    end = (float(result.x[-1]), float(result.y[-1])) if true_final is None else true_final
    final = float(math.hypot(end[0] - goal[0], end[1] - goal[1]))
    overshoot = _overshoot(result, goal, reach_index)
    if reached and math.isfinite(reach_time):
        objective = (weights.time * reach_time / lower_bound
                     + weights.overshoot * overshoot / tolerance
                     + weights.settling * settling / lower_bound
                     + weights.smoothness * peak / reference_acceleration(params, step)
                     + weights.energy * energy / reference_energy(initial, params))
    else:
        left = float(distance[-1])
        objective = FAIL_OBJECTIVE + 10.0 * min(left / max(initial, tolerance), 10.0)
    return {
        'reached': bool(reached),
        'reach_time': float(reach_time) if math.isfinite(reach_time) else None,
        'bound_ratio': float(reach_time / lower_bound) if math.isfinite(reach_time) else None,
        'overshoot': overshoot,
        'heading_overshoot': float(heading_overshoot),
        'settling': float(settling),
        'peak_acceleration': peak,
        'arrival_speed': arrival if math.isfinite(arrival) else None,
        'energy': energy,
        'final_distance': final,
        'objective': float(objective),
    }
