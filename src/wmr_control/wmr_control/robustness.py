"""Monte-Carlo robustness sweep: every law on robots that differ from the model it was tuned on.

Sample ``k`` of a sweep with seed ``s`` draws one perturbation from ``SeedSequence([s, k])``
(``draw``), the same for every law (common random numbers: the laws meet the same robots),
and drives each law to each target on it (``wmr_sim.model_error`` says what each factor
does):

- motor constants +-20 %: K_m and tau of eq. 3.28, each wheel on its own;
- wheel radius +-3 %, left and right independently; wheel separation +-5 %;
- odometry (encoder) noise: 0 to ``ODOMETRY_NOISE`` m^0.5 (an 8 m run then has up to
  about 0.03 m of random error per wheel, on top of the radius and separation errors,
  which odometry does not know about either);
- command latency of one to three control periods (10-30 ms), uniform;
- a payload adding 0 to 100 % of the wheel's inertia.

Uniform draws. The controller steers by odometry; a run succeeds ("reached") when the
robot believes it is inside the goal tolerance and at rest before the time limit
(``tuning.run_duration``). ``final_distance`` is the true distance left to the goal: with
radius and separation errors that odometry cannot see, it is mostly odometry's error, not the
law's. ``summary`` gives per law the success rate, reach time p50/p95 (of the successful
runs), the true final distance p50/p95 and the mean objective.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from wmr_control.objective import DEFAULT_WEIGHTS, Weights
from wmr_control.tuning import EvalTask, LawSetting, Mapper, Target, evaluate, serial_map
from wmr_sim.model_error import ModelError

__all__ = ['CONTROL_PERIOD', 'ODOMETRY_NOISE', 'draw', 'sweep', 'summary']

CONTROL_PERIOD = 0.01  # [s]
MOTOR_SPREAD = 0.2
RADIUS_SPREAD = 0.03
SEPARATION_SPREAD = 0.05
ODOMETRY_NOISE = 0.01  # [m^0.5] top of the encoder noise range
LATENCY_PERIODS = (1, 2, 3)
PAYLOAD = 1.0  # top of the payload's inertia, as a fraction of the wheel's


def draw(seed: int, sample: int) -> tuple[ModelError, int]:
    """Sample ``sample``'s perturbation and command latency [control periods]."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, sample]))

    def pair(spread: float) -> tuple[float, float]:
        return tuple(float(v) for v in rng.uniform(1.0 - spread, 1.0 + spread, 2))
    error = ModelError(
        motor_gain=pair(MOTOR_SPREAD),
        motor_time_constant=pair(MOTOR_SPREAD),
        wheel_radius=pair(RADIUS_SPREAD),
        wheel_separation=float(rng.uniform(1.0 - SEPARATION_SPREAD, 1.0 + SEPARATION_SPREAD)),
        payload_inertia=float(rng.uniform(0.0, PAYLOAD)),
        odometry_noise=float(rng.uniform(0.0, ODOMETRY_NOISE)),
        noise_seed=int(rng.integers(0, 2 ** 31 - 1)))
    latency = int(rng.choice(LATENCY_PERIODS))
    return error, latency


def sweep(settings: Mapping[str, LawSetting], *, samples: int, seed: int,
          targets: Sequence[Target], weights: Weights = DEFAULT_WEIGHTS,
          mapper: Mapper = serial_map, motor_model: str = 'first_order',
          progress: Callable[[int], None] | None = None) -> list[dict]:
    """Every (law, sample, target) run, in that order, each with its perturbation."""
    if samples < 1:
        raise ValueError(f'samples must be >= 1, got {samples}')
    draws = [draw(seed, k) for k in range(samples)]
    tasks, index = [], []
    for law, setting in settings.items():
        for k, (error, latency) in enumerate(draws):
            for target in targets:
                tasks.append(EvalTask(law, setting, target.goal, weights, error,
                                      round(latency * CONTROL_PERIOD, 6), motor_model))
                index.append((law, k, target))
    results = mapper(evaluate, tasks)
    if progress is not None:
        progress(len(tasks))
    runs = []
    for (law, k, target), result in zip(index, results, strict=True):
        error, latency = draws[k]
        runs.append({'law': law, 'sample': k, 'target': target.name,
                     'goal': list(target.goal), **result,
                     'perturbation': {**error.to_dict(), 'command_latency_periods': latency}})
    return runs


def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


def summary(runs: Sequence[dict]) -> dict[str, dict]:
    """Per law: runs, success rate, reach time and true final distance p50/p95."""
    out: dict[str, dict] = {}
    for law in dict.fromkeys(run['law'] for run in runs):
        mine = [run for run in runs if run['law'] == law]
        times = [run['reach_time'] for run in mine if run['reached']]
        final = [run['final_distance'] for run in mine]
        out[law] = {
            'runs': len(mine),
            'success_rate': sum(bool(run['reached']) for run in mine) / len(mine),
            'reach_time_p50': _percentile(times, 50),
            'reach_time_p95': _percentile(times, 95),
            'final_distance_p50': _percentile(final, 50),
            'final_distance_p95': _percentile(final, 95),
            'bound_ratio_p50': _percentile([run['bound_ratio'] for run in mine
                                            if run['reached']], 50),
            'peak_acceleration_p50': _percentile([run['peak_acceleration'] for run in mine], 50),
            'mean_objective': float(np.mean([run['objective'] for run in mine])),
        }
    return out
