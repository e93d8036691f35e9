"""Automatic tuning of the 15 laws (thesis section 5.2 (i)): CMA-ES on the objective's terms.

Every law is tuned the same way (``tune``): the same budget of ``trials`` candidate settings,
the same seeded training targets, the same objective (``wmr_control.objective``), the search
started from the thesis's own setting. What is tuned is what the thesis leaves open; the rule
tables (tables 3.1-3.6) stay as printed:

- PID terms (P, PI, PID and the hybrids' PID part): Kp, Ki, Kd, searched on a log10 scale
  (the thesis's gains span 0.009 to 30). One gain set serves every goal, where the thesis
  re-tuned per target (a user's robot does not know its next goal in advance);
- fuzzy terms (F3M/F5M/F7M and the hybrids' fuzzy part): the triangles' peaks as fractions of
  each universe (``wmr_control.membership``; the figures that would give them are missing).
  Distance and wheel-speed terms form triangular partitions whose end peaks sit at the
  universe ends; the interior peaks move, parameterised by log gaps between neighbours (the
  first gap is the unit, so ordering holds and evenly spaced is all zeros). The heading terms
  stay symmetric about zero (the tables are mirror images for left and right); the outer
  peaks move to +-s rad (s in [0.05, 2]; beyond the +-1 rad universe the end terms never
  reach full degree) and the interior ones by log gaps on each side.

Optimiser: CMA-ES from ``cma`` (pycma, N. Hansen's reference implementation): derivative-
free, invariant to the scaling of the parameters (gains over decades next to fractions of a
universe), fine with the objective's kinks (reach time jumps when a run misses), and an
ask/tell interface in fixed-size generations, so every candidate of a generation is
evaluated independently (on Dask, in any order and anywhere) and the search depends only on
the seed. Its options: ``popsize`` (the same for every law), ``seed``, box ``bounds``.

Held-out evaluation (``held_out``) reports, per law and held-out target, every term for the
thesis's setting (gains of the nearest thesis target, evenly spaced terms) and for the tuned
one. Training targets and held-out targets are drawn from separate seeded streams; the
held-out set always contains the thesis's three targets.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from wmr_control.evaluation import reach_time_lower_bound, run_goal, score
from wmr_control.gains import THESIS_GAINS, THESIS_TARGETS
from wmr_control.laws import LAWS, law_spec
from wmr_control.membership import MembershipFunctions, peaks_from_gaps
from wmr_control.objective import DEFAULT_WEIGHTS, Weights, terms
from wmr_control.pid import PidGains
from wmr_control.rules import HEADING_LIMIT
from wmr_control.waypoints import FollowerConfig
from wmr_sim.model_error import ModelError
from wmr_sim.params import THESIS_ROBOT

__all__ = [
    'Target', 'LawSetting', 'ParameterSpace', 'EvalTask', 'evaluate', 'training_targets',
    'held_out_targets', 'tune', 'held_out', 'Mapper', 'serial_map', 'pareto_front',
    'setting_from_dict', 'run_duration',
]

GOAL_TOLERANCE = FollowerConfig().goal_tolerance  # [m]
GAIN_RANGES = {'kp': (-2.0, 2.5), 'ki': (-4.0, 1.0), 'kd': (-4.0, 0.5)}  # log10 bounds
GAP_RANGE = (-3.0, 3.0)  # ln of a gap relative to the first one
HEADING_SCALE_RANGE = (math.log(0.05), math.log(2.0))  # ln of the outer heading peak [rad]
MIDDLE = THESIS_TARGETS[1].name  # the thesis gains the search starts from (30x10y)
THESIS_HEADING = HEADING_LIMIT  # [rad] the heading universe's half width (+-1 rad)

# Mapper: map(function, items) -> results in the order of items (serial, or a Dask cluster)
Mapper = Callable[[Callable, Sequence], list]


def serial_map(function: Callable, items: Sequence, **_: object) -> list:
    return [function(item) for item in items]


@dataclass(frozen=True)
class Target:
    """A goal driven to from the origin, heading 0."""

    name: str
    goal: tuple[float, float]  # [m]

    def to_dict(self) -> dict:
        return {'name': self.name, 'goal': list(self.goal)}


def _random_targets(seed: int, count: int, prefix: str, distance: tuple[float, float],
                    bearing: float) -> list[Target]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        d = float(rng.uniform(*distance))
        b = float(rng.uniform(-bearing, bearing))
        goal = (round(d * math.cos(b), 2), round(d * math.sin(b), 2))
        out.append(Target(f'{prefix}{k}', goal))
    return out


# the thesis's goals lie within 0.79 rad of the start heading at 14-63 m; so do these
TARGET_DISTANCES = (5.0, 65.0)  # [m]
TARGET_BEARING = 1.0  # [rad] the go-to-goal law acts alone inside this (waypoints module)


def training_targets(seed: int, count: int = 4) -> list[Target]:
    """``count`` seeded goals (never the thesis's three) to tune on."""
    return _random_targets(np.random.SeedSequence([seed, 1]).generate_state(1)[0], count,
                           'train', TARGET_DISTANCES, TARGET_BEARING)


def held_out_targets(seed: int, count: int = 3) -> list[Target]:
    """The thesis's three targets and ``count`` more seeded goals, apart from training's."""
    extra = _random_targets(np.random.SeedSequence([seed, 2]).generate_state(1)[0], count,
                            'test', TARGET_DISTANCES, TARGET_BEARING)
    return [Target(t.name, t.goal) for t in THESIS_TARGETS] + extra


@dataclass(frozen=True)
class LawSetting:
    """A law's free parameters: PID gains and fuzzy terms; None = the thesis's."""

    gains: PidGains | None = None  # None: the thesis's gains of the nearest target
    membership: MembershipFunctions | None = None  # None: evenly spaced

    def to_dict(self) -> dict:
        gains = None if self.gains is None else {
            'kp': float(self.gains.kp), 'ki': float(self.gains.ki), 'kd': float(self.gains.kd)}
        membership = None if self.membership is None else self.membership.to_dict()
        return {'gains': gains, 'membership': membership}


def setting_from_dict(data: dict | None) -> LawSetting:
    """``LawSetting.to_dict``'s inverse (ValueError on a malformed entry)."""
    if data is None:
        return LawSetting()
    if not isinstance(data, dict):
        raise ValueError(f'a law setting is an object with gains and membership, got {data!r}')
    gains = data.get('gains')
    membership = data.get('membership')
    try:
        gains = None if gains is None else PidGains(float(gains['kp']), float(gains['ki']),
                                                   float(gains['kd']))
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f'gains need kp, ki and kd >= 0, got {gains!r}') from error
    return LawSetting(gains, None if membership is None
                      else MembershipFunctions.from_dict(membership))


