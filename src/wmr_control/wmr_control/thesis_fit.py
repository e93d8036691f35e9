"""Fit the thesis: F3M membership functions that reproduce its worked example and table 4.6.

The thesis's membership figures (figs. 3.13, 3.14, appendix B) are missing. What it states:
F3M has three triangular terms per variable, distance 0-14 m ("because the target was set to
be at 14 m"; 32 and 63 m for the other targets, "a similar set of range"), heading +-1,
wheel speed 0-6 m/s; the worked example of section 3.2.2.1 (distance error 1.81 m, heading
error -0.495 rad -> right 2.63 m/s, left 3.06 m/s, "only two given rules are fired"); and
the F3M row of table 4.6 (5.6, 6.3, 11.2 s to (10, 10), (30, 10), (60, 20)).

``TriangleSpace`` is that shape without further assumptions: per variable three triangles
(left foot, peak, right foot), the peak on the universe and the feet anywhere (as fractions
of the universe, so the same set serves the 14, 32 and 63 m universes), ordered by peak so
the labels keep their meaning (Zo at zero distance below Mi below Fr, Ze at zero heading
error between Ne and Po), the input universes covered. ``fit`` searches it with
CMA-ES in two stages: the worked example and a static necessary condition of table 4.6 (a
cruise speed of at least 5.13 m/s, ``cruise_speed``; both cheap), then the worked example
and table 4.6 together (three simulations per candidate) from the first stage's
best, minimising the root mean square of the five errors (two speeds over 0.02 m/s, three
times over 10 %). A set *matches* when both wheel speeds are within 0.02 m/s of the thesis's
and each reach time within 10 %.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from wmr_control.evaluation import run_goal
from wmr_control.gains import THESIS_REACH_TIMES, THESIS_TARGETS
from wmr_control.membership import MembershipFunctions
from wmr_control.rules import F3M, HEADING_UNIVERSE, SPEED_UNIVERSE, build_controller
from wmr_control.tuning import Mapper, serial_map
from wmr_control.waypoints import FollowerConfig

__all__ = ['WORKED_EXAMPLE', 'SPEED_TOLERANCE', 'TIME_TOLERANCE', 'TriangleSpace',
           'FitResult', 'worked_example', 'assess', 'fit']

# section 3.2.2.1: (distance [m], heading [rad]) -> (right, left) [m/s], universe 0-14 m
WORKED_EXAMPLE = {'distance': 1.81, 'heading': -0.495, 'right': 2.63, 'left': 3.06,
                  'distance_universe': 14.0}
SPEED_TOLERANCE = 0.02  # [m/s]
TIME_TOLERANCE = 0.10  # relative
INVALID = 1e3  # loss of a set that leaves part of an input universe uncovered


class TriangleSpace:
    """x (25 numbers) <-> three triangles per variable (module docstring).

    The labels keep their meaning and every peak lies on its universe: distance Zo peaks at
    zero distance, Mi below Fr; heading Ze peaks at zero error, Ne below it and Po above it
    (within +-1 rad); the three speed terms, ordered by peak, within 0-6 m/s. Every foot is
    free (ln of its distance from the peak, 0.01 to 2 universes): triangles may be narrow or
    wide, symmetric or not, reach beyond the universe, and need not meet.
    """

    VARIABLES = ('distance', 'heading', 'speed')
    # (low, high) of each free peak, in fractions of the universe; fixed peaks are floats
    PEAKS = {'distance': (0.0, (0.0, 1.0), (0.0, 1.0)),
             'heading': ((0.0, 0.5), 0.5, (0.5, 1.0)),
             'speed': ((0.0, 1.0), (0.0, 1.0), (0.0, 1.0))}
    WIDTH_RANGE = (math.log(0.01), math.log(2.0))  # ln of a foot's distance from the peak

    def __init__(self) -> None:
        low, high = [], []
        for name in self.VARIABLES:
            for peak in self.PEAKS[name]:
                if isinstance(peak, tuple):
                    low.append(peak[0])
                    high.append(peak[1])
            for _ in range(6):
                low.append(self.WIDTH_RANGE[0])
                high.append(self.WIDTH_RANGE[1])
        self.low, self.high = np.array(low), np.array(high)
        self.dimension = len(low)

    def encode(self, membership: MembershipFunctions) -> np.ndarray:
        """The x of a set of triangles (b == c for every term)."""
        x = []
        for name in self.VARIABLES:
            rows = getattr(membership, name)
            x += [row[1] for row, peak in zip(rows, self.PEAKS[name], strict=True)
                  if isinstance(peak, tuple)]
            for a, b, _, d in rows:
                x += [math.log(max(b - a, 0.01)), math.log(max(d - b, 0.01))]
        return np.clip(np.array(x), self.low, self.high)

    def decode(self, x: Sequence[float]) -> MembershipFunctions:
        x = list(np.clip(np.asarray(x, float), self.low, self.high))
        rows = {}
        for name in self.VARIABLES:
            peaks = [x.pop(0) if isinstance(peak, tuple) else peak
                     for peak in self.PEAKS[name]]
            if name == 'distance':
                peaks[1:] = sorted(peaks[1:])
            elif name == 'speed':
                peaks.sort()  # ordered by peak: Sw below Me below Ft
            widths = [math.exp(x.pop(0)) for _ in range(6)]
            rows[name] = tuple((float(p) - widths[2 * k], float(p), float(p) + widths[2 * k + 1])
                               for k, p in enumerate(peaks))
        return MembershipFunctions(rows['distance'], rows['heading'], rows['speed'])


def even_triangles() -> MembershipFunctions:
    """wmr's default (evenly spaced, shoulders) written as plain triangles: the start point."""
    row = ((-0.5, 0.0, 0.5), (0.0, 0.5, 1.0), (0.5, 1.0, 1.5))
    return MembershipFunctions(row, row, row)


