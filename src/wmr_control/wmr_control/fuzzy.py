"""Mamdani fuzzy inference with an exact centroid (thesis section 3.2.2, eq. 3.30).

Two inputs (distance error [m], heading error [rad]) and two outputs (left and
right wheel rim speed [m/s]), the structure of the thesis's F3M/F5M/F7M
controllers:

- membership functions are trapezoids ``(a, b, c, d)``: 0 below ``a``, rising to 1
  on ``a..b``, 1 on ``b..c``, falling to 0 on ``c..d``; a triangle has ``b == c``,
  a left shoulder ``a == b`` and a right shoulder ``c == d``;
- a rule fires with the strength ``min(mu_heading, mu_distance)`` (AND = min);
- each output term is clipped at the strongest rule that concludes it and the clipped
  terms are aggregated with ``max``;
- the crisp output is the centroid of the aggregated set (centre of area, eq. 3.30
  names it). The aggregate is piecewise linear, so its centroid is computed in
  closed form: every breakpoint, clip point and crossing is found and each linear
  piece is integrated exactly. No sampling of the universe is involved.

Inputs outside their universe are clamped to it (the end terms are shoulders, so
this is what the membership functions would give anyway).

The kernels are compiled with numba; ``infer`` evaluates one sample and
``infer_batch`` a whole array of samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = [
    'Trapezoid',
    'LinguisticVariable',
    'MamdaniController',
    'WheelSpeeds',
    'evenly_spaced',
    'triangle',
]


@dataclass(frozen=True)
class Trapezoid:
    """A trapezoidal membership function ``(a, b, c, d)`` with ``a <= b <= c <= d``."""

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        values = (self.a, self.b, self.c, self.d)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f'membership breakpoints must be finite, got {values}')
        if not self.a <= self.b <= self.c <= self.d:
            raise ValueError(f'membership breakpoints must satisfy a <= b <= c <= d, got {values}')
        if self.a == self.d:
            raise ValueError(f'membership function has zero width: {values}')

    def __call__(self, x: np.ndarray | float) -> np.ndarray:
        """Membership degree in [0, 1] of ``x`` (numpy, any shape)."""
        x = np.asarray(x, dtype=float)
        rising = np.ones_like(x) if self.b == self.a else (x - self.a) / (self.b - self.a)
        falling = np.ones_like(x) if self.d == self.c else (self.d - x) / (self.d - self.c)
        mu = np.clip(np.minimum(rising, falling), 0.0, 1.0)
        # a shoulder is 1 at (and only up to) its own edge
        return np.where((x < self.a) | (x > self.d), 0.0, mu)

    @property
    def breakpoints(self) -> tuple[float, float, float, float]:
        return (self.a, self.b, self.c, self.d)


def triangle(left: float, peak: float, right: float) -> Trapezoid:
    """A triangular membership function (skfuzzy's ``trimf([left, peak, right])``)."""
    return Trapezoid(left, peak, peak, right)


@dataclass(frozen=True)
class LinguisticVariable:
    """A universe ``[low, high]`` (in ``unit``) with named terms, ordered low to high."""

    name: str
    unit: str
    low: float
    high: float
    terms: tuple[tuple[str, Trapezoid], ...]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f'{self.name}: universe must be finite with low < high, '
                             f'got [{self.low}, {self.high}]')
        labels = [label for label, _ in self.terms]
        if len(set(labels)) != len(labels):
            raise ValueError(f'{self.name}: duplicate term labels {labels}')
        if not labels:
            raise ValueError(f'{self.name}: no terms')

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(label for label, _ in self.terms)

    def index(self, label: str) -> int:
        try:
            return self.labels.index(label)
        except ValueError:
            raise KeyError(f'{self.name} has no term {label!r}; '
                           f'its terms are {", ".join(self.labels)}') from None

    def term(self, label: str) -> Trapezoid:
        return self.terms[self.index(label)][1]

    def breakpoint_array(self) -> np.ndarray:
        """``(n_terms, 4)`` array of ``(a, b, c, d)`` rows."""
        return np.array([mf.breakpoints for _, mf in self.terms], dtype=float)