class ParameterSpace:
    """A law's search space: a vector x <-> ``LawSetting`` (module docstring)."""

    def __init__(self, law: str) -> None:
        self.spec = law_spec(law)
        self.law = law
        names: list[str] = []
        low: list[float] = []
        high: list[float] = []
        x0: list[float] = []
        terms_ = self.spec.pid_terms
        if terms_:
            thesis = THESIS_GAINS[law][MIDDLE]
            for gain in ('kp', 'ki', 'kd')[:len(terms_)]:
                names.append(f'log10_{gain}')
                low.append(GAIN_RANGES[gain][0])
                high.append(GAIN_RANGES[gain][1])
                x0.append(math.log10(getattr(thesis, gain)))
        base = self.spec.rule_base
        if base is not None:
            for variable, count in (('distance', len(base.distance_terms)),
                                    ('speed', len(base.speed_terms))):
                for k in range(1, count - 1):  # gaps 1..n-2 relative to gap 0
                    names.append(f'{variable}_gap{k}')
                    low.append(GAP_RANGE[0])
                    high.append(GAP_RANGE[1])
                    x0.append(0.0)
            names.append('heading_outer')
            low.append(HEADING_SCALE_RANGE[0])
            high.append(HEADING_SCALE_RANGE[1])
            x0.append(0.0)  # ln 1 rad: the thesis's +-1
            for k in range(1, (len(base.heading_terms) - 1) // 2):
                names.append(f'heading_gap{k}')
                low.append(GAP_RANGE[0])
                high.append(GAP_RANGE[1])
                x0.append(0.0)
        self.names = tuple(names)
        self.low = np.array(low)
        self.high = np.array(high)
        self.x0 = np.clip(np.array(x0), self.low, self.high)

    @property
    def dimension(self) -> int:
        return len(self.names)

    def decode(self, x: Sequence[float]) -> LawSetting:
        values = dict(zip(self.names, np.clip(np.asarray(x, float), self.low, self.high),
                          strict=True))
        gains = None
        if self.spec.pid_terms:
            gains = PidGains(kp=10.0 ** values['log10_kp'],
                             ki=10.0 ** values['log10_ki'] if 'log10_ki' in values else 0.0,
                             kd=10.0 ** values['log10_kd'] if 'log10_kd' in values else 0.0)
        membership = None
        base = self.spec.rule_base
        if base is not None:
            def gaps(prefix: str, count: int) -> list[float]:
                return [1.0] + [math.exp(values[f'{prefix}_gap{k}']) for k in range(1, count)]
            distance = peaks_from_gaps(gaps('distance', len(base.distance_terms) - 1))
            speed = peaks_from_gaps(gaps('speed', len(base.speed_terms) - 1))
            half = (len(base.heading_terms) - 1) // 2
            side = peaks_from_gaps(gaps('heading', half))  # 0 .. 1 from the centre out
            outer = math.exp(values['heading_outer']) / THESIS_HEADING  # fraction of +-1 rad
            # heading fractions: 0.5 is zero error, 0.5 +- outer / 2 the outer peaks
            heading = sorted({0.5 - 0.5 * outer * p for p in side}
                             | {0.5 + 0.5 * outer * p for p in side})
            membership = _heading_partition(distance, heading, speed)
        return LawSetting(gains, membership)



def _heading_partition(distance: Sequence[float], heading: Sequence[float],
                       speed: Sequence[float]) -> MembershipFunctions:
    """Partitions of distance and speed; heading triangles between the given peaks.

    The outer heading peaks may lie inside (shoulders flat from there to the universe end) or
    outside the universe.
    """
    base = MembershipFunctions.partition(distance, (0.0, 0.5, 1.0), speed)
    rows = []
    for k, peak in enumerate(heading):
        left = heading[k - 1] if k > 0 else min(peak, 0.0)
        right = heading[k + 1] if k < len(heading) - 1 else max(peak, 1.0)
        if k == 0:
            rows.append((left, left, peak, right) if peak > 0.0 else (peak, peak, peak, right))
        elif k == len(heading) - 1:
            rows.append((left, peak, right, right) if peak < 1.0 else (left, peak, peak, peak))
        else:
            rows.append((left, peak, peak, right))
    return MembershipFunctions(base.distance, tuple(rows), base.speed)


@dataclass(frozen=True)
class EvalTask:
    """One simulation: a law with a setting to one target, perhaps on a perturbed robot."""

    law: str
    setting: LawSetting
    goal: tuple[float, float]
    weights: Weights = DEFAULT_WEIGHTS
    model_error: ModelError | None = None
    command_latency: float = 0.0  # [s]
    motor_model: str = 'first_order'


def run_duration(goal: Sequence[float]) -> float:
    """Simulated time [s] allowed for a goal: four times the lower bound plus 5 s."""
    return round(4.0 * reach_time_lower_bound(goal) + 5.0, 2)


def evaluate(task: EvalTask) -> dict:
    """Run one task and return every objective term (``wmr_control.objective.terms``).

    With a model error the follower steers by odometry: every term but ``final_distance``
    (the true distance left) is judged on the odometry pose, what the law controlled.
    """
    params = THESIS_ROBOT if task.motor_model == 'first_order' \
        else replace(THESIS_ROBOT, motor_model=task.motor_model)
    goal = (float(task.goal[0]), float(task.goal[1]))
    run = run_goal(task.law, goal, params=params, gains=task.setting.gains,
                   membership=task.setting.membership, duration=run_duration(goal), settle=0.5,
                   model_error=task.model_error, command_latency=task.command_latency)
    result = run.result
    metrics = run.metrics
    true_final = None
    if task.model_error is not None:  # judge the law on what it steered by: odometry
        true_final = (float(result.x[-1]), float(result.y[-1]))
        result = replace(result, x=result.odom_x, y=result.odom_y, theta=result.odom_theta)
        metrics = score(result, goal, GOAL_TOLERANCE)
    return terms(result, goal, reached=metrics.reached, reach_time=metrics.reach_time,
                 heading_overshoot=metrics.overshoot, settling=metrics.heading_settling_time,
                 lower_bound=reach_time_lower_bound(goal, params=params),
                 tolerance=GOAL_TOLERANCE, weights=task.weights, params=params,
                 model_error=task.model_error, true_final=true_final)


def _mean_objective(results: Sequence[dict]) -> float:
    return float(np.mean([r['objective'] for r in results]))


def tune(laws: Sequence[str], *, trials: int, population: int, seed: int,
         targets: Sequence[Target], weights: Weights = DEFAULT_WEIGHTS,
         mapper: Mapper = serial_map, sigma: float = 0.5,
         progress: Callable[[int], None] | None = None) -> dict[str, dict]:
    """CMA-ES for every law of ``laws`` in lockstep generations; the result per law.

    Each law gets ``trials // population`` generations of ``population`` candidates (the
    same for every law), plus the thesis's setting evaluated first. A generation of every
    law is one batch of independent simulations for ``mapper`` (one per candidate and
    target); results are told back in candidate order, so the outcome depends only on
    ``seed``. The tuned setting is the best candidate seen (the thesis's if none beats it).
    ``progress(n)`` is called with the number of simulations finished in each batch.
    """
    import cma

    if population < 2:
        raise ValueError(f'population must be >= 2, got {population}')
    generations = trials // population
    if generations < 1:
        raise ValueError(f'trials ({trials}) must be at least the population ({population})')
    for law in laws:
        law_spec(law)
    spaces = {law: ParameterSpace(law) for law in laws}
    history: dict[str, list[dict]] = {law: [] for law in laws}
    best: dict[str, tuple[float, dict]] = {}

    def run_batch(candidates: dict[str, list[LawSetting]]) -> dict[str, list[list[dict]]]:
        tasks, index = [], []
        for law, settings in candidates.items():
            for c, setting in enumerate(settings):
                for t, target in enumerate(targets):
                    tasks.append(EvalTask(law, setting, target.goal, weights))
                    index.append((law, c, t))
        results = mapper(evaluate, tasks)
        if progress is not None:
            progress(len(tasks))
        out = {law: [[None] * len(targets) for _ in settings]
               for law, settings in candidates.items()}
        for (law, c, t), result in zip(index, results, strict=True):
            out[law][c][t] = result
        return out

    def record(law: str, generation: int, x: np.ndarray | None, setting: LawSetting,
               results: list[dict]) -> float:
        value = _mean_objective(results)
        entry = {'generation': generation, 'objective': value,
                 'x': None if x is None else [float(v) for v in x],
                 'setting': setting.to_dict(),
                 'terms': {name: _mean_term(results, name) for name in
                           ('reach_time', 'bound_ratio', 'peak_acceleration', 'energy',
                            'overshoot', 'settling')},
                 'reached': sum(bool(r['reached']) for r in results)}
        history[law].append(entry)
        if law not in best or value < best[law][0]:
            best[law] = (value, entry)
        return value

    thesis = run_batch({law: [LawSetting()] for law in laws})
    for law in laws:
        record(law, -1, None, LawSetting(), thesis[law][0])

    strategies = {}
    for k, law in enumerate(laws):
        space = spaces[law]
        options = {'popsize': population, 'bounds': [list(space.low), list(space.high)],
                   'seed': int(np.random.SeedSequence([seed, 3, k]).generate_state(1)[0]) + 1,
                   'verbose': -9, 'maxiter': generations, 'tolfun': 0.0, 'tolx': 0.0,
                   'tolfunhist': 0.0, 'tolstagnation': 10 ** 9, 'tolflatfitness': 10 ** 9,
                   # no cap on the step size from the bound ranges: pycma 4.5 fails to apply
                   # one to a 1-D search (the P law); the bounds themselves still hold
                   'maxstd': math.inf}
        strategies[law] = cma.CMAEvolutionStrategy(list(space.x0), sigma, options)
    for generation in range(generations):
        asked = {law: strategies[law].ask() for law in laws}
        settings = {law: [spaces[law].decode(x) for x in asked[law]] for law in laws}
        results = run_batch(settings)
        for law in laws:
            values = [record(law, generation, x, setting, res) for x, setting, res in
                      zip(asked[law], settings[law], results[law], strict=True)]
            strategies[law].tell(asked[law], values)

    out = {}
    for law in laws:
        value, entry = best[law]
        out[law] = {
            'law': law,
            'family': LAWS[law].family,
            'parameters': list(spaces[law].names),
            'evaluations': generations * population,
            'thesis_objective': history[law][0]['objective'],
            'tuned_objective': value,
            'tuned': entry['setting'],
            'tuned_x': entry['x'],
            'history': history[law],
        }
    return out


def _mean_term(results: Sequence[dict], name: str) -> float | None:
    values = [r[name] for r in results if r[name] is not None]
    return float(np.mean(values)) if values else None


def held_out(tuned: dict[str, dict], targets: Sequence[Target], *,
             weights: Weights = DEFAULT_WEIGHTS, mapper: Mapper = serial_map,
             progress: Callable[[int], None] | None = None) -> dict[str, dict]:
    """Every term per law and held-out target, the thesis's setting beside the tuned one."""
    tasks, index = [], []
    for law, entry in tuned.items():
        for which, setting in (('thesis', LawSetting()),
                               ('tuned', setting_from_dict(entry['tuned']))):
            for target in targets:
                tasks.append(EvalTask(law, setting, target.goal, weights))
                index.append((law, which, target.name))
    results = mapper(evaluate, tasks)
    if progress is not None:
        progress(len(tasks))
    out: dict[str, dict] = {law: {'thesis': {}, 'tuned': {}} for law in tuned}
    for (law, which, name), result in zip(index, results, strict=True):
        out[law][which][name] = result
    for law in tuned:
        for which in ('thesis', 'tuned'):
            out[law][f'{which}_mean_objective'] = _mean_objective(list(out[law][which].values()))
    return out


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in both coordinates (lower is better), by x."""
    order = sorted(range(len(points)), key=lambda k: (points[k][0], points[k][1]))
    front, best_y = [], math.inf
    for k in order:
        if points[k][1] < best_y:
            front.append(k)
            best_y = points[k][1]
    return front