def worked_example(membership: MembershipFunctions) -> tuple[float, float, int] | None:
    """(right, left) [m/s] for the worked example and how many rules fire; None if invalid."""
    try:
        controller = build_controller(F3M, WORKED_EXAMPLE['distance_universe'],
                                      heading_universe=HEADING_UNIVERSE,
                                      speed_universe=SPEED_UNIVERSE, membership=membership)
    except ValueError:
        return None
    speeds = controller.infer(WORKED_EXAMPLE['distance'], WORKED_EXAMPLE['heading'])
    if not (math.isfinite(speeds.left) and math.isfinite(speeds.right)):
        return None
    mu_d = [mf(WORKED_EXAMPLE['distance']) for _, mf in controller.distance.terms]
    mu_h = [mf(WORKED_EXAMPLE['heading']) for _, mf in controller.heading.terms]
    fired = sum(1 for a in mu_h for b in mu_d if min(float(a), float(b)) > 0.0)
    return speeds.right, speeds.left, fired


def cruise_speed(membership: MembershipFunctions) -> float:
    """The slowest mean wheel speed [m/s] at 30-90 % of a 32 m universe, |heading| <= 0.3 rad.

    Table 4.6's 11.2 s over the 63.2 m to (60, 20) is an average of 5.64 m/s, at least
    63.2 / (1.1 * 11.2) = 5.13 m/s within the 10 % a match allows: a law that cruises slower
    over most of the distance cannot match. Stage 1 uses this static necessary condition to
    steer away from sets that only fit the worked example.
    """
    try:
        controller = build_controller(F3M, 32.0, membership=membership)
    except ValueError:
        return 0.0
    speeds = [0.5 * sum(controller.infer(x * 32.0, e)) for x in (0.3, 0.6, 0.9)
              for e in (0.0, 0.1, 0.3)]
    slowest = min(speeds)
    return slowest if math.isfinite(slowest) else 0.0


CRUISE_NEEDED = 63.25 / (1.1 * 11.2)  # [m/s] (cruise_speed)


def _example_loss(membership: MembershipFunctions) -> float:
    """Stage 1: the worked example's worst speed error over 0.02 m/s, plus the shortfall of
    the cruise speed below what table 4.6 needs (over 0.05 m/s)."""
    out = worked_example(membership)
    if out is None:
        return INVALID
    right, left, _ = out
    error = max(abs(right - WORKED_EXAMPLE['right']), abs(left - WORKED_EXAMPLE['left'])) \
        / SPEED_TOLERANCE
    return error + max(0.0, CRUISE_NEEDED - cruise_speed(membership)) / 0.05


def reach_times(membership: MembershipFunctions) -> list[tuple[float, float]] | None:
    """F3M to each thesis target with these terms: (reach time [s] or nan, relative error).

    A run is cut at twice the thesis's time (far outside the 10 % a match allows); one that
    has not arrived by then scores 1 plus the fraction of the distance still to go.
    """
    out = []
    for target, thesis in zip(THESIS_TARGETS, THESIS_REACH_TIMES['f3m'], strict=True):
        config = FollowerConfig(distance_universe=target.distance_universe)
        try:
            run = run_goal('f3m', target.goal, follower_config=config, membership=membership,
                           duration=round(2.0 * thesis, 2), settle=0.01)
        except ValueError:
            return None
        reach = run.metrics.reach_time
        if math.isfinite(reach):
            out.append((reach, abs(reach - thesis) / thesis))
        else:
            left = math.hypot(run.result.x[-1] - target.goal[0], run.result.y[-1] - target.goal[1])
            out.append((math.nan, 1.0 + left / target.distance))
    return out


