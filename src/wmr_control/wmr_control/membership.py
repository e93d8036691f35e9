"""Membership functions of the fuzzy laws as data: what tuning and the thesis fit search.

The thesis's membership figures (figs. 3.13-3.19, appendix B) are missing; wmr's default is
evenly spaced triangles (``wmr_control.rules.build_controller``). ``MembershipFunctions``
holds any other set, each term's breakpoints ``(a, b, c, d)`` given as *fractions of its
universe* (0 = low end, 1 = high end), so one set serves every distance universe (the thesis
sets the distance universe to the initial distance to the goal):

- distance error: 0 = zero distance, 1 = the distance universe's top;
- heading error: 0 = -heading_universe, 1 = +heading_universe;
- wheel speed: 0 = 0 m/s, 1 = max_wheel_speed.

Terms are ordered from the low end of the universe (``RuleBase`` term order; distance from Zo
up). ``partition(...)`` builds the family tuning searches: triangles whose feet sit on the
neighbours' peaks (a Ruspini partition, degrees summing to 1), end terms half triangles at
the universe ends, so only the interior peaks move. ``triangles(...)`` takes any triangles
(the thesis fit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from wmr_control.fuzzy import LinguisticVariable, Trapezoid

__all__ = ['MembershipFunctions', 'peaks_from_gaps']

Breakpoints = tuple[float, float, float, float]


def _terms(rows: Sequence[Sequence[float]], what: str) -> tuple[Breakpoints, ...]:
    out = []
    for row in rows:
        values = tuple(float(v) for v in row)
        if len(values) == 3:  # a triangle (left, peak, right)
            values = (values[0], values[1], values[1], values[2])
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise ValueError(f'{what}: a term is 3 (triangle) or 4 (trapezoid) finite '
                             f'fractions, got {row!r}')
        out.append(values)
    if len(out) < 2:
        raise ValueError(f'{what}: need at least two terms, got {len(out)}')
    return tuple(out)


def peaks_from_gaps(gaps: Sequence[float]) -> tuple[float, ...]:
    """Peaks 0 = p_0 < p_1 < ... < p_n = 1 from n positive gaps (normalised to sum 1)."""
    values = [float(g) for g in gaps]
    if not values or not all(math.isfinite(g) and g > 0.0 for g in values):
        raise ValueError(f'gaps must be positive and finite, got {gaps!r}')
    total = sum(values)
    peaks, position = [0.0], 0.0
    for gap in values[:-1]:
        position += gap / total
        peaks.append(position)
    peaks.append(1.0)
    return tuple(peaks)


def _partition(peaks: Sequence[float], what: str) -> tuple[Breakpoints, ...]:
    values = [float(p) for p in peaks]
    if len(values) < 2 or values[0] != 0.0 or values[-1] != 1.0 or any(
            not b > a for a, b in zip(values, values[1:], strict=False)):
        raise ValueError(f'{what}: peaks must rise strictly from 0 to 1, got {peaks!r}')
    rows = []
    for k, peak in enumerate(values):
        left = peak if k == 0 else values[k - 1]
        right = peak if k == len(values) - 1 else values[k + 1]
        rows.append((left, peak, peak, right))
    return tuple(rows)


@dataclass(frozen=True)
class MembershipFunctions:
    """Breakpoints of every input and output term, as fractions of the universes."""

    distance: tuple[Breakpoints, ...]  # zero distance first
    heading: tuple[Breakpoints, ...]  # most negative first
    speed: tuple[Breakpoints, ...]  # slowest first

    def __post_init__(self) -> None:
        for name in ('distance', 'heading', 'speed'):
            object.__setattr__(self, name, _terms(getattr(self, name), name))

    @classmethod
    def partition(cls, distance: Sequence[float], heading: Sequence[float],
                  speed: Sequence[float]) -> MembershipFunctions:
        """Triangular partitions with the given peaks (each rising from 0 to 1)."""
        return cls(_partition(distance, 'distance'), _partition(heading, 'heading'),
                   _partition(speed, 'speed'))

    @classmethod
    def evenly_spaced(cls, distance_terms: int, heading_terms: int,
                      speed_terms: int) -> MembershipFunctions:
        """wmr's default (``rules.build_controller``) in this form."""
        def even(n: int) -> tuple[float, ...]:
            return tuple(k / (n - 1) for k in range(n))
        return cls.partition(even(distance_terms), even(heading_terms), even(speed_terms))

    @property
    def shape(self) -> tuple[int, int, int]:
        return len(self.distance), len(self.heading), len(self.speed)

    def variable(self, which: str, labels: Sequence[str], low: float, high: float,
                 unit: str = '') -> LinguisticVariable:
        """The linguistic variable of ``which`` ('distance', 'heading', 'speed') on [low, high]."""
        rows = getattr(self, which)
        if len(rows) != len(labels):
            raise ValueError(f'{which}: {len(rows)} membership functions for '
                             f'{len(labels)} terms ({", ".join(labels)})')
        span = high - low
        terms = tuple((label, Trapezoid(*(low + span * f for f in row)))
                      for label, row in zip(labels, rows, strict=True))
        names = {'distance': 'distance_error', 'heading': 'heading_error',
                 'speed': 'wheel_speed'}
        return LinguisticVariable(names[which], unit, float(low), float(high), terms)

    def to_dict(self) -> dict[str, list[list[float]]]:
        return {name: [[float(v) for v in row] for row in getattr(self, name)]
                for name in ('distance', 'heading', 'speed')}

    @classmethod
    def from_dict(cls, data: dict) -> MembershipFunctions:
        try:
            return cls(data['distance'], data['heading'], data['speed'])
        except (KeyError, TypeError) as error:
            raise ValueError(f'membership functions need distance, heading and speed lists, '
                             f'got {data!r}') from error
