"""Post-processing of a grid path into the waypoints the robot drives.

* :func:`shortcut_path` (any-angle line-of-sight shortcutting): from each kept point, jump to
  the farthest later point in line of sight. A segment is in line of sight when it touches no
  blocked (inflated) cell, not even at a corner, and keeps at least ``robot_radius`` from the
  square of every lethal (un-inflated) cell, the clearance the mission report measures.
* :func:`reduce_to_turning_points`: drop points where the path goes straight on.

Both work on map-frame points [m], shape (n, 2).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wmr_planner.grid import PlanningGrid

__all__ = [
    'line_of_sight',
    'polyline_length',
    'reduce_to_turning_points',
    'segment_box_distance',
    'shortcut_path',
    'smooth',
]

_EPS = 1e-9


@njit(cache=True, nogil=True)
def _point_segment_distance(px, py, ax, ay, bx, by) -> float:
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0.0 else min(max(((px - ax) * dx + (py - ay) * dy) / length2, 0.0), 1.0)
    return math.hypot(px - ax - t * dx, py - ay - t * dy)


@njit(cache=True, nogil=True)
def _point_box_distance(px, py, x0, y0, x1, y1) -> float:
    return math.hypot(max(x0 - px, 0.0, px - x1), max(y0 - py, 0.0, py - y1))


@njit(cache=True, nogil=True)
def _segment_hits_box(ax, ay, bx, by, x0, y0, x1, y1) -> bool:
    """Liang-Barsky clipping: does the closed segment meet the closed box?"""
    t0, t1 = 0.0, 1.0
    dx, dy = bx - ax, by - ay
    for p, q in ((-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)):
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                t0 = max(t0, r)
            else:
                t1 = min(t1, r)
            if t0 > t1:
                return False
    return True


@njit(cache=True, nogil=True)
def segment_box_distance(ax, ay, bx, by, x0, y0, x1, y1) -> float:
    """[m] distance between segment a-b and the box [x0, x1] x [y0, y1] (0 if they meet)."""
    if _segment_hits_box(ax, ay, bx, by, x0, y0, x1, y1):
        return 0.0
    return min(_point_box_distance(ax, ay, x0, y0, x1, y1),
               _point_box_distance(bx, by, x0, y0, x1, y1),
               _point_segment_distance(x0, y0, ax, ay, bx, by),
               _point_segment_distance(x1, y0, ax, ay, bx, by),
               _point_segment_distance(x0, y1, ax, ay, bx, by),
               _point_segment_distance(x1, y1, ax, ay, bx, by))


@njit(cache=True, nogil=True)
def _segment_clear(blocked, lethal, ox, oy, resolution, radius, ax, ay, bx, by) -> bool:
    """No blocked cell touched and every lethal square at least ``radius`` away."""
    height, width = blocked.shape
    margin = radius + _EPS
    row_lo = max(int(math.floor((min(ay, by) - margin - oy) / resolution)), 0)
    row_hi = min(int(math.floor((max(ay, by) + margin - oy) / resolution)), height - 1)
    for iy in range(row_lo, row_hi + 1):
        y0 = oy + iy * resolution
        y1 = y0 + resolution
        # the part of the segment within ``margin`` of this row, as a parameter interval
        if abs(by - ay) < 1e-15:
            if ay < y0 - margin or ay > y1 + margin:
                continue
            t_lo, t_hi = 0.0, 1.0
        else:
            ta, tb = (y0 - margin - ay) / (by - ay), (y1 + margin - ay) / (by - ay)
            t_lo, t_hi = max(min(ta, tb), 0.0), min(max(ta, tb), 1.0)
            if t_lo > t_hi:
                continue
        xa, xb = ax + t_lo * (bx - ax), ax + t_hi * (bx - ax)
        col_lo = max(int(math.floor((min(xa, xb) - margin - ox) / resolution)), 0)
        col_hi = min(int(math.floor((max(xa, xb) + margin - ox) / resolution)), width - 1)
        for ix in range(col_lo, col_hi + 1):
            if not blocked[iy, ix]:
                continue
            x0 = ox + ix * resolution
            distance = segment_box_distance(ax, ay, bx, by, x0, y0, x0 + resolution, y1)
            if distance <= _EPS:
                return False  # touches a blocked cell
            if lethal[iy, ix] and distance < radius - _EPS:
                return False  # closer than robot_radius to an obstacle
    return True


@njit(cache=True, nogil=True)
def _shortcut(blocked, lethal, ox, oy, resolution, radius, points, keep) -> int:
    """Indices of kept points into keep; from each, the farthest point in line of sight."""
    n = points.shape[0]
    count = 0
    i = 0
    keep[count] = 0
    count += 1
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not _segment_clear(blocked, lethal, ox, oy, resolution, radius,
                                               points[i, 0], points[i, 1],
                                               points[j, 0], points[j, 1]):
            j -= 1
        keep[count] = j
        count += 1
        i = j
    return count


def line_of_sight(grid: PlanningGrid, a, b) -> bool:
    """Whether the segment a -> b [m] is drivable (see the module docstring)."""
    ox, oy = grid.occupancy.origin
    return bool(_segment_clear(np.ascontiguousarray(grid.blocked),
                               np.ascontiguousarray(grid.lethal),
                               ox, oy, grid.resolution, grid.robot_radius,
                               float(a[0]), float(a[1]), float(b[0]), float(b[1])))


def shortcut_path(grid: PlanningGrid, points: np.ndarray) -> np.ndarray:
    """Keep the start, then repeatedly the farthest later point in line of sight."""
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    if len(points) <= 2:
        return points.copy()
    keep = np.empty(len(points), dtype=np.int64)
    ox, oy = grid.occupancy.origin
    count = _shortcut(np.ascontiguousarray(grid.blocked), np.ascontiguousarray(grid.lethal),
                      ox, oy, grid.resolution, grid.robot_radius, points, keep)
    return points[keep[:count]].copy()


def reduce_to_turning_points(points: np.ndarray) -> np.ndarray:
    """Drop repeated points and points where the direction does not change."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    distinct = [points[0]] if len(points) else []
    for point in points[1:]:
        if np.hypot(*(point - distinct[-1])) > _EPS:
            distinct.append(point)
    if len(distinct) <= 2:
        return np.array(distinct).reshape(-1, 2)
    kept = [distinct[0]]
    for current, following in zip(distinct[1:-1], distinct[2:]):
        incoming, outgoing = current - kept[-1], following - current
        cross = incoming[0] * outgoing[1] - incoming[1] * outgoing[0]
        straight_on = abs(cross) <= _EPS * np.hypot(*incoming) * np.hypot(*outgoing) \
            and incoming @ outgoing > 0.0
        if not straight_on:
            kept.append(current)
    kept.append(distinct[-1])
    return np.array(kept)


def smooth(grid: PlanningGrid, points: np.ndarray, *, shortcut: bool = True) -> np.ndarray:
    """Line-of-sight shortcutting (unless ``shortcut`` is false), then reduction to turning
    points."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if shortcut:
        points = shortcut_path(grid, points)
    return reduce_to_turning_points(points)


def polyline_length(points: np.ndarray) -> float:
    """[m] sum of segment lengths."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0