def evenly_spaced(name: str, labels: Sequence[str], low: float, high: float,
                  unit: str = '') -> LinguisticVariable:
    """Triangular terms with evenly spaced peaks from ``low`` to ``high`` (a Ruspini partition).

    Neighbouring terms cross at membership 0.5 and the degrees sum to 1 everywhere;
    the first and last terms are half triangles (shoulders) peaking at the universe ends.
    The thesis's membership figures are missing, so this is wmr's default
    (docs/thesis-notes.md).
    """
    count = len(labels)
    if count < 2:
        raise ValueError(f'{name}: need at least two terms, got {count}')
    peaks = np.linspace(low, high, count)
    step = peaks[1] - peaks[0]
    terms = []
    for k, label in enumerate(labels):
        left = peaks[k] if k == 0 else peaks[k] - step
        right = peaks[k] if k == count - 1 else peaks[k] + step
        terms.append((label, triangle(float(left), float(peaks[k]), float(right))))
    return LinguisticVariable(name, unit, float(low), float(high), tuple(terms))


class WheelSpeeds(NamedTuple):
    """Left and right wheel rim speeds [m/s]."""

    left: float
    right: float


# --------------------------------------------------------------------------- kernels


@njit(cache=True, inline='always')
def _membership(x: float, a: float, b: float, c: float, d: float) -> float:
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x <= c:
        return 1.0
    if d == c:
        return 1.0
    return (d - x) / (d - c)


@njit(cache=True)
def _rule_strengths(distance: float, heading: float, distance_mf: np.ndarray,
                    heading_mf: np.ndarray, consequents: np.ndarray,
                    strengths: np.ndarray) -> None:
    """strengths[k, m]: max over rules concluding term m for output k of min(mu_h, mu_d)."""
    n_heading = heading_mf.shape[0]
    n_distance = distance_mf.shape[0]
    mu_d = np.empty(n_distance)
    for j in range(n_distance):
        mu_d[j] = _membership(distance, distance_mf[j, 0], distance_mf[j, 1],
                              distance_mf[j, 2], distance_mf[j, 3])
    strengths[:, :] = 0.0
    for i in range(n_heading):
        mu_h = _membership(heading, heading_mf[i, 0], heading_mf[i, 1],
                           heading_mf[i, 2], heading_mf[i, 3])
        if mu_h <= 0.0:
            continue
        for j in range(n_distance):
            w = min(mu_h, mu_d[j])  # AND = min
            if w <= 0.0:
                continue
            for k in range(consequents.shape[0]):
                m = consequents[k, i, j]
                if w > strengths[k, m]:  # aggregation = max
                    strengths[k, m] = w


@njit(cache=True, inline='always')
def _aggregate_at(x: float, lo_index: int, active: np.ndarray, n_active: int,
                  slope: np.ndarray, offset: np.ndarray, level: np.ndarray) -> float:
    value = 0.0
    for q in range(n_active):
        m = active[q]
        mu = offset[lo_index, m] + slope[lo_index, m] * x
        clipped = mu if mu < level[m] else level[m]
        if clipped > value:
            value = clipped
    return value


