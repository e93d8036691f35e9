"""Placeholder planning core: the straight segment from start to goal.

Stands in for the grid planners until they land; keeps the service contract
(``plan(start, goal) -> (points, length)``) exercised end to end.
"""

from __future__ import annotations

import math


def plan(start: tuple[float, float], goal: tuple[float, float]) -> tuple[list[tuple[float, float]], float]:
    """Return the waypoints start, goal and the segment length [m]."""
    if not all(math.isfinite(v) for v in (*start, *goal)):
        raise ValueError('start and goal must be finite')
    return [start, goal], math.dist(start, goal)
