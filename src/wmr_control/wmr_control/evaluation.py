"""Run a law in the batch simulator and score the run (the thesis's chapter 4 experiment).

``run_goal(law, goal)`` drives the robot from a start pose to ``goal`` with the same
``WaypointFollower`` the controller node uses, inside ``wmr_sim.batch.simulate``, and
keeps simulating for ``settle`` seconds after the goal is reached so that "comes to
rest inside the tolerance disc" can be checked.

Metrics (``RunMetrics``):

- ``reach_time`` [s]: first physics sample whose distance to the goal is below the
  tolerance (the thesis's "time taken for each target point");
- ``reached``: reached, and at rest (both wheels below 1 mm/s) inside the tolerance
  disc at the end of the run;
- ``path_length`` [m]: length of the driven x-y path over the whole run;
- ``overshoot`` [rad]: largest swing of the heading past its final value, in the
  direction of the initial turn (figs. 4.1, 4.5: "angle of orientation");
- ``heading_settling_time`` [s]: last time the heading is outside a 2 % band (of the
  total heading change) around its final value;
- ``iae`` [m s]: integral of the distance error over time up to the reach time;
- ``wheel_speed_tv`` [m/s]: total variation of the commanded wheel speeds, sum over
  control steps of |change| of both wheels (how busy the command is).

``run_thesis_targets(laws)`` is the thesis's table 4.6 experiment: every law to each of
its three targets. ``reach_time_lower_bound`` is what physics allows (docstring there).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from wmr_control.gains import THESIS_TARGETS
from wmr_control.laws import LAW_NAMES
from wmr_control.membership import MembershipFunctions
from wmr_control.pid import PidGains
from wmr_control.waypoints import FollowerConfig, WaypointFollower, heading_error
from wmr_sim.batch import SimResult, simulate
from wmr_sim.model_error import ModelError
from wmr_sim.params import THESIS_ROBOT, RobotParams

__all__ = ['RunMetrics', 'Run', 'run_goal', 'run_plan', 'run_thesis_targets', 'score',
           'reach_time_lower_bound']

AT_REST_SPEED = 1e-3  # [m/s] both wheels slower than this count as at rest
_DEFAULT_FOLLOWER = FollowerConfig()  # frozen: one shared default


@dataclass(frozen=True)
class RunMetrics:
    """Scores of one run (see the module docstring for definitions and units)."""

    reached: bool
    reach_time: float  # [s], nan if never reached
    path_length: float  # [m]
    overshoot: float  # [rad]
    heading_settling_time: float  # [s]
    iae: float  # [m s]
    wheel_speed_tv: float  # [m/s]
    final_distance: float  # [m] distance to the goal at the end of the run

    def to_dict(self) -> dict:
        return {key: (None if isinstance(value, float) and math.isnan(value) else value)
                for key, value in asdict(self).items()}


@dataclass(frozen=True)
class Run:
    """One simulated run: what was asked, the time series and the scores."""

    law: str
    goal: tuple[float, float]
    result: SimResult
    metrics: RunMetrics


def score(result: SimResult, goal: Sequence[float], tolerance: float,
          control_period: float = 0.01) -> RunMetrics:
    """Score a simulated run against a goal (x [m], y [m]) and a tolerance [m]."""
    distance = np.hypot(result.x - goal[0], result.y - goal[1])
    inside = np.flatnonzero(distance < tolerance)
    reach_index = int(inside[0]) if inside.size else None
    reach_time = float(result.t[reach_index]) if reach_index is not None else math.nan
    at_rest = max(abs(float(result.v_left[-1])), abs(float(result.v_right[-1]))) < AT_REST_SPEED
    reached = reach_index is not None and bool(distance[-1] < tolerance) and at_rest
    path_length = float(np.sum(np.hypot(np.diff(result.x), np.diff(result.y))))

    theta = result.theta
    change = theta[-1] - theta[0]
    direction = 1.0 if change >= 0.0 else -1.0
    overshoot = max(0.0, float(np.max(direction * (theta - theta[-1]))))
    band = 0.02 * abs(change)
    outside = np.flatnonzero(np.abs(theta - theta[-1]) > band)
    settling = float(result.t[outside[-1]]) if outside.size else 0.0

    stop = reach_index if reach_index is not None else len(result.t) - 1
    step = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
    iae = float(np.sum(distance[:stop]) * step)
    every = max(1, int(round(control_period / step))) if step else 1
    commands = np.stack([result.cmd_left[::every], result.cmd_right[::every]])
    tv = float(np.sum(np.abs(np.diff(commands, axis=1))))
    return RunMetrics(reached, reach_time, path_length, overshoot, settling, iae, tv,
                      float(distance[-1]))


def run_plan(law: str, waypoints: Sequence[Sequence[float]], *,
             params: RobotParams = THESIS_ROBOT,
             follower_config: FollowerConfig = _DEFAULT_FOLLOWER,
             gains: PidGains | None = None,
             initial_pose: Sequence[float] = (0.0, 0.0, 0.0),
             duration: float = 60.0, settle: float = 1.0,
             control_period: float = 0.01, command_latency: float = 0.0,
             membership: MembershipFunctions | None = None,
             model_error: ModelError | None = None) -> Run:
    """Follow ``waypoints`` with ``law`` from ``initial_pose``; stop ``settle`` s after arrival.

    ``membership`` replaces the evenly spaced fuzzy terms; ``model_error`` runs a robot that
    differs from ``params`` (the follower then steers by odometry; the run is scored on the
    true pose).
    """
    follower = WaypointFollower(law, follower_config, gains=gains, membership=membership)
    follower.set_plan(waypoints, initial_pose)
    arrival: list[float] = []

    def controller(t: float, pose, wheel_speeds) -> tuple[float, float]:
        command = follower.step(pose, control_period).command
        return command.left, command.right

    def stop(t: float, pose) -> bool:
        if follower.goal_reached and not arrival:
            arrival.append(t)
        return bool(arrival) and t >= arrival[0] + settle

    result = simulate(controller, duration, params=params,
                      initial_pose=tuple(float(v) for v in initial_pose),
                      control_period=control_period, stop=stop,
                      command_latency=command_latency, model_error=model_error)
    goal = tuple(float(v) for v in waypoints[-1])
    metrics = score(result, goal, follower_config.goal_tolerance, control_period)
    return Run(law, goal, result, metrics)


def run_goal(law: str, goal: Sequence[float], **options) -> Run:
    """Go to one goal (the thesis's experiment); options as ``run_plan``."""
    return run_plan(law, [goal], **options)


def run_thesis_targets(laws: Sequence[str] = LAW_NAMES) -> dict[tuple[str, str], Run]:
    """Every law of ``laws`` to each thesis target (table 4.6), by (law, target name).

    Each target is driven from the origin with the thesis's gains for it (tables 4.1,
    4.3-4.5) and its distance universe (14, 32, 63 m), the default goal tolerance.
    """
    runs = {}
    for target in THESIS_TARGETS:
        config = FollowerConfig(distance_universe=target.distance_universe)
        for law in laws:
            runs[law, target.name] = run_goal(law, target.goal, follower_config=config)
    return runs


def reach_time_lower_bound(goal: Sequence[float], *, params: RobotParams = THESIS_ROBOT,
                           initial_pose: Sequence[float] = (0.0, 0.0, 0.0),
                           tolerance: float = FollowerConfig().goal_tolerance) -> float:
    """A lower bound [s] on the time any law needs to bring the robot within ``tolerance``.

    With wheel rim speeds |V_L|, |V_R| <= V_max (fig. 3.14), the robot's speed and turn
    rate obey |V| + |omega| L / 2 = max(|V_L|, |V_R|) <= V_max (eq. 3.3, 3.5). Reaching
    the disc needs a path of length >= d - tol (d: initial distance) and a turn of at
    least phi = |bearing - heading| - asin(tol / d) (the direction of travel must at some
    instant point into the disc; reversing turns min(phi, pi - phi) instead). Integrating,
    V_max (T - tau (1 - exp(-T / tau))) >= (d - tol) + (L / 2) min(phi, pi - phi), where
    tau is the motor time constant (a first-order wheel starting at rest is at most
    V_max (1 - exp(-t / tau)) fast). With T_0 the right-hand side over V_max:

        T >= T_0 + tau (1 - exp(-T_0 / tau)),   T_0 = ((d - tol) + (L/2) min(phi, pi - phi)) / V_max

    The bound ignores everything a real law must also do (brake, hold a heading).
    """
    pose = tuple(float(v) for v in initial_pose)
    distance = math.dist(pose[:2], goal)
    if distance <= tolerance:
        return 0.0
    turn = abs(heading_error(pose, goal))
    turn = max(0.0, min(turn, math.pi - turn) - math.asin(tolerance / distance))
    travel_time = ((distance - tolerance) + 0.5 * params.wheel_separation * turn) \
        / params.max_wheel_speed
    if params.motor_model != 'first_order':
        return travel_time  # no closed-form lag for eq. 3.25; the bound stays valid without it
    tau = params.motor_time_constant
    return travel_time + tau * (1.0 - math.exp(-travel_time / tau))
