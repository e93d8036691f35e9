"""Checks of planned paths shared by the planner tests: grid steps and clearance sampled
independently of the planner's own line-of-sight code."""

from __future__ import annotations

import math

import numpy as np

from wmr_planner.grid import PlanningGrid


def assert_valid_grid_path(grid: PlanningGrid, cells: np.ndarray, start, goal) -> None:
    assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
    for (x0, y0), (x1, y1) in zip(cells[:-1], cells[1:]):
        assert max(abs(x1 - x0), abs(y1 - y0)) == 1, 'not an 8-connected step'
        assert 0 <= x1 < grid.width and 0 <= y1 < grid.height
        assert not grid.blocked[y1, x1], 'through a blocked cell'
        if x1 != x0 and y1 != y0:
            assert not grid.blocked[y0, x1] and not grid.blocked[y1, x0], 'cuts a corner'


def sampled_clearance(grid: PlanningGrid, a, b, samples: int = 400) -> tuple[float, bool]:
    """(min distance [m] to a lethal square, whether any sample lies in a blocked cell)."""
    t = np.linspace(0.0, 1.0, samples)[:, None]
    points = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    ox, oy = grid.occupancy.origin
    res = grid.resolution
    iy, ix = np.nonzero(grid.lethal)
    x0, y0 = ox + ix * res, oy + iy * res
    dx = np.maximum(np.maximum(x0[None] - points[:, :1], points[:, :1] - (x0[None] + res)), 0)
    dy = np.maximum(np.maximum(y0[None] - points[:, 1:], points[:, 1:] - (y0[None] + res)), 0)
    clearance = float(np.hypot(dx, dy).min()) if len(ix) else math.inf
    cells = np.floor((points - (ox, oy)) / res).astype(int)
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < grid.width) & (cells[:, 1] >= 0) & \
        (cells[:, 1] < grid.height)
    hits = grid.blocked[cells[inside, 1], cells[inside, 0]].any()
    return clearance, bool(hits)