@njit(cache=True)
def _centroid(level: np.ndarray, knots: np.ndarray, slope: np.ndarray,
              offset: np.ndarray, support: np.ndarray) -> float:
    """Exact centroid of x -> max_m min(level[m], mu_m(x)) over the output universe.

    ``knots`` are the sorted breakpoints of all output terms inside the universe; on
    each knot interval ``p`` every term is the line ``offset[p, m] + slope[p, m] * x``
    (``support[p, m]`` says whether it is non-zero there). Inside an interval the
    aggregate can only bend where a line meets a clip level or another line, so
    those points are collected, sorted, and each linear piece integrated exactly.
    """
    n_terms = level.shape[0]
    active = np.empty(n_terms, dtype=np.int64)
    points = np.empty(2 + n_terms + 3 * n_terms * n_terms)
    area = 0.0
    moment = 0.0
    for p in range(knots.shape[0] - 1):
        x0 = knots[p]
        x1 = knots[p + 1]
        n_active = 0
        for m in range(n_terms):
            if support[p, m] and level[m] > 0.0:
                active[n_active] = m
                n_active += 1
        if n_active == 0:
            continue
        points[0] = x0
        points[1] = x1
        n_points = 2
        for q in range(n_active):
            m = active[q]
            sm = slope[p, m]
            om = offset[p, m]
            for r in range(n_active):  # line m meets clip level of r (r == m: m's own clip)
                if sm != 0.0:
                    x = (level[active[r]] - om) / sm
                    if x0 < x < x1:
                        points[n_points] = x
                        n_points += 1
            for r in range(q + 1, n_active):  # line m meets line r
                n = active[r]
                ds = sm - slope[p, n]
                if ds != 0.0:
                    x = (offset[p, n] - om) / ds
                    if x0 < x < x1:
                        points[n_points] = x
                        n_points += 1
        # insertion sort: a handful of points
        for s in range(1, n_points):
            key = points[s]
            t = s - 1
            while t >= 0 and points[t] > key:
                points[t + 1] = points[t]
                t -= 1
            points[t + 1] = key
        xa = points[0]
        fa = _aggregate_at(xa, p, active, n_active, slope, offset, level)
        for s in range(1, n_points):
            xb = points[s]
            fb = _aggregate_at(xb, p, active, n_active, slope, offset, level)
            width = xb - xa
            if width > 0.0:
                area += 0.5 * width * (fa + fb)
                moment += width * (fa * (2.0 * xa + xb) + fb * (xa + 2.0 * xb)) / 6.0
            xa = xb
            fa = fb
    if area <= 0.0:
        return np.nan
    return moment / area


@njit(cache=True)
def _infer_one(distance: float, heading: float, distance_mf: np.ndarray,
               heading_mf: np.ndarray, distance_range: np.ndarray,
               heading_range: np.ndarray, consequents: np.ndarray,
               knots: np.ndarray, slope: np.ndarray, offset: np.ndarray,
               support: np.ndarray, out: np.ndarray, strengths: np.ndarray) -> None:
    d = min(max(distance, distance_range[0]), distance_range[1])
    h = min(max(heading, heading_range[0]), heading_range[1])
    _rule_strengths(d, h, distance_mf, heading_mf, consequents, strengths)
    for k in range(consequents.shape[0]):
        out[k] = _centroid(strengths[k], knots, slope, offset, support)


@njit(cache=True)
def _infer_batch(distance: np.ndarray, heading: np.ndarray, distance_mf: np.ndarray,
                 heading_mf: np.ndarray, distance_range: np.ndarray,
                 heading_range: np.ndarray, consequents: np.ndarray,
                 knots: np.ndarray, slope: np.ndarray, offset: np.ndarray,
                 support: np.ndarray, out: np.ndarray) -> None:
    strengths = np.zeros((consequents.shape[0], slope.shape[1]))
    sample = np.empty(consequents.shape[0])
    for s in range(distance.shape[0]):
        _infer_one(distance[s], heading[s], distance_mf, heading_mf, distance_range,
                   heading_range, consequents, knots, slope, offset, support, sample,
                   strengths)
        for k in range(consequents.shape[0]):
            out[k, s] = sample[k]


# --------------------------------------------------------------------------- engine


