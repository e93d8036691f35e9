"""What every planner returns, and the budget every planner runs under."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit, types
from numba.core.types import ExternalFunction

from wmr_planner.errors import PlannerTimedOut

__all__ = ['CLOCK_EVERY', 'SLICE', 'Budget', 'PlanResult', 'past', 'spend']

# Work units (inner-loop steps of a compiled kernel) between two clock reads in :func:`spend`:
# about a millisecond of work, so a deadline is overrun by about that much.
CLOCK_EVERY = 1 << 18
# [s] longest a compiled kernel runs before it returns to Python, which then polls the stop
# callable (and lets signal handlers run): long work is done in slices of at most this.
SLICE = 0.02

# The kernels read the clock themselves, without the GIL: an objmode read (time.perf_counter)
# takes the GIL, so every ~1 ms of work a kernel would wait behind any Python thread holding it
# (up to the interpreter's 5 ms switch interval; a node's executor threads run callbacks all
# the time). perf_counter is clock_gettime(CLOCK_MONOTONIC) on Linux, so the kernels call that
# (libc, resolved by name, which numba's cache keeps) and compare with perf_counter deadlines.
if time.get_clock_info('perf_counter').implementation != 'clock_gettime(CLOCK_MONOTONIC)':
    raise ImportError('wmr_planner needs time.perf_counter to be clock_gettime(CLOCK_MONOTONIC) '
                      f"(Linux); here it is {time.get_clock_info('perf_counter').implementation}")
_clock_gettime = ExternalFunction('clock_gettime', types.intc(types.intc, types.voidptr))
_CLOCK_MONOTONIC = time.CLOCK_MONOTONIC

_REASONS = {'time_limit': 'ran out of time', 'stopped': 'was stopped'}


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A grid path from the start cell to the goal cell.

    Attributes:
        planner: registry name of the planner that produced it.
        cells: (n, 2) int array of (ix, iy), start first, goal last, 8-connected steps.
        length: [m] length of the grid path (cell centre to cell centre).
        iterations: colony iterations (ACO) or node expansions (A*).
        planning_time: [s] wall time spent in the planner.
        stop_reason: why the search ended ('goal' for A*; for ACO 'converged',
            'lower_bound', 'max_iterations', 'time_limit' or 'stopped').
        pheromone: final pheromone (ACO planners), else None: per cell (height, width), or
            for the colony on the cluster graph the largest on an arc of each cluster
            (rows, columns of clusters).
        best_lengths: [m] best-so-far length after each colony iteration (ACO planners; on the
            cluster graph, of the colony's graph tour before it is refined to the grid).
        pheromone_cell_size: map cells per side of one ``pheromone`` cell (1, or the cluster
            size).
        trail: the colony's final pheromone as a :class:`~wmr_planner.pheromone.Trail`, to
            start a later colony from (``aco``), else None.
    """

    planner: str
    cells: np.ndarray
    length: float
    iterations: int
    planning_time: float
    stop_reason: str
    pheromone: np.ndarray | None = None
    best_lengths: tuple[float, ...] = field(default=())
    pheromone_cell_size: int = 1
    trail: Any = None


class Budget:
    """A time limit and an optional stop callable, polled by the planners between work units.

    Args:
        time_limit: [s] wall-clock budget from construction; None = unlimited.
        should_stop: called between work units; returning True ends planning.
    """

    def __init__(self, time_limit: float | None = None,
                 should_stop: Callable[[], bool] | None = None) -> None:
        if time_limit is not None and not time_limit >= 0.0:
            raise ValueError(f'time_limit must be >= 0 s or None, got {time_limit}')
        self.started = time.perf_counter()
        self.time_limit = time_limit
        self.should_stop = should_stop
        # [s] perf_counter() value when the time runs out (inf without a time limit), for kernels
        self.deadline = math.inf if time_limit is None else self.started + time_limit

    def elapsed(self) -> float:
        """[s] since the budget started."""
        return time.perf_counter() - self.started

    def exhausted(self) -> str | None:
        """'time_limit' or 'stopped' when planning must end, else None."""
        if self.time_limit is not None and self.elapsed() > self.time_limit:
            return 'time_limit'
        if self.should_stop is not None and self.should_stop():
            return 'stopped'
        return None

    def slice_end(self) -> float:
        """perf_counter() value at which a kernel slice returns: the deadline or SLICE away."""
        return min(self.deadline, time.perf_counter() + SLICE)

    def check(self, doing: str) -> None:
        """Raise PlannerTimedOut ('<doing> ran out of time after ... s') if planning must end.

        Called between the slices of long work (map preparation, search)."""
        reason = self.exhausted()
        if reason:
            raise PlannerTimedOut(f'{doing} {_REASONS[reason]} after {self.elapsed():.3f} s')


@njit(cache=True, nogil=True)
def _monotonic_clock() -> float:
    """[s] clock_gettime(CLOCK_MONOTONIC), the clock of time.perf_counter, without the GIL."""
    spec = np.zeros(2, dtype=np.int64)  # struct timespec: seconds, nanoseconds
    _clock_gettime(_CLOCK_MONOTONIC, spec.ctypes)
    return spec[0] + spec[1] * 1e-9


@njit(cache=True, nogil=True)
def past(deadline: float) -> bool:
    """Whether the clock (``time.perf_counter``) is past ``deadline`` [s]: a clock read now."""
    return _monotonic_clock() > deadline


@njit(cache=True, nogil=True)
def spend(work: np.ndarray, units: int, deadline: float) -> bool:
    """Count ``units`` of work in ``work[0]``; whether the clock is past ``deadline`` [s].

    A compiled kernel cannot poll a :class:`Budget`, so it calls this between work units with
    ``budget.deadline``; the clock (``time.perf_counter``) is read only every
    :data:`CLOCK_EVERY` units (start the counter at CLOCK_EVERY to read it at the first
    call), and never without a time limit; the read does not take the GIL (see
    :func:`past`).
    """
    work[0] += units
    if work[0] < CLOCK_EVERY or deadline == np.inf:
        return False
    work[0] = 0
    return past(deadline)

