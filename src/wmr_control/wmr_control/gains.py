"""The thesis's per-target gains (tables 4.1, 4.3-4.5) and reach times (table 4.6), as data.

The thesis re-tuned every law for each of its three targets, all driven from the
origin with heading 0. Transcription notes (docs/thesis-notes.md):

- table 4.1 is garbled by the OCR (cells of two columns merged). Read left to right:
  P Kp = 20, 20, 30; PI Kp = 20, Ki = 0.0375 for every target; PID Kp = 20, 30, 30 with
  Ki = 0.0375 and Kd = 0.009. The reach times come from the prose.
- table 4.4's F7MPI row is scrambled; its times are the prose's 5.7, 5.9, 11.12 s and
  its gains are read in OCR order: (0.8, 0.3) at 10x10y, (1, 0.5625) at 30x10y.
- table 4.5 and table 4.6 give F5MPID and F7MPID 5.8 s at 30x10y; the prose after
  fig. 4.20 says 5.4 s. The tables win: 5.8 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wmr_control.pid import PidGains

__all__ = [
    'ThesisTarget',
    'THESIS_TARGETS',
    'THESIS_GAINS',
    'THESIS_REACH_TIMES',
    'nearest_thesis_target',
]


@dataclass(frozen=True)
class ThesisTarget:
    """One goal of chapter 4, reached from the origin with heading 0."""

    name: str
    goal: tuple[float, float]  # [m]
    distance_universe: float   # [m] top of the fuzzy distance universe (section 3.2.2.1, appx B)

    @property
    def distance(self) -> float:
        """Initial distance to the goal [m]."""
        return math.hypot(*self.goal)


THESIS_TARGETS: tuple[ThesisTarget, ...] = (
    ThesisTarget('10x10y', (10.0, 10.0), 14.0),
    ThesisTarget('30x10y', (30.0, 10.0), 32.0),
    ThesisTarget('60x20y', (60.0, 20.0), 63.0),
)

_T1, _T2, _T3 = (target.name for target in THESIS_TARGETS)


def _g(kp: float, ki: float = 0.0, kd: float = 0.0) -> PidGains:
    return PidGains(kp=kp, ki=ki, kd=kd)


# law -> target -> gains (Kp [1/s], Ki [1/s^2], Kd [-] on the distance error; the same
# numbers act on the heading error, see wmr_control.laws)
THESIS_GAINS: dict[str, dict[str, PidGains]] = {
    # table 4.1 (conventional)
    'p':      {_T1: _g(20),              _T2: _g(20),              _T3: _g(30)},
    'pi':     {_T1: _g(20, 0.0375),      _T2: _g(20, 0.0375),      _T3: _g(20, 0.0375)},
    'pid':    {_T1: _g(20, 0.0375, 0.009), _T2: _g(30, 0.0375, 0.009),
               _T3: _g(30, 0.0375, 0.009)},
    # table 4.3 (FP)
    'f3mp':   {_T1: _g(1),               _T2: _g(5),               _T3: _g(2)},
    'f5mp':   {_T1: _g(1),               _T2: _g(5),               _T3: _g(2)},
    'f7mp':   {_T1: _g(1),               _T2: _g(5),               _T3: _g(2)},
    # table 4.4 (FPI)
    'f3mpi':  {_T1: _g(1, 0.5625),       _T2: _g(2, 0.5625),       _T3: _g(0.4, 0.3)},
    'f5mpi':  {_T1: _g(1, 0.5625),       _T2: _g(3.3, 0.0825),     _T3: _g(0.5, 0.3)},
    'f7mpi':  {_T1: _g(0.8, 0.3),        _T2: _g(1, 0.5625),       _T3: _g(0.5, 0.3)},
    # table 4.5 (FPID)
    'f3mpid': {_T1: _g(1, 0.1375, 1.15), _T2: _g(0.7, 1, 0.5),     _T3: _g(0.5, 0.3, 0.1)},
    'f5mpid': {_T1: _g(1, 0.1, 0.5),     _T2: _g(1.2, 0.5375, 0.5), _T3: _g(0.5, 0.3, 0.1)},
    'f7mpid': {_T1: _g(1, 0.1, 0.5),     _T2: _g(1, 0.5375, 1),    _T3: _g(0.5, 0.3, 0.1)},
}

# table 4.6: time to reach each target [s], law -> (10x10y, 30x10y, 60x20y)
THESIS_REACH_TIMES: dict[str, tuple[float, float, float]] = {
    'p':      (5.7, 9.4, 18.2),
    'pi':     (5.6, 8.9, 16.5),
    'pid':    (5.6, 7.8, 14.7),
    'f3m':    (5.6, 6.3, 11.2),
    'f5m':    (5.7, 6.3, 11.2),
    'f7m':    (5.9, 6.4, 11.2),
    'f3mp':   (5.7, 5.5, 10.8),
    'f5mp':   (5.8, 5.5, 10.8),
    'f7mp':   (5.9, 5.7, 10.8),
    'f3mpi':  (5.5, 5.4, 11.0),
    'f5mpi':  (5.5, 5.8, 11.0),
    'f7mpi':  (5.7, 5.9, 11.12),
    'f3mpid': (5.6, 5.4, 11.0),
    'f5mpid': (5.6, 5.8, 11.0),
    'f7mpid': (5.6, 5.8, 11.0),
}


def nearest_thesis_target(distance: float) -> ThesisTarget:
    """The thesis target whose initial distance is nearest (by ratio) to ``distance`` [m].

    Gains for goals that are not one of the thesis's three targets come from here.
    """
    if not (math.isfinite(distance) and distance >= 0.0):
        raise ValueError(f'distance must be finite and >= 0, got {distance}')
    distance = max(distance, 1e-9)
    return min(THESIS_TARGETS, key=lambda target: abs(math.log(distance / target.distance)))