def _piecewise_lines(output_mf: np.ndarray, low: float,
                     high: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Knots of the output universe and each term's line (slope, offset) per knot interval."""
    knots = np.unique(np.clip(np.concatenate([output_mf.ravel(), [low, high]]), low, high))
    n_int, n_terms = len(knots) - 1, len(output_mf)
    slope = np.zeros((n_int, n_terms))
    offset = np.zeros((n_int, n_terms))
    support = np.zeros((n_int, n_terms), dtype=np.bool_)
    for p in range(n_int):
        x0, x1 = knots[p], knots[p + 1]
        mid = 0.5 * (x0 + x1)
        for m, (a, b, c, d) in enumerate(output_mf):
            if mid <= a or mid >= d:
                continue  # zero on the whole interval
            support[p, m] = True
            if mid < b:
                slope[p, m] = 1.0 / (b - a)
                offset[p, m] = -a / (b - a)
            elif mid <= c:
                offset[p, m] = 1.0
            else:
                slope[p, m] = -1.0 / (d - c)
                offset[p, m] = d / (d - c)
    return knots, slope, offset, support


class MamdaniController:
    """A two-input, two-output Mamdani controller: (distance, heading) -> (left, right).

    ``consequents`` maps every (heading term, distance term) pair to an output term for
    each wheel: ``right[heading_label][distance_label]`` and the same for ``left``, the
    layout of the thesis's tables 3.1-3.6 (rows: heading error, columns: distance error).
    """

    def __init__(self, distance: LinguisticVariable, heading: LinguisticVariable,
                 speed: LinguisticVariable,
                 right: Sequence[Sequence[str]], left: Sequence[Sequence[str]]) -> None:
        self.distance = distance
        self.heading = heading
        self.speed = speed
        self._distance_mf = distance.breakpoint_array()
        self._heading_mf = heading.breakpoint_array()
        self._check_coverage(distance)
        self._check_coverage(heading)
        shape = (len(heading.labels), len(distance.labels))
        consequents = np.zeros((2,) + shape, dtype=np.int64)  # [0]: left, [1]: right
        for k, (wheel, table) in enumerate((('left', left), ('right', right))):
            if len(table) != shape[0] or any(len(row) != shape[1] for row in table):
                raise ValueError(f'{wheel} rule table must be {shape[0]} x {shape[1]} '
                                 f'(heading terms x distance terms)')
            for i, row in enumerate(table):
                for j, label in enumerate(row):
                    consequents[k, i, j] = speed.index(label)
        self._consequents = consequents
        self._distance_range = np.array([distance.low, distance.high])
        self._heading_range = np.array([heading.low, heading.high])
        self._knots, self._slope, self._offset, self._support = _piecewise_lines(
            speed.breakpoint_array(), speed.low, speed.high)
        self._out = np.empty(2)
        self._strengths = np.zeros((2, len(speed.labels)))

    @staticmethod
    def _check_coverage(variable: LinguisticVariable) -> None:
        """Every point of an input universe must belong to some term (else no rule fires)."""
        probe = np.linspace(variable.low, variable.high, 4097)
        mu = np.max([mf(probe) for _, mf in variable.terms], axis=0)
        if np.any(mu <= 0.0):
            gap = probe[np.argmax(mu <= 0.0)]
            raise ValueError(f'{variable.name}: no term covers {gap:g} {variable.unit}; '
                             'inputs there would fire no rule')

    def infer(self, distance_error: float, heading_error: float) -> WheelSpeeds:
        """Crisp wheel speeds [m/s] for one distance error [m] and heading error [rad]."""
        if not (math.isfinite(distance_error) and math.isfinite(heading_error)):
            raise ValueError(f'fuzzy inputs must be finite, got distance_error={distance_error}, '
                             f'heading_error={heading_error}')
        _infer_one(float(distance_error), float(heading_error), self._distance_mf,
                   self._heading_mf, self._distance_range, self._heading_range,
                   self._consequents, self._knots, self._slope, self._offset, self._support,
                   self._out, self._strengths)
        return WheelSpeeds(float(self._out[0]), float(self._out[1]))

    def infer_batch(self, distance_error: np.ndarray,
                    heading_error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised ``infer``: arrays of inputs -> (left, right) arrays [m/s]."""
        distance = np.ascontiguousarray(distance_error, dtype=float).ravel()
        heading = np.ascontiguousarray(heading_error, dtype=float).ravel()
        if distance.shape != heading.shape:
            raise ValueError(f'distance and heading arrays differ in size: '
                             f'{distance.shape} vs {heading.shape}')
        if not (np.all(np.isfinite(distance)) and np.all(np.isfinite(heading))):
            raise ValueError('fuzzy inputs must be finite (NaN or inf found)')
        out = np.empty((2, distance.shape[0]))
        _infer_batch(distance, heading, self._distance_mf, self._heading_mf,
                     self._distance_range, self._heading_range, self._consequents,
                     self._knots, self._slope, self._offset, self._support, out)
        shape = np.shape(distance_error)
        return out[0].reshape(shape), out[1].reshape(shape)

