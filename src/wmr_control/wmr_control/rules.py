"""The thesis's three fuzzy rule bases F3M, F5M and F7M (tables 3.1-3.6), as data.

Each table is transcribed once, exactly as printed: rows are the heading-error
terms, columns the distance-error terms, both in the thesis's printed order, and a
cell is the output term of that wheel. Where the thesis's numbered rule lists
disagree with the tables, the tables win (docs/thesis-notes.md lists every
disagreement).

Term order, from one end of each universe to the other (NOTES on the thesis text):

- heading error [rad], most negative first: F3M Ne Ze Po; F5M Sn Ne Ze Po Bp
  (Sn is the most negative despite its name); F7M Vsn Sn Ne Ze Po Bp Vbp.
  A positive heading error (goal to the left) makes the right wheel faster.
- distance error [m], printed far first: F3M Fr Mi Zo; F5M Vfr Fr Mi Nr Zo;
  F7M Vbfr Vfr Fr Mi Nr Vnz Zo.
- wheel speed [m/s], slowest first: F3M Sw Me Ft; F5M Vs Sw Me Ft Vft;
  F7M Vs2 Vs1 Sw Me Ft Vf1 Vf2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from wmr_control.fuzzy import MamdaniController, evenly_spaced

if TYPE_CHECKING:
    from wmr_control.membership import MembershipFunctions
from wmr_sim.params import THESIS_ROBOT

__all__ = [
    'RuleBase',
    'F3M',
    'F5M',
    'F7M',
    'RULE_BASES',
    'HEADING_LIMIT',
    'HEADING_UNIVERSE',
    'SPEED_UNIVERSE',
    'build_controller',
]

HEADING_LIMIT = 1.0  # [rad] "the angle error was determined at +-1" (section 3.2.2.1)
HEADING_UNIVERSE = (-HEADING_LIMIT, HEADING_LIMIT)  # [rad]
# [m/s] "a value of 6 m/s was chosen" (fig. 3.14)
SPEED_UNIVERSE = (0.0, THESIS_ROBOT.max_wheel_speed)


@dataclass(frozen=True)
class RuleBase:
    """One thesis rule base: term labels and the right/left wheel tables."""

    name: str
    heading_terms: tuple[str, ...]   # most negative first
    distance_terms: tuple[str, ...]  # as printed: far first, zero last
    speed_terms: tuple[str, ...]     # slowest first
    right: tuple[tuple[str, ...], ...]  # right[heading row][distance column]
    left: tuple[tuple[str, ...], ...]
    source: str

    def consequent(self, wheel: str, heading_term: str, distance_term: str) -> str:
        """Output term of ``wheel`` ('right' or 'left') for one rule."""
        table = {'right': self.right, 'left': self.left}[wheel]
        return table[self.heading_terms.index(heading_term)][
            self.distance_terms.index(distance_term)]


def _rows(text: str) -> tuple[tuple[str, ...], ...]:
    return tuple(tuple(line.split()) for line in text.strip().splitlines())


F3M = RuleBase(
    name='F3M',
    heading_terms=('Ne', 'Ze', 'Po'),
    distance_terms=('Fr', 'Mi', 'Zo'),
    speed_terms=('Sw', 'Me', 'Ft'),
    # table 3.1: velocity of the right motor     Fr  Mi  Zo
    right=_rows('''
        Me Me Sw
        Ft Me Sw
        Ft Ft Ft
    '''),
    # table 3.2: velocity of the left motor      Fr  Mi  Zo
    left=_rows('''
        Ft Ft Me
        Ft Me Sw
        Me Me Sw
    '''),
    source='tables 3.1 (right) and 3.2 (left)',
)

F5M = RuleBase(
    name='F5M',
    heading_terms=('Sn', 'Ne', 'Ze', 'Po', 'Bp'),
    distance_terms=('Vfr', 'Fr', 'Mi', 'Nr', 'Zo'),
    speed_terms=('Vs', 'Sw', 'Me', 'Ft', 'Vft'),
    # table 3.3: velocity of the right motor     Vfr Fr  Mi  Nr  Zo
    right=_rows('''
        Me  Sw  Vs  Vs  Vs
        Ft  Me  Sw  Vs  Vs
        Vft Ft  Me  Sw  Vs
        Vft Ft  Me  Sw  Sw
        Vft Ft  Ft  Me  Me
    '''),
    # table 3.4: velocity of the left motor      Vfr Fr  Mi  Nr  Zo
    left=_rows('''
        Vft Ft  Ft  Me  Me
        Vft Ft  Me  Sw  Sw
        Vft Ft  Me  Sw  Vs
        Ft  Me  Sw  Vs  Vs
        Me  Sw  Vs  Vs  Vs
    '''),
    source='tables 3.3 (right) and 3.4 (left)',
)

F7M = RuleBase(
    name='F7M',
    heading_terms=('Vsn', 'Sn', 'Ne', 'Ze', 'Po', 'Bp', 'Vbp'),
    distance_terms=('Vbfr', 'Vfr', 'Fr', 'Mi', 'Nr', 'Vnz', 'Zo'),
    speed_terms=('Vs2', 'Vs1', 'Sw', 'Me', 'Ft', 'Vf1', 'Vf2'),
    # table 3.5: velocity of the right motor     Vbfr Vfr Fr  Mi  Nr  Vnz Zo
    right=_rows('''
        Me  Ft  Sw  Vs1 Vs1 Vs2 Vs2
        Ft  Me  Sw  Vs1 Vs1 Vs1 Vs2
        Vf1 Ft  Me  Sw  Vs1 Vs1 Vs2
        Vf2 Vf1 Ft  Me  Sw  Vs1 Vs2
        Vf2 Vf1 Ft  Me  Sw  Sw  Vs1
        Vf2 Vf1 Ft  Ft  Me  Me  Sw
        Vf2 Vf2 Vf1 Ft  Me  Me  Sw
    '''),
    # table 3.6: velocity of the left motor      Vbfr Vfr Fr  Mi  Nr  Vnz Zo
    left=_rows('''
        Vf2 Vf2 Vf1 Ft  Me  Me  Sw
        Vf2 Vf1 Ft  Ft  Me  Me  Sw
        Vf2 Vf1 Ft  Me  Sw  Sw  Vs1
        Vf2 Vf1 Ft  Me  Sw  Sw  Vs2
        Vf1 Ft  Me  Sw  Vs1 Vs1 Vs2
        Ft  Me  Sw  Vs1 Vs1 Vs1 Vs2
        Me  Ft  Sw  Vs1 Vs1 Vs1 Vs2
    '''),
    source='tables 3.5 (right) and 3.6 (left)',
)

RULE_BASES: dict[str, RuleBase] = {base.name: base for base in (F3M, F5M, F7M)}


def build_controller(rule_base: RuleBase, distance_max: float, *,
                     heading_universe: tuple[float, float] = HEADING_UNIVERSE,
                     speed_universe: tuple[float, float] = SPEED_UNIVERSE,
                     membership: MembershipFunctions | None = None) -> MamdaniController:
    """The Mamdani controller of one rule base with evenly spaced triangular terms.

    ``distance_max`` [m] is the top of the distance universe (the thesis sets it to the
    initial distance to the goal: 14, 32 and 63 m for its three targets). The thesis's
    membership figures are missing; evenly spaced triangles are wmr's choice.
    ``membership`` replaces them with other terms (``wmr_control.membership``: tuned
    ones, or the thesis fit), given as fractions of the same universes.
    """
    if not distance_max > 0.0:
        raise ValueError(f'distance universe must be positive, got {distance_max} m')
    if membership is not None:
        distance = membership.variable('distance', rule_base.distance_terms[::-1], 0.0,
                                       distance_max, 'm')
        heading = membership.variable('heading', rule_base.heading_terms, *heading_universe,
                                      'rad')
        speed = membership.variable('speed', rule_base.speed_terms, *speed_universe, 'm/s')
        return MamdaniController(distance, heading, speed,
                                 right=[row[::-1] for row in rule_base.right],
                                 left=[row[::-1] for row in rule_base.left])
    # the tables print distance far-first; the universe runs from zero distance upwards
    distance = evenly_spaced('distance_error', rule_base.distance_terms[::-1], 0.0,
                             distance_max, 'm')
    heading = evenly_spaced('heading_error', rule_base.heading_terms, *heading_universe, 'rad')
    speed = evenly_spaced('wheel_speed', rule_base.speed_terms, *speed_universe, 'm/s')
    return MamdaniController(distance, heading, speed,
                             right=[row[::-1] for row in rule_base.right],
                             left=[row[::-1] for row in rule_base.left])


if __name__ == '__main__':
    for base in RULE_BASES.values():
        print(f'{base.name} ({base.source}): {len(base.heading_terms)} x '
              f'{len(base.distance_terms)} = '
              f'{len(base.heading_terms) * len(base.distance_terms)} rules')
    # the worked example of section 3.2.2.1: the thesis reports right 2.63, left 3.06 m/s
    speeds = build_controller(F3M, distance_max=14.0).infer(1.81, -0.495)
    print(f'F3M(distance 1.81 m, heading -0.495 rad): right {speeds.right:.3f} m/s, '
          f'left {speeds.left:.3f} m/s')