def assess(membership_dict: dict) -> dict:
    """Every number the fit is judged on, for one set (a task for a cluster ``map``)."""
    membership = MembershipFunctions.from_dict(membership_dict)
    example = worked_example(membership)
    times = reach_times(membership) if example is not None else None
    if example is None or times is None:
        return {'valid': False, 'loss': INVALID}
    right, left, fired = example
    relative = [error for _, error in times]
    times = [t for t, _ in times]
    errors = [abs(right - WORKED_EXAMPLE['right']) / SPEED_TOLERANCE,
              abs(left - WORKED_EXAMPLE['left']) / SPEED_TOLERANCE,
              *(error / TIME_TOLERANCE for error in relative)]
    speed_error = max(abs(right - WORKED_EXAMPLE['right']), abs(left - WORKED_EXAMPLE['left']))
    # the search minimises the root mean square of the five normalised errors (smoother than
    # their maximum); a set matches when the largest is within its tolerance
    loss = math.sqrt(sum(e * e for e in errors) / len(errors))
    worst = max(errors)
    return {'valid': True, 'right': right, 'left': left, 'rules_fired': fired,
            'reach_times': [None if not math.isfinite(t) else t for t in times],
            'relative_time_errors': relative, 'speed_error': speed_error,
            'loss': loss, 'worst_normalised_error': worst, 'match': bool(worst <= 1.0)}


@dataclass(frozen=True)
class FitResult:
    """The best set of each stage and its assessment."""

    example_only: dict  # stage 1: membership, its stage-1 loss, assessment
    combined: dict  # stage 2: membership and assessment
    evaluations: tuple[int, int]

    def to_dict(self) -> dict:
        return {'example_only': self.example_only, 'combined': self.combined,
                'evaluations': list(self.evaluations),
                'tolerances': {'speed': SPEED_TOLERANCE, 'time_relative': TIME_TOLERANCE},
                'worked_example': WORKED_EXAMPLE,
                'table_4_6_f3m': list(THESIS_REACH_TIMES['f3m'])}


def fit(*, example_trials: int = 3000, trials: int = 400, population: int = 16,
        seed: int = 0, mapper: Mapper = serial_map,
        progress: Callable[[int], None] | None = None) -> FitResult:
    """Two-stage CMA-ES search (module docstring); deterministic for ``seed``."""
    import cma

    space = TriangleSpace()
    options = {'popsize': population, 'bounds': [list(space.low), list(space.high)],
               'verbose': -9, 'tolfun': 0.0, 'tolx': 0.0, 'tolfunhist': 0.0,
               'tolstagnation': 10 ** 9, 'tolflatfitness': 10 ** 9, 'maxstd': math.inf}
    start = space.encode(even_triangles())

    # stage 1: the worked example and the cruise speed, in this process (static inferences)
    strategy = cma.CMAEvolutionStrategy(list(start), 0.3, {**options, 'seed': seed + 1})
    best_x, best_loss = start, _example_loss(space.decode(start))
    for _ in range(max(1, example_trials // population)):
        xs = strategy.ask()
        losses = [_example_loss(space.decode(x)) for x in xs]
        strategy.tell(xs, losses)
        k = int(np.argmin(losses))
        if losses[k] < best_loss:
            best_x, best_loss = np.array(xs[k]), losses[k]
    stage1 = space.decode(best_x)
    stage1_assessed = mapper(assess, [stage1.to_dict()])[0]
    if progress is not None:
        progress(1)

    # stage 2: worked example and table 4.6 together, from stage 1's best
    strategy = cma.CMAEvolutionStrategy(list(best_x), 0.3, {**options, 'seed': seed + 2})
    best = (stage1_assessed['loss'], stage1, stage1_assessed)
    generations = max(1, trials // population)
    for _ in range(generations):
        xs = strategy.ask()
        sets = [space.decode(x) for x in xs]
        results = mapper(assess, [s.to_dict() for s in sets])
        if progress is not None:
            progress(len(xs))
        losses = [r['loss'] for r in results]
        strategy.tell(xs, losses)
        k = int(np.argmin(losses))
        if losses[k] < best[0]:
            best = (losses[k], sets[k], results[k])
    return FitResult(
        example_only={'membership': stage1.to_dict(), 'example_loss': best_loss,
                      'assessment': stage1_assessed},
        combined={'membership': best[1].to_dict(), 'assessment': best[2]},
        evaluations=(max(1, example_trials // population) * population,
                     generations * population))
